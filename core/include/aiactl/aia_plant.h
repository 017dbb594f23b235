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
 *
 * ## Transport delay (aia_lss_set_delay; none after aia_lss_init)
 * The plant sees u(t - tau), tau = d dt + theta, 0 <= theta < dt, with
 * theta = m h + phi, 0 <= phi < h.  Over the control period that starts at
 * t_k the plant input is u_{k-d-1} for t < t_k + theta and u_{k-d} after:
 * sub-steps j < m take u_{k-d-1} (B), sub-step m takes
 * B_new u_{k-d} + B_old u_{k-d-1} when phi > 0 (split = 1; B_new = Gamma(h - phi),
 * B_old = B - Gamma(h - phi), Gamma(t) = int_0^t e^{A s} ds B: the modified
 * z-transform, exact), the sub-steps after it u_{k-d} (B).  The output's
 * direct term is D u_{k-d-1}.  The past inputs live in a ring of d + 1
 * entries in a buffer the caller owns (any d the caller's memory allows; a
 * copy of the struct shares the buffer, so every run needs a buffer of its
 * own); the input before t = 0 is u_before.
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
    long delay_len;                             /**< entries of the delay ring, d + 1; 0 = no transport delay */
    long delay_pos;                             /**< ring index of the oldest input u_{k-d-1} */
    int delay_sub;                              /**< m: sub-steps j < m take the older input, 0..substeps-1 */
    int delay_split;                            /**< 1: sub-step m mixes both inputs (B_new, B_old) */
    aia_real B_new[AIA_MAX_ORDER];              /**< split sub-step: input vector of u_{k-d} */
    aia_real B_old[AIA_MAX_ORDER];              /**< split sub-step: input vector of u_{k-d-1} */
    aia_real u_before;                          /**< plant input before t = 0 (fills the ring at reset) */
    aia_real *delay_buf;                        /**< caller's ring of delay_len entries (NULL without delay) */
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
/** Restore the initial state (and refill the delay ring with u_before). */
aia_status aia_lss_reset(aia_lss *p);
/**
 * Give an initialised linear plant a transport delay (see "Transport delay"
 * above): d >= 0 whole control samples, then the fractional part: m sub-steps
 * (0 <= m < substeps) and, when B_new and B_old are both non-NULL, the split
 * sub-step (finite vectors of n entries).  buf (buf_len >= d + 1 entries,
 * owned by the caller, kept for the plant's life) receives the ring, filled
 * with u_before.  d = 0, m = 0 and no split removes the delay (buf unused).
 * AIA_ERR_NULL (p, or buf when needed), AIA_ERR_STATE (p not initialised),
 * AIA_ERR_PLANT_DELAY (d < 0, buf_len < d + 1, m out of range, one of
 * B_new/B_old NULL), AIA_ERR_PLANT_VALUE (a non-finite value).
 */
aia_status aia_lss_set_delay(aia_lss *p, long d, int m, const aia_real *B_new, const aia_real *B_old,
                             aia_real *buf, long buf_len, aia_real u_before);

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
