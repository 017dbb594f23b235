/**
 * @file aia_ref.h
 * @brief References generated sample by sample from their parameters: step,
 *        piecewise constant (multi-step, zero-order-held samples), ramp, sine,
 *        or the caller's array of samples.
 *
 * A reference is sampled on the grid t_k = k dt, k = 0, 1, ...  The instant
 * t_k and the value are computed in double whatever aia_real is (the same
 * operations, in the same order, as aiactl.references: NumPy's float64), and
 * the value is rounded once to aia_real.  So a reference generated here has
 * the bits of the array `Reference.values(t).astype(aia_real)` the Python
 * package built before (with NumPy's sin where it is the C library's sin).
 *
 *  - AIA_REF_SAMPLES: r_k = samples[k] (aia_real, one per sample of the run).
 *  - AIA_REF_STEP: r_k = final if t_k >= t0 - 1e-12, else initial.
 *  - AIA_REF_PIECEWISE: c_k = the number of i < n_points with
 *    times[i] <= t_k + 1e-12; r_k = initial if c_k == 0, else values[c_k - 1].
 *    A multi-step (initial, then values[i] from times[i] on) and an array of
 *    samples held between its instants (initial = values[0]) are this kind.
 *  - AIA_REF_RAMP: v = initial + slope * max(t_k - t0, 0); with has_final,
 *    r_k = min(v, final) if slope >= 0, max(v, final) otherwise; else v.
 *  - AIA_REF_SINE: r_k = initial + slope * sin(w t_k + phase) with
 *    w = (2 pi) frequency (initial is the offset, slope the amplitude).
 *
 * No heap, no state: the generator keeps a cursor of its own per run.
 */
#ifndef AIACTL_AIA_REF_H
#define AIACTL_AIA_REF_H

#include <stddef.h>
#include "aia_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Kinds of reference (aia_ref::kind). */
typedef enum {
    AIA_REF_SAMPLES = 0,   /**< the caller's samples, one per grid sample */
    AIA_REF_STEP = 1,      /**< initial, final from t0 on */
    AIA_REF_PIECEWISE = 2, /**< initial, then values[i] from times[i] on */
    AIA_REF_RAMP = 3,      /**< initial + slope (t - t0) from t0 on, held at final */
    AIA_REF_SINE = 4       /**< initial + slope sin(2 pi frequency t + phase) */
} aia_ref_kind;

/** A reference: its kind and parameters (caller-owned, as are the arrays it points to). */
typedef struct {
    int kind;               /**< aia_ref_kind */
    double dt;              /**< grid period, s (t_k = k dt in double); must round to the run's dt */
    double initial;         /**< value before the first switch / start; the offset of a sine */
    double final;           /**< step: value from t0 on; ramp: the value it holds at (has_final) */
    double t0;              /**< step: instant of the step; ramp: start of the ramp, s */
    double slope;           /**< ramp: rate per s; sine: amplitude */
    double frequency;       /**< sine: Hz, > 0 */
    double phase;           /**< sine: phase at t = 0, rad */
    int has_final;          /**< ramp: 1 if it stops at final */
    long n_points;          /**< piecewise: number of switching instants, >= 1 */
    const double *times;    /**< piecewise: n_points instants, increasing */
    const double *values;   /**< piecewise: n_points values */
    const aia_real *samples; /**< AIA_REF_SAMPLES: the run's samples */
} aia_ref;

/** Fill ref as the caller's array of samples (AIA_REF_SAMPLES). */
aia_status aia_ref_samples(aia_ref *ref, const aia_real *samples, double dt);

/** Fill ref as a step from initial to final at t_step (AIA_REF_STEP). */
aia_status aia_ref_step(aia_ref *ref, double initial, double final, double t_step, double dt);

/** AIA_OK if ref is a valid reference for runs of period dt (finite parameters, known
 *  kind, increasing instants, arrays given, (aia_real)ref->dt == dt); AIA_ERR_SIM_OPTIONS
 *  otherwise (AIA_ERR_NULL for a NULL ref). */
aia_status aia_ref_check(const aia_ref *ref, aia_real dt);

/**
 * Samples k0 .. k0 + n - 1 of ref into out[0], out[stride], ... (stride >= 1).
 * *cursor (piecewise: the switches passed) must be 0 at the first call of a
 * run and is advanced by the call; samples are asked for in increasing order
 * (a smaller k0 than the last call's start is served by starting again).
 * ref must have passed aia_ref_check().
 */
aia_status aia_ref_fill(const aia_ref *ref, long *cursor, long k0, long n, aia_real *out,
                        size_t stride);

/** Sample k of ref (aia_ref_fill of one sample, without a cursor). */
aia_real aia_ref_at(const aia_ref *ref, long k);

/**
 * The largest |r_k| over k = 0 .. n_steps - 1 (of the aia_real samples, in
 * double): +INFINITY if a sample is not finite.  Closed form for a step and
 * a ramp (monotone: its ends), one pass over the samples otherwise.
 */
aia_status aia_ref_absmax(const aia_ref *ref, long n_steps, double *absmax);

/** aia_ref_absmax of n_refs references refs[i * stride] (stride 0: one shared) into absmax[i]. */
aia_status aia_ref_absmax_batch(size_t n_refs, const aia_ref *refs, size_t stride, long n_steps,
                                double *absmax);

#ifdef __cplusplus
}
#endif

#endif /* AIACTL_AIA_REF_H */
