/**
 * @file aia_plant.h
 * @brief Plants for the closed-loop simulator: a discrete linear state-space
 *        plant and the physics-based pneumatic actuator, behind one tagged type.
 *
 * ## Timing convention (all plants)
 * At the sampling instant t_k the measurement is y_k = output(x_k, u_{k-1}):
 * the plant input is held (zero-order hold) at the previous command until the
 * controller has computed u_k, which is then held over [t_k, t_k + dt).  A
 * biproper plant (D != 0) therefore never forms an algebraic loop.
 */
#ifndef AIACTL_AIA_PLANT_H
#define AIACTL_AIA_PLANT_H

#include "aia_types.h"
#include "aia_pneumatic.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Largest state dimension of a linear plant (compile-time; override with -DAIA_MAX_ORDER=n). */
#ifndef AIA_MAX_ORDER
#define AIA_MAX_ORDER 8
#endif

/**
 * Most sub-steps per control sample of a linear plant (an enum, so the cffi
 * binding reads it): each sample then costs at most 10^4 matrix-vector
 * products, and a run stays interruptible between chunks of samples.
 */
enum { AIA_MAX_SUBSTEPS = 10000 };

/**
 * Discrete-time SISO state-space plant, sampled at h = dt / substeps:
 *   x[j+1] = A x[j] + B u,   y = C x + D u.
 * The matrices come from an exact zero-order-hold discretisation of a
 * continuous model (aiactl's Python side computes them with scipy's expm),
 * so the plant is exact for piecewise-constant input at any sub-step.
 */
typedef struct {
    int n;                                      /**< state dimension, 1..AIA_MAX_ORDER */
    int substeps;                               /**< sub-steps per control sample, 1..AIA_MAX_SUBSTEPS */
    aia_real A[AIA_MAX_ORDER * AIA_MAX_ORDER];  /**< row-major, n x n used */
    aia_real B[AIA_MAX_ORDER];
    aia_real C[AIA_MAX_ORDER];
    aia_real D;
    aia_real x[AIA_MAX_ORDER];                  /**< current state */
    aia_real x0[AIA_MAX_ORDER];                 /**< state restored by aia_lss_reset() */
    unsigned int magic;                         /**< set by aia_lss_init(); checked by every entry point */
} aia_lss;

/**
 * Set up a linear plant from row-major A (n x n), B, C, D and an optional x0
 * (NULL = zero).  Only a struct set up here is accepted by the other
 * functions: every entry point (aia_lss_reset, aia_plant_from_lss,
 * aia_plant_output, aia_plant_advance, aia_sim_run, aia_sim_batch) checks
 * the marker (AIA_ERR_STATE), n (AIA_ERR_PLANT_ORDER) and substeps
 * (AIA_ERR_SUBSTEPS) before it reads a matrix.
 */
aia_status aia_lss_init(aia_lss *p, int n, const aia_real *A, const aia_real *B,
                        const aia_real *C, aia_real D, const aia_real *x0, int substeps);
/** Restore the initial state. */
aia_status aia_lss_reset(aia_lss *p);

/** Plant kinds. */
typedef enum {
    AIA_PLANT_LSS = 0,       /**< aia_lss */
    AIA_PLANT_PNEUMATIC = 1  /**< aia_pneu (see aia_pneumatic.h) */
} aia_plant_kind;

/** Any plant of aiactl.  Set `kind`, then initialise the matching member. */
typedef struct {
    int kind;            /**< aia_plant_kind */
    union {
        aia_lss lss;
        aia_pneu pneu;
    } m;
} aia_plant;

/** Wrap an initialised linear plant (copied). */
aia_status aia_plant_from_lss(aia_plant *p, const aia_lss *lss);
/** Wrap an initialised pneumatic plant (copied). */
aia_status aia_plant_from_pneu(aia_plant *p, const aia_pneu *pneu);
/** Output at the current instant given the input held since the last instant. */
aia_status aia_plant_output(const aia_plant *p, aia_real u_held, aia_real *y);
/** Advance the plant over dt seconds with the input held at u. */
aia_status aia_plant_advance(aia_plant *p, aia_real u, aia_real dt);
/** Reset the plant to its initial state. */
aia_status aia_plant_reset(aia_plant *p);
/**
 * AIA_OK if p is a plant set up by aia_plant_from_lss / aia_plant_from_pneu
 * (structure intact: kind, init marker, order, substeps) that
 * aia_plant_advance() accepts with this dt; else the error any entry point
 * would return (AIA_ERR_NULL, AIA_ERR_PLANT_KIND, AIA_ERR_STATE,
 * AIA_ERR_PLANT_ORDER, AIA_ERR_SUBSTEPS; pneumatic: AIA_ERR_DT,
 * AIA_ERR_PNEU_STEPS).  A linear plant does not use dt.
 */
aia_status aia_plant_check(const aia_plant *p, aia_real dt);

#ifdef __cplusplus
}
#endif

#endif /* AIACTL_AIA_PLANT_H */
