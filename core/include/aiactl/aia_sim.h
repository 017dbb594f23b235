/**
 * @file aia_sim.h
 * @brief Closed-loop simulation: one run with traces, or a batch of runs with
 *        traces and/or summary figures (the figures PSO tuning needs).
 *
 * ## One control sample k (t_k = k dt)
 *  1. y_k  = plant output at t_k (input held at u_{k-1}, u_{-1} = ctrl u_initial).
 *  2. ym_k = sensor(y_k): delayed by delay_samples (the first samples see y_0),
 *            plus Gaussian noise (noise_std, seeded, reproducible), then
 *            quantised to y_quantum (round to nearest) when y_quantum > 0.
 *  3. u_k  = aia_ctrl_step(ctrl, r_k, ym_k).
 *  4. Trace k stores y_k, ym_k, u_k, the gains after the step, eta_k, flags_k.
 *  5. Summary accumulates e_k = r_k - y_k (true output, not the measurement).
 *  6. The plant advances over dt with u_k held.
 * A run stops early when y_k is not finite or |r_k - y_k| > diverge_limit; the
 * rest of its traces are NaN and its summary figures are NaN with
 * diverged_at = k.
 *
 * ## Summary figures (step metrics from y_initial to r_final = r_{n-1})
 * delta = r_final - y_initial (if delta == 0, step metrics are NaN).
 * iae, ise, itae, itse: trapezoidal rule over the samples, t measured from 0.
 * overshoot: 100 max(0, max_k sgn(delta)(y_k - r_final)) / |delta|, percent.
 * rise_time: 10 % to 90 % of delta, linear interpolation between samples.
 * settling_time: t_{j+1}, j the last sample with |y_j - r_final| > settle_band |delta|
 *   (0 if none); NaN if the last sample is outside the band.
 * final_error: |r_{n-1} - y_{n-1}|.
 *
 * ## Hunting figures (opts.hunt = 1; the "last part" of the run: samples k >= win_start)
 * With hunt = 0 (the default: the loop does none of this work) the five
 * figures below are NaN and n_reversals is -1.
 * hunt_pp: max_k e_k - min_k e_k over the window (peak-to-peak of the error,
 *   the amplitude of a limit cycle around a constant reference);
 * hunt_mean_abs_e: (sum_k |e_k|) / (n_steps - win_start), the sample mean;
 * both NaN if the window is empty (win_start >= n_steps) or the run diverged.
 * n_reversals: command reversals over the whole run: samples k where
 *   du_k = u_k - u_{k-1} (u_{-1} the controller's output before the run) is
 *   non-zero and of the opposite sign of the last non-zero du before it.
 * max_kp, max_ki, max_kd: max |gain| after each step, up to the divergence.
 *
 * ## Positioning figures (opts.pos = 1; AIA_SUMMARY_POS_FIELDS)
 * A run positions from y_initial to r_final = r_{n-1}; with a load step at
 * sample L = opts.load_at (0 <= L < n_steps; otherwise L = n_steps, none) the
 * positioning part is the samples k < L and the load part k >= L.  With
 * pos = 1 the hunting window is win_start <= k < L, so hunt_pp and
 * hunt_mean_abs_e (above) end at the load step, whether hunt is 1 or not.
 * The linear batch kernel does not take such runs (aia_sim_run does them);
 * the pneumatic lanes of a batch compute them as aia_sim_run does.
 * dev_k = sgn(delta) (y_k - r_final) (sgn(0) = +1), e_k = r_k - y_k:
 * overshoot_abs: max(0, max_{k<L} dev_k), units of y;
 * overshoot_excess: max(0, overshoot_abs - max(os_fraction |delta|, os_floor));
 * settling_time_w: t_{j+1}, j the last k < L with |dev_k| > band_w =
 *   max(settle_band |delta|, settle_floor) (0 if none; NaN if j = L - 1);
 * t_arrive: t_k of the first k < L with dev_k >= 0 (NaN if none): with a
 *   full command, the valve-limited travel time;
 * n_valve_reversals: over the whole run, the samples whose command opens a
 *   valve (|u_k| >= u_open, u_k != 0) with the opposite sign of the last
 *   command that opened one;
 * n_stop: samples with y_k <= stop_lo or y_k >= stop_hi (end-stop contact);
 * load_err: max_{k >= L + load_settle} |e_k| (NaN without a load step or
 *   such a sample);
 * load_recovery: t_{j+1} - t_L, j the last k >= L with |e_k| > load_tol
 *   (0 if none; +inf if j = n_steps - 1; NaN without a load step).
 * A diverged run has NaN reals (the counts are up to the divergence); with
 * pos = 0 the reals are NaN and the counts -1.
 */
#ifndef AIACTL_AIA_SIM_H
#define AIACTL_AIA_SIM_H

#include <stddef.h>
#include <stdint.h>
#include "aia_types.h"
#include "aia_controller.h"
#include "aia_plant.h"
#include "aia_ref.h"
#include "aia_fixed.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Longest sensor delay, samples. */
#define AIA_MAX_DELAY 64

/** Options of one closed-loop run. */
typedef struct {
    long n_steps;           /**< number of control samples, >= 1 */
    aia_real dt;            /**< control period, s; must equal the controller's dt */
    aia_real y_quantum;     /**< sensor quantisation step (0 = none), e.g. 0.01 mm */
    aia_real noise_std;     /**< sensor noise standard deviation (0 = none) */
    uint64_t noise_seed;    /**< seed of the noise generator (splitmix64 + Box-Muller) */
    int delay_samples;      /**< sensor delay, 0..AIA_MAX_DELAY samples */
    aia_real diverge_limit; /**< stop when |r - y| exceeds this (INFINITY = never) */
    aia_real y_initial;     /**< start value of the step, for the summary */
    aia_real settle_band;   /**< settling band as a fraction of |step|, > 0 (0.02) */
    long win_start;         /**< first sample of the hunting window, >= 0 (0 = whole run) */
    int hunt;               /**< 1: hunting figures, reversals, max gains; 0: none (NaN, -1) */
    int pos;                /**< 1: positioning figures (AIA_SUMMARY_POS_FIELDS); 0: none (NaN, -1) */
    long load_at;           /**< sample of a load step, -1 = none: the positioning part ends there */
    aia_real settle_floor;  /**< floor of the band of settling_time_w, units of y, >= 0 (0) */
    aia_real os_fraction;   /**< overshoot allowance as a fraction of |step|, >= 0 (0.01) */
    aia_real os_floor;      /**< floor of the overshoot allowance, units of y, >= 0 (0) */
    aia_real u_open;        /**< |u| from which a command opens a valve, >= 0 (0) */
    aia_real stop_lo, stop_hi; /**< end stops: contact at y <= stop_lo or y >= stop_hi (-inf, +inf) */
    aia_real load_tol;      /**< band of load_recovery, units of y, >= 0 (0) */
    long load_settle;       /**< samples after the load step before load_err counts, >= 0 (0) */
} aia_sim_opts;

/**
 * The positioning figures of aia_summary (opts.pos = 1; the definitions at
 * the top of this header): R(name, doc) an aia_real, L(name, doc) a long.
 */
#define AIA_SUMMARY_POS_FIELDS(R, L)                                                     \
    R(overshoot_abs, "max(0, max sgn(step) (y - r_final)) before the load step, units of y") \
    R(overshoot_excess, "overshoot_abs beyond max(os_fraction |step|, os_floor)")            \
    R(settling_time_w, "s, into max(settle_band |step|, settle_floor) before the load step") \
    R(t_arrive, "s, first reaching r_final before the load step (NaN: never)")             \
    R(load_err, "max |e| from load_settle samples after the load step to the end")         \
    R(load_recovery, "s from the load step to the last exit from load_tol (+inf: outside)") \
    L(n_valve_reversals, "valve-opening commands (|u| >= u_open) against the last one")     \
    L(n_stop, "samples at an end stop (y <= stop_lo or y >= stop_hi)")

/** Caller-provided trace buffers, each NULL or of length n_steps. */
typedef struct {
    aia_real *y;          /**< true plant output */
    aia_real *ym;         /**< measurement seen by the controller */
    aia_real *u;          /**< control output */
    aia_real *kp, *ki, *kd; /**< gains after the step */
    aia_real *eta;        /**< eta used by the step */
    aia_real *i_term;     /**< integral term K_i I */
    unsigned int *flags;  /**< AIA_FLAG_* of the step */
} aia_trace;

/** Summary figures of one run. */
typedef struct {
    aia_real iae, ise, itae, itse;
    aia_real overshoot;      /**< percent of |step| */
    aia_real rise_time;      /**< s */
    aia_real settling_time;  /**< s */
    aia_real final_error;    /**< |r - y| at the last sample */
    aia_real max_abs_u;
    aia_real time_saturated; /**< s with the output at a limit */
    aia_real final_kp, final_ki, final_kd;
    long n_faults;           /**< samples with a non-finite input */
    long diverged_at;        /**< sample where the run stopped, -1 if it did not */
    aia_real hunt_pp;        /**< max e - min e over samples k >= win_start */
    aia_real hunt_mean_abs_e; /**< mean |e| over samples k >= win_start */
    aia_real max_kp, max_ki, max_kd; /**< max |gain| over the run */
    long n_reversals;        /**< sign changes of u_k - u_{k-1} (zero steps skipped) */
#define AIA_X_SUM_R(name, doc) aia_real name;
#define AIA_X_SUM_L(name, doc) long name;
    AIA_SUMMARY_POS_FIELDS(AIA_X_SUM_R, AIA_X_SUM_L)
#undef AIA_X_SUM_R
#undef AIA_X_SUM_L
} aia_summary;

/** Fill opts with n_steps samples of dt, no sensor effects, no divergence limit, 2 % band,
 *  no hunting figures (hunt = 0; window = the whole run when they are switched on), no
 *  positioning figures (pos = 0, load_at -1, os_fraction 0.01, no floors, no end stops). */
aia_status aia_sim_opts_default(aia_sim_opts *opts, long n_steps, aia_real dt);

/**
 * One closed-loop run.  ctrl and plant must be initialised; they are advanced
 * (not reset) so a run can continue another.  r has n_steps samples.  tr and
 * sum may be NULL.  Returns AIA_OK, AIA_WARN_DIVERGED, or an error.
 */
aia_status aia_sim_run(aia_ctrl *ctrl, aia_plant *plant, const aia_sim_opts *opts,
                       const aia_real *r, aia_trace *tr, aia_summary *sum);

/**
 * aia_sim_run() with the reference generated per sample from ref (aia_ref.h):
 * no array of samples.  The same result as aia_sim_run() of the samples
 * aia_ref_fill() gives, bit for bit.  A reference that fails aia_ref_check()
 * for opts->dt is refused (nothing is changed).
 */
aia_status aia_sim_run_ref(aia_ctrl *ctrl, aia_plant *plant, const aia_sim_opts *opts,
                           const aia_ref *ref, aia_trace *tr, aia_summary *sum);

/**
 * A batch of n_runs independent runs in one call.  ctrls[i], plants[i] and
 * opts[i * opts_stride] belong to run i (opts_stride 0 shares one options
 * struct); run i's reference starts at r + i * r_stride (r_stride 0 shares
 * one reference).  traces (n_runs entries) and sums (n_runs) may be NULL.
 * Every run gives exactly the result aia_sim_run() would give it.
 * Returns AIA_OK if every run was valid (divergence is recorded in sums, not
 * an error), or the first error met (runs before it are complete).
 */
aia_status aia_sim_batch(size_t n_runs, aia_ctrl *ctrls, aia_plant *plants,
                         const aia_sim_opts *opts, size_t opts_stride,
                         const aia_real *r, size_t r_stride,
                         aia_trace *traces, aia_summary *sums);

/**
 * aia_sim_batch() with run i's reference generated from refs[i * ref_stride]
 * (ref_stride 0 shares one reference): memory per run, none per sample.
 * Every run gives exactly the result aia_sim_run_ref() would give it.
 */
aia_status aia_sim_batch_ref(size_t n_runs, aia_ctrl *ctrls, aia_plant *plants,
                             const aia_sim_opts *opts, size_t opts_stride,
                             const aia_ref *refs, size_t ref_stride,
                             aia_trace *traces, aia_summary *sums);

/**
 * A closed loop stepped sample by sample with the controller outside the
 * simulator: on a target (processor-in-the-loop, aiactl.pil), or the
 * fixed-point controller (aia_sim_run_fx).  The sample is the one of the top
 * of this header: aia_sim_ext_measure() does steps 1-2 (plant output at the
 * held input, divergence test, sensor) and gives ym_k; the caller computes
 * u_k; aia_sim_ext_apply() does steps 4 and 6 (trace, plant over dt).
 * aia_sim_ext_end() writes the summary (step 5, the same accumulations in
 * the same order as aia_sim_run, from the trace).  The trace buffers y, u,
 * kp, ki, kd and flags are required (the summary is computed from them); ym,
 * eta and i_term may be NULL.  Ending before n_steps samples stops the run
 * there (diverged_at = that sample, the rest of the trace NaN).
 * All fields are the simulator's; read k, diverged_at, y and ym only.
 */
typedef struct {
    aia_sim_opts opts;      /**< copy of the options */
    aia_plant *plant;       /**< the plant (advanced in place) */
    const aia_real *r;      /**< reference, n_steps samples */
    aia_trace tr;           /**< the caller's trace buffers */
    long k;                 /**< next sample */
    long diverged_at;       /**< sample where the run stopped, -1 while it runs */
    long n_faults;          /**< samples the caller reported as faults */
    uint64_t rng;           /**< sensor noise generator state */
    aia_real ring[AIA_MAX_DELAY + 1]; /**< sensor delay line */
    aia_real y_first;       /**< y_0 (what a delayed sensor shows first) */
    aia_real y, ym;         /**< plant output and measurement of sample k */
    aia_real u_held;        /**< input held over the current sample */
    aia_real u_start;       /**< the controller's output before the run (u_{-1}) */
    int phase;              /**< 0: measure next, 1: apply next, 2: ended */
} aia_sim_ext;

/** Start a run: plant initialised, opts valid, tr's required buffers non-NULL, u_initial = u_{-1}. */
aia_status aia_sim_ext_begin(aia_sim_ext *s, aia_plant *plant, const aia_sim_opts *opts,
                             const aia_real *r, const aia_trace *tr, aia_real u_initial);

/**
 * Steps 1-2 of sample s->k: *ym is the measurement for the controller.
 * AIA_OK; AIA_WARN_DIVERGED when the run stops at this sample (then call
 * aia_sim_ext_end); AIA_ERR_STATE out of turn or after n_steps samples; a
 * plant error.
 */
aia_status aia_sim_ext_measure(aia_sim_ext *s, aia_real *ym);

/**
 * Steps 4 and 6 of sample s->k with the controller's output u, its gains
 * after the step, eta, integral term and flags; fault (0/1) counts the sample
 * in n_faults.  AIA_OK, AIA_ERR_STATE out of turn, or a plant error (the
 * sample is recorded, the run stops).
 */
aia_status aia_sim_ext_apply(aia_sim_ext *s, aia_real u, aia_real kp, aia_real ki, aia_real kd,
                             aia_real eta, aia_real i_term, unsigned int flags, int fault);

/**
 * End the run: NaN after the last sample stepped, the summary (sum may be
 * NULL) with the final gains given.  AIA_OK, AIA_WARN_DIVERGED if the run
 * stopped before n_steps samples, AIA_ERR_STATE if ended already.
 */
aia_status aia_sim_ext_end(aia_sim_ext *s, aia_summary *sum, aia_real final_kp, aia_real final_ki,
                           aia_real final_kd);

/**
 * aia_sim_run() with the fixed-point controller (aia_fixed.h) in the loop:
 * step 3 is u_k = aia_fx_to_real(u) of aia_fx_step(ctrl, aia_fx_from_real(r_k),
 * aia_fx_from_real(ym_k), &u), the trace's gains are ctrl's kp, ki (Q32.32 to
 * aia_real), kd = 0, eta, i_term and flags (AIA_FX_FLAG_SATURATED included).
 * The run is an aia_sim_ext run, so tr must hold y, u, kp, ki, kd and flags.
 * opts->dt must be ctrl's dt (within its Q0.32 rounding).
 */
aia_status aia_sim_run_fx(aia_fx_ctrl *ctrl, aia_plant *plant, const aia_sim_opts *opts,
                          const aia_real *r, aia_trace *tr, aia_summary *sum);

#ifdef __cplusplus
}
#endif

#endif /* AIACTL_AIA_SIM_H */
