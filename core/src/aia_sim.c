/*
 * Closed-loop simulation: one run and batches (see aiactl/aia_sim.h).
 *
 * One controller sample is aia_ctrl_body.h and one summary update is
 * aia_sum_body.h, the same text in every path, so a batch run equals
 * aia_sim_run() which equals aia_ctrl_step() + the plant, bit for bit:
 *  - aia_sim_run() keeps the controller (and a linear plant of order <= 4)
 *    in local variables for the whole run, so the loop-carried chains
 *    e -> eta -> K -> u -> x -> y stay in registers;
 *  - aia_sim_batch() steps blocks of AIA_BLK runs in lockstep, as a
 *    structure of arrays, in one loop over the lanes that GCC vectorises
 *    (see aia_kern_steps and docs/performance.md).  Runs the kernel does not
 *    model (pneumatic plant, sensor noise or delay, anything invalid) take
 *    aia_sim_run().
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "aiactl/aia_sim.h"
#include "aia_internal.h"

#define AIA_NAN ((aia_real)NAN)

#if defined(__GNUC__)
#define AIA_INLINE static inline __attribute__((always_inline))
#define AIA_UNLIKELY(c) __builtin_expect(!!(c), 0)
#else
#define AIA_INLINE static inline
#define AIA_UNLIKELY(c) (c)
#endif

/*
 * IEEE 754 leaves the sign and payload of a NaN result unspecified, and the
 * compiler may commute the operands of an addition: the scalar loop and the
 * vector kernel can produce NaNs of different signs from the same inputs.
 * The NaNs a run reports (summary figures, e.g. the IAE of a NaN reference,
 * and the state of an overflowed linear plant) are therefore canonicalised,
 * so every path gives the same bits.
 */
#define AIA_CANON(v)                                                                     \
    do {                                                                                 \
        if ((v) != (v)) {                                                                \
            (v) = AIA_NAN;                                                               \
        }                                                                                \
    } while (0)

aia_status aia_sim_opts_default(aia_sim_opts *opts, long n_steps, aia_real dt)
{
    if (opts == NULL) {
        return AIA_ERR_NULL;
    }
    memset(opts, 0, sizeof *opts);
    opts->n_steps = n_steps;
    opts->dt = dt;
    opts->y_quantum = 0;
    opts->noise_std = 0;
    opts->noise_seed = 0;
    opts->delay_samples = 0;
    opts->diverge_limit = INFINITY;
    opts->y_initial = 0;
    opts->settle_band = (aia_real)0.02;
    opts->win_start = 0;
    opts->hunt = 0;
    opts->pos = 0;
    opts->load_at = -1;
    opts->settle_floor = 0;
    opts->os_fraction = (aia_real)0.01;
    opts->os_floor = 0;
    opts->u_open = 0;
    opts->stop_lo = -INFINITY;
    opts->stop_hi = INFINITY;
    opts->load_tol = 0;
    opts->load_settle = 0;
    return AIA_OK;
}

static aia_status aia_sim_opts_check(const aia_sim_opts *o)
{
    if (o->n_steps < 1 || !(o->y_quantum >= 0) || !isfinite(o->y_quantum) ||
        !(o->noise_std >= 0) || !isfinite(o->noise_std) || o->delay_samples < 0 ||
        o->delay_samples > AIA_MAX_DELAY || !(o->diverge_limit > 0) ||
        !(o->settle_band > 0) || !isfinite(o->settle_band) || !isfinite(o->y_initial) ||
        o->win_start < 0 || (o->hunt != 0 && o->hunt != 1)) {
        return AIA_ERR_SIM_OPTIONS;
    }
    if ((o->pos != 0 && o->pos != 1) || o->load_at < -1 || o->load_settle < 0 ||
        !(o->settle_floor >= 0) || !isfinite(o->settle_floor) || !(o->os_fraction >= 0) ||
        !isfinite(o->os_fraction) || !(o->os_floor >= 0) || !isfinite(o->os_floor) ||
        !(o->u_open >= 0) || !isfinite(o->u_open) || !(o->load_tol >= 0) ||
        !isfinite(o->load_tol) || o->stop_lo != o->stop_lo || o->stop_hi != o->stop_hi) {
        return AIA_ERR_SIM_OPTIONS;
    }
    if (!isfinite(o->dt) || !(o->dt > 0)) {
        return AIA_ERR_DT;
    }
    return AIA_OK;
}

/* splitmix64 (Steele, Lea & Flood 2014) and Box-Muller: reentrant, seeded. */
static uint64_t aia_splitmix64(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double aia_uniform(uint64_t *s)
{
    return (double)(aia_splitmix64(s) >> 11) * (1.0 / 9007199254740992.0);
}

static double aia_gauss(uint64_t *s)
{
    double u1 = aia_uniform(s);
    double u2 = aia_uniform(s);
    if (u1 <= 0.0) {
        u1 = 1.0 / 9007199254740992.0;
    }
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

/*
 * round() (half away from zero) of an aia_real, as straight-line code that
 * vectorises; equal to (aia_real)round((double)v) for every v (in float the
 * result of round() of a float is a float).  For |v| < 2^52 (2^23), adding
 * and subtracting 2^52 rounds |v| to nearest-even exactly; f - |v| is exact
 * (Sterbenz), and a tie rounded down to even is moved up.  Larger |v| are
 * integers (or Inf/NaN) already.
 */
AIA_INLINE aia_real aia_round_away(aia_real v)
{
#if AIA_REAL_IS_FLOAT
    const float big = 8388608.0f; /* 2^23 */
    const uint32_t sign = UINT32_C(0x80000000);
    const float av = fabsf(v);
    float f = (av + big) - big;
    uint32_t fb, vb;
    f = (f - av == -0.5f) ? f + 1.0f : f;
#else
    const double big = 4503599627370496.0; /* 2^52 */
    const uint64_t sign = UINT64_C(0x8000000000000000);
    const double av = fabs(v);
    double f = (av + big) - big;
    uint64_t fb, vb;
    f = (f - av == -0.5) ? f + 1.0 : f;
#endif
    /* copysign(f, v) for f >= +0, with bits (a call would block if-conversion) */
    memcpy(&fb, &f, sizeof fb);
    memcpy(&vb, &v, sizeof vb);
    fb |= vb & sign;
    memcpy(&f, &fb, sizeof f);
    return av < big ? f : v;
}

/* Rise time interpolation between samples k-1 and k (aia_sim.h). */
#define AIA_RISE_TIME(k, t, dt, lvl, py, y)                                              \
    ((k) == 0 ? (aia_real)0 : (t) - (dt) + (dt) * ((lvl) - (py)) / ((y) - (py)))

/* Constants of a run's summary (aia_sim.h). */
typedef struct {
    aia_real r_final, delta, sgn, band, lvl10, lvl90;
    aia_real srf, s10, s90; /* sgn r_final, sgn lvl10, sgn lvl90 (aia_sum_body.h) */
    aia_real w0;            /* (aia_real)win_start */
} aia_run_consts;

static void aia_run_consts_init(aia_run_consts *c, const aia_sim_opts *o, aia_real r_final)
{
    const aia_real y0 = o->y_initial;
    c->r_final = r_final;
    c->delta = c->r_final - y0;
    c->sgn = (c->delta >= 0) ? (aia_real)1 : (aia_real)-1;
    c->band = o->settle_band * (c->delta >= 0 ? c->delta : -c->delta);
    c->lvl10 = y0 + (aia_real)0.1 * c->delta;
    c->lvl90 = y0 + (aia_real)0.9 * c->delta;
    c->srf = c->sgn * c->r_final;
    c->s10 = c->sgn * c->lvl10;
    c->s90 = c->sgn * c->lvl90;
    c->w0 = (aia_real)o->win_start;
}

/*
 * The summary accumulators AIA_S(f) of aia_sum_body.h, listed once
 * (X-macros; X(f) is applied to each name): AIA_ACC_OUT those that end in
 * aia_run_acc under their own name, AIA_ACC_AUX those only the per-sample
 * update reads back (the last |e|, e^2, y and the sign of the last u step).
 */
#define AIA_ACC_OUT(X) X(iae) X(ise) X(itae) X(itse) X(os) X(t10) X(t90) X(maxu) \
    X(wmax) X(wmin) X(wsae) X(mkp) X(mki) X(mkd)
#define AIA_ACC_AUX(X) X(pabs) X(psq) X(py) X(pdu)
#define AIA_X_REAL(f) aia_real f;

/* Summary accumulators at the end of a run. */
typedef struct {
    AIA_ACC_OUT(AIA_X_REAL)
    aia_real y_last;
    long last_out, n_sat, n_faults, diverged_at, n_rev;
} aia_run_acc;

static void aia_sum_finish(aia_summary *sum, const aia_run_consts *c, const aia_run_acc *a,
                           const aia_sim_opts *o, const aia_ctrl *ctrl)
{
    const long n = o->n_steps;
    const aia_real dt = o->dt;
    if (sum == NULL) {
        return;
    }
#define AIA_X_NAN_R(name, doc) sum->name = AIA_NAN;
#define AIA_X_NAN_L(name, doc) sum->name = -1;
    AIA_SUMMARY_POS_FIELDS(AIA_X_NAN_R, AIA_X_NAN_L) /* aia_pos_finish, with opts.pos */
#undef AIA_X_NAN_R
#undef AIA_X_NAN_L
    sum->n_faults = a->n_faults;
    sum->diverged_at = a->diverged_at;
    sum->final_kp = ctrl->kp;
    sum->final_ki = ctrl->ki;
    sum->final_kd = ctrl->kd;
    sum->max_kp = o->hunt ? a->mkp : AIA_NAN;
    sum->max_ki = o->hunt ? a->mki : AIA_NAN;
    sum->max_kd = o->hunt ? a->mkd : AIA_NAN;
    sum->n_reversals = o->hunt ? a->n_rev : -1;
    sum->hunt_pp = sum->hunt_mean_abs_e = AIA_NAN;
    if (o->hunt && a->diverged_at < 0 && o->win_start < n) {
        sum->hunt_pp = a->wmax - a->wmin;
        sum->hunt_mean_abs_e = a->wsae / (aia_real)(n - o->win_start);
    }
    if (a->diverged_at >= 0) {
        sum->iae = sum->ise = sum->itae = sum->itse = AIA_NAN;
        sum->overshoot = sum->rise_time = sum->settling_time = AIA_NAN;
        sum->final_error = sum->max_abs_u = sum->time_saturated = AIA_NAN;
    } else {
        aia_real fe = c->r_final - a->y_last; /* r_{n-1} - y_{n-1} */
        sum->iae = a->iae;
        sum->ise = a->ise;
        sum->itae = a->itae;
        sum->itse = a->itse;
        sum->final_error = fe >= 0 ? fe : -fe;
        sum->max_abs_u = a->maxu;
        sum->time_saturated = (aia_real)a->n_sat * dt;
        if (c->delta == 0) {
            sum->overshoot = sum->rise_time = sum->settling_time = AIA_NAN;
        } else {
            sum->overshoot = (aia_real)100 * a->os / (c->sgn * c->delta);
            sum->rise_time = a->t90 - a->t10;
            if (a->last_out == n - 1) {
                sum->settling_time = AIA_NAN;
            } else {
                sum->settling_time = (aia_real)(a->last_out + 1) * dt;
            }
        }
    }
    AIA_CANON(sum->iae);
    AIA_CANON(sum->ise);
    AIA_CANON(sum->itae);
    AIA_CANON(sum->itse);
    AIA_CANON(sum->overshoot);
    AIA_CANON(sum->rise_time);
    AIA_CANON(sum->settling_time);
    AIA_CANON(sum->final_error);
    AIA_CANON(sum->max_abs_u);
    AIA_CANON(sum->time_saturated);
    AIA_CANON(sum->hunt_pp);
    AIA_CANON(sum->hunt_mean_abs_e);
    AIA_CANON(sum->max_kp);
    AIA_CANON(sum->max_ki);
    AIA_CANON(sum->max_kd);
}

static void aia_lss_canon(aia_plant *p)
{
    int i;
    if (p->kind == AIA_PLANT_LSS && p->m.lss.n >= 1 && p->m.lss.n <= AIA_MAX_ORDER) {
        for (i = 0; i < p->m.lss.n; i++) {
            AIA_CANON(p->m.lss.x[i]);
        }
    }
}

/* Sample k of a trace (each array only if the caller asked for it). */
#define AIA_TRACE_PUT(tr, k, y_, ym_, u_, kp_, ki_, kd_, eta_, it_, fl_)                  \
    do {                                                                                 \
        if ((tr)->y) (tr)->y[k] = (y_);                                                  \
        if ((tr)->ym) (tr)->ym[k] = (ym_);                                               \
        if ((tr)->u) (tr)->u[k] = (u_);                                                  \
        if ((tr)->kp) (tr)->kp[k] = (kp_);                                               \
        if ((tr)->ki) (tr)->ki[k] = (ki_);                                               \
        if ((tr)->kd) (tr)->kd[k] = (kd_);                                               \
        if ((tr)->eta) (tr)->eta[k] = (eta_);                                            \
        if ((tr)->i_term) (tr)->i_term[k] = (it_);                                       \
        if ((tr)->flags) (tr)->flags[k] = (fl_);                                         \
    } while (0)

static void aia_trace_fill_nan(aia_trace *tr, long from, long n)
{
    long k;
    if (tr == NULL) {
        return;
    }
    for (k = from; k < n; k++) {
        AIA_TRACE_PUT(tr, k, AIA_NAN, AIA_NAN, AIA_NAN, AIA_NAN, AIA_NAN, AIA_NAN, AIA_NAN,
                      AIA_NAN, 0);
    }
}

/* |r - y| > limit, as the header defines it (compared in double) */
#define AIA_DIVERGED(r, y, lim) (!isfinite(y) || fabs((double)((r) - (y))) > (double)(lim))

/* ============================================================ single run */

/* Features (AIA_KF_* of aia_internal.h) and the two feature sets compiled for
 * the single run and the batch kernel: "lean" (fixed or nonlinear adaptation,
 * no safeguard, no PID, no quantiser: the PSO populations of the paper) and
 * "full" (anything a kernel lane may need; the single run adds AIA_KF_POS) */
#define AIA_KF_LEAN (AIA_KF_ADAPT | AIA_KF_NL)
#define AIA_KF_LEANH (AIA_KF_LEAN | AIA_KF_HUNT)
/* the lean set with the derivative (Table 3's PSO PID; batch kernel only) */
#define AIA_KF_LEANPID (AIA_KF_LEAN | AIA_KF_PID)
/* batch kernel only, plant orders 1-3: no adaptation (a PI: Table 3's PSO PI), no adaptation
 * with the derivative (PSO PID), fixed-eta adaptation without the nonlinear eta(e) (PSO AIA).
 * In a lane the gates are compile-time (AIA_B_GATE of the kernel), so a PI in the lean kernel
 * computed the whole adaptive law, cosh included, and selected it away: about twice the work. */
#define AIA_KF_PLAIN 0u
#define AIA_KF_PLAINPID AIA_KF_PID
#define AIA_KF_FIXED AIA_KF_ADAPT
#define AIA_KF_FULL 0x1FFu

/* features a lane may need (a superset of every condition its AIA_B_GATEs test) */
static unsigned aia_lane_features(const aia_ctrl_config *c, const aia_sim_opts *o)
{
    unsigned f = 0;
    if (c->deriv != AIA_DERIV_NONE) f |= AIA_KF_PID;
    if (c->i_term_max < INFINITY) f |= AIA_KF_ILIM;
    if (c->u_min > -INFINITY || c->u_max < INFINITY || c->slew_rate < INFINITY) f |= AIA_KF_LIMITS;
    if (c->antiwindup == AIA_AW_BACKCALC) f |= AIA_KF_BACKCALC;
    if (c->adapt != AIA_ADAPT_NONE) f |= AIA_KF_ADAPT;
    if (c->adapt == AIA_ADAPT_NONLINEAR) f |= AIA_KF_NL;
    if (c->leakage > 0) f |= AIA_KF_LEAK;
    if (o->y_quantum > 0) f |= AIA_KF_QUANT;
    if (o->hunt) f |= AIA_KF_HUNT;
    /* a NaN in a field the gates test: take every path (the lane's own
     * conditions then decide, as in the scalar code) */
    if (c->i_term_max != c->i_term_max || c->u_min != c->u_min || c->u_max != c->u_max ||
        c->slew_rate != c->slew_rate || c->leakage != c->leakage) {
        f = AIA_KF_FULL;
    }
    return f;
}

/*
 * AIA_K_FIELD_<f>: THE list of the configuration fields the batch kernel
 * implements (aia_internal.h, AIA_PP_MARK), by class:
 *   L  loaded into the lanes and read every sample (AIA_K_CFG, below);
 *   R  read once per run: into a per-run constant of AIA_K_DERIVED (aw_tt,
 *      slew_rate, adapt_deadzone, clip_rule: AIA_B_TT, AIA_B_DU, AIA_B_DZ,
 *      AIA_B_ELIM), or only through the state aia_ctrl_init() made of it
 *      (d_filter_tau, d_filter_n: tau; u_initial: u).
 * Any other field of AIA_CTRL_CONFIG_FIELDS (the positioning features, a
 * new field) is a constant at its default in a kernel lane (AIA_K_OFF_R/E
 * below), and a run that sets it to anything else does not enter the
 * kernel (aia_kernel_fields_ok): the kernel cannot ignore a field.  To
 * implement one in the kernel, list it here as L (and gate its code with
 * a feature of AIA_KF_FULL instead of AIA_KF_POS).
 */
#define AIA_K_FIELD_dt AIA_PP_MARK(L)
#define AIA_K_FIELD_kp AIA_PP_MARK(L)
#define AIA_K_FIELD_ki AIA_PP_MARK(L)
#define AIA_K_FIELD_kd AIA_PP_MARK(L)
#define AIA_K_FIELD_deriv AIA_PP_MARK(L)
#define AIA_K_FIELD_d_filter_tau AIA_PP_MARK(R)
#define AIA_K_FIELD_d_filter_n AIA_PP_MARK(R)
#define AIA_K_FIELD_adapt AIA_PP_MARK(L)
#define AIA_K_FIELD_reading AIA_PP_MARK(L)
#define AIA_K_FIELD_eta AIA_PP_MARK(L)
#define AIA_K_FIELD_k_n AIA_PP_MARK(L)
#define AIA_K_FIELD_e_max AIA_PP_MARK(L)
#define AIA_K_FIELD_clip_rule AIA_PP_MARK(R)
#define AIA_K_FIELD_u_min AIA_PP_MARK(L)
#define AIA_K_FIELD_u_max AIA_PP_MARK(L)
#define AIA_K_FIELD_antiwindup AIA_PP_MARK(L)
#define AIA_K_FIELD_aw_tt AIA_PP_MARK(R)
#define AIA_K_FIELD_slew_rate AIA_PP_MARK(R)
#define AIA_K_FIELD_i_term_max AIA_PP_MARK(L)
#define AIA_K_FIELD_kp_min AIA_PP_MARK(L)
#define AIA_K_FIELD_kp_max AIA_PP_MARK(L)
#define AIA_K_FIELD_ki_min AIA_PP_MARK(L)
#define AIA_K_FIELD_ki_max AIA_PP_MARK(L)
#define AIA_K_FIELD_kd_min AIA_PP_MARK(L)
#define AIA_K_FIELD_kd_max AIA_PP_MARK(L)
#define AIA_K_FIELD_leakage AIA_PP_MARK(L)
#define AIA_K_FIELD_adapt_deadzone AIA_PP_MARK(R)
#define AIA_K_FIELD_fault_policy AIA_PP_MARK(L)
#define AIA_K_FIELD_u_safe AIA_PP_MARK(L)
#define AIA_K_FIELD_u_initial AIA_PP_MARK(R)
/* class of field f (L, R, or 0 if the kernel does not implement it) -> 0/1 */
#define AIA_K_CLASS(f) AIA_PP_CLASS(AIA_K_FIELD_##f)
#define AIA_K_LOADED(f) AIA_PP_CAT(AIA_K_LOADED_, AIA_K_CLASS(f))
#define AIA_K_LOADED_L 1
#define AIA_K_LOADED_R 0
#define AIA_K_LOADED_0 0
#define AIA_K_IN(f) AIA_PP_CAT(AIA_K_IN_, AIA_K_CLASS(f))
#define AIA_K_IN_L 1
#define AIA_K_IN_R 1
#define AIA_K_IN_0 0

/* 1 if every field the batch kernel does not implement is at its default
 * (generated: AIA_K_FIELD_* above), so that the kernel and the lean run may
 * take the configuration; a NaN is never a default */
static int aia_kernel_fields_ok(const aia_ctrl_config *g)
{
    int ok = 1;
#define AIA_K_DFLT_R(name, dflt) AIA_PP_IFNOT(AIA_K_IN(name))(ok &= g->name == (aia_real)(dflt);)
#define AIA_K_DFLT_E(name, type, dflt) AIA_PP_IFNOT(AIA_K_IN(name))(ok &= g->name == (dflt);)
    AIA_CTRL_CONFIG_FIELDS(AIA_K_DFLT_R, AIA_K_DFLT_E)
#undef AIA_K_DFLT_R
#undef AIA_K_DFLT_E
    return ok;
}

/*
 * Instruction sets: with GCC on x86-64 the loops of aia_sim_run and the batch
 * kernels are compiled for AVX-512F, AVX2 and the baseline (target_clones,
 * an ifunc picks one at load time): the same IEEE operations (no FMA with
 * -ffp-contract=off), in VEX/EVEX encoding (three operands, no register
 * copies; 32 registers with AVX-512) and, in the kernels, on wider vectors.
 * -DAIA_NO_CLONES compiles the baseline only.
 */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(AIA_NO_CLONES)
#define AIA_CLONE_ATTR __attribute__((target_clones("avx512f", "avx2", "default")))
/*
 * GCC does not always put a vzeroupper on the way out of the AVX clones
 * (seen with GCC 12 without LTO): the upper halves of the vector registers
 * then stay dirty and every legacy-SSE instruction after the call (glibc's
 * cosh, for one) pays a false dependency, 8x slower.  The callers of the
 * clones clear them themselves (AIA_AFTER_CLONE).
 */
__attribute__((target("avx"))) static void aia_avx_upper_clear(void)
{
    __builtin_ia32_vzeroupper();
}
#define AIA_AFTER_CLONE()                                                                \
    do {                                                                                 \
        if (__builtin_cpu_supports("avx")) {                                             \
            aia_avx_upper_clear();                                                       \
        }                                                                                \
    } while (0)
#else
#define AIA_CLONE_ATTR
#define AIA_AFTER_CLONE() ((void)0)
#endif

/* Largest linear plant order aia_sim_run keeps in registers. */
#define AIA_RUN_NREG 4
/* GCC's straight-line (SLP) vectoriser packs scalars of the run loop into
 * vectors through the stack, on the loop-carried chains (value-safe, but
 * aia_sim_run took 1.2x as long on AMD Zen 3); the batch kernel is
 * vectorised by the loop vectoriser and keeps it */
#if defined(__GNUC__) && !defined(__clang__)
#define AIA_RUN_ATTR __attribute__((optimize("no-tree-slp-vectorize")))
#else
#define AIA_RUN_ATTR
#endif
/* Samples per chunk of aia_sim_run (closed loop, then the chunk's summary). */
#define AIA_RUN_SUMBLK 64

/* Accumulators of a run's summary in aia_sim_run (aia_sum_body.h). */
typedef struct {
    AIA_ACC_OUT(AIA_X_REAL)
    AIA_ACC_AUX(AIA_X_REAL)
    long last_out, n_sat, n_rev;
} aia_run_sumacc;

/* What the summary of sample k0 + j reads (aia_sum_body.h), recorded by the
 * closed loop of a chunk: y_k, the saturation flag and the gains after the
 * step at [j]; u_k at u[j + 1], the held input u_{k-1} at u[j]. */
typedef struct {
    aia_real r[AIA_RUN_SUMBLK]; /* r_k, generated for the chunk (aia_ref_fill) */
    aia_real y[AIA_RUN_SUMBLK], u[AIA_RUN_SUMBLK + 1];
    aia_real kp[AIA_RUN_SUMBLK], ki[AIA_RUN_SUMBLK], kd[AIA_RUN_SUMBLK];
    unsigned char sat[AIA_RUN_SUMBLK];
} aia_run_sumbuf;

/*
 * The positioning figures (aia_sim.h, opts.pos = 1): constants, accumulators,
 * the update of the samples of a chunk and the figures at the end.
 * aia_sim_run, the pneumatic lanes of a batch (aia_plane) and
 * aia_sim_ext_end compute them; the linear batch kernel does not take such
 * runs (aia_kernel_eligible).
 */
typedef struct {
    aia_real srf, sgn, band_w, allow, stop_lo, stop_hi, load_tol, u_open;
    long L, w0, kl; /* end of the positioning part, window start, first sample of load_err */
} aia_pos_consts;

typedef struct {
    aia_real os, wmax, wmin, wsae, t_arr, lmax, pvo;
    long last_out_w, last_out_l, n_vrev, n_stop;
} aia_pos_acc;

static void aia_pos_init(aia_pos_consts *c, aia_pos_acc *a, const aia_sim_opts *o,
                         const aia_run_consts *rc)
{
    const aia_real ad = rc->delta >= 0 ? rc->delta : -rc->delta;
    const aia_real bw = o->settle_band * ad, al = o->os_fraction * ad;
    c->srf = rc->srf;
    c->sgn = rc->sgn;
    c->band_w = bw > o->settle_floor ? bw : o->settle_floor;
    c->allow = al > o->os_floor ? al : o->os_floor;
    c->stop_lo = o->stop_lo;
    c->stop_hi = o->stop_hi;
    c->load_tol = o->load_tol;
    c->u_open = o->u_open;
    c->L = (o->load_at >= 0 && o->load_at < o->n_steps) ? o->load_at : o->n_steps;
    c->w0 = o->win_start;
    c->kl = c->L + o->load_settle;
    a->os = 0;
    a->wmax = -INFINITY;
    a->wmin = INFINITY;
    a->wsae = 0;
    a->t_arr = AIA_NAN;
    a->lmax = -INFINITY;
    a->pvo = 0;
    a->last_out_w = a->last_out_l = -1;
    a->n_vrev = a->n_stop = 0;
}

/* the samples k0 <= k < k1 (what aia_run_sumbuf holds of them) */
static void aia_pos_chunk(aia_pos_acc *a, const aia_pos_consts *c, const aia_run_sumbuf *b,
                          long k0, long k1, aia_real dt)
{
    long k;
    for (k = k0; k < k1; k++) {
        const long j = k - k0;
        const aia_real y = b->y[j], u = b->u[j + 1];
        const aia_real e = b->r[j] - y;
        const aia_real ae = e >= 0 ? e : -e;
        const aia_real au = u >= 0 ? u : -u;
        if (k < c->L) {
            const aia_real dev = c->sgn * y - c->srf;
            if (k >= c->w0) {
                a->wmax = e > a->wmax ? e : a->wmax;
                a->wmin = e < a->wmin ? e : a->wmin;
                a->wsae = a->wsae + ae;
            }
            if (dev > a->os) {
                a->os = dev;
            }
            if ((dev >= 0 ? dev : -dev) > c->band_w) {
                a->last_out_w = k;
            }
            if (a->t_arr != a->t_arr && dev >= 0) {
                a->t_arr = (aia_real)k * dt;
            }
        } else {
            if (ae > c->load_tol) {
                a->last_out_l = k;
            }
            if (k >= c->kl && ae > a->lmax) {
                a->lmax = ae;
            }
        }
        if (y <= c->stop_lo || y >= c->stop_hi) {
            a->n_stop++;
        }
        if (au >= c->u_open && u != 0) {
            const aia_real sv = u > 0 ? (aia_real)1 : (aia_real)-1;
            if (a->pvo != 0 && sv != a->pvo) {
                a->n_vrev++;
            }
            a->pvo = sv;
        }
    }
}

/* The positioning figures into sum (after aia_sum_finish); a NULL a: none (pos = 0). */
static void aia_pos_finish(aia_summary *sum, const aia_pos_consts *c, const aia_pos_acc *a,
                           const aia_sim_opts *o, long diverged_at)
{
    const long n = o->n_steps;
    const aia_real dt = o->dt;
    if (sum == NULL) {
        return;
    }
    if (a == NULL || !o->pos) {
        return;
    }
    sum->n_valve_reversals = a->n_vrev;
    sum->n_stop = a->n_stop;
    sum->hunt_pp = sum->hunt_mean_abs_e = AIA_NAN;
    if (diverged_at >= 0) {
        return;
    }
    if (c->w0 < c->L) {
        sum->hunt_pp = a->wmax - a->wmin;
        sum->hunt_mean_abs_e = a->wsae / (aia_real)(c->L - c->w0);
    }
    sum->overshoot_abs = a->os;
    sum->overshoot_excess = a->os > c->allow ? a->os - c->allow : 0;
    sum->settling_time_w = a->last_out_w == c->L - 1 ? AIA_NAN : (aia_real)(a->last_out_w + 1) * dt;
    sum->t_arrive = a->t_arr;
    if (c->L < n) {
        sum->load_err = c->kl < n ? a->lmax : AIA_NAN;
        sum->load_recovery = a->last_out_l == n - 1   ? (aia_real)INFINITY
                             : a->last_out_l < 0      ? (aia_real)0
                                                      : (aia_real)(a->last_out_l - c->L + 1) * dt;
    }
    AIA_CANON(sum->hunt_pp);
    AIA_CANON(sum->hunt_mean_abs_e);
    AIA_CANON(sum->overshoot_abs);
    AIA_CANON(sum->overshoot_excess);
    AIA_CANON(sum->settling_time_w);
    AIA_CANON(sum->load_err);
}

/*
 * Step 5 of aia_sim.h (aia_sum_body.h) for the samples k0 <= k < k1 of a run.
 * Functions of their own (with and without the hunting figures): their loop
 * has the registers to itself.
 */
AIA_INLINE void aia_run_sum_loop(aia_run_sumacc *acc, const aia_run_consts *rc,
                                 const aia_run_sumbuf *b, long k0, long k1,
                                 aia_real dt, const int H)
{
#define AIA_X_LOCAL(f) aia_real a_##f = acc->f;
    AIA_ACC_OUT(AIA_X_LOCAL)
    AIA_ACC_AUX(AIA_X_LOCAL)
#undef AIA_X_LOCAL
    long a_last_out = acc->last_out, a_n_sat = acc->n_sat, a_n_rev = acc->n_rev, k;
    for (k = k0; k < k1; k++) {
        const aia_real t = (aia_real)k * dt;
        const long j = k - k0;
#define AIA_S(f) (a_##f)
#define AIA_S_LIVE 1
#define AIA_S_T t
#define AIA_S_DT dt
#define AIA_S_RK b->r[j]
#define AIA_S_YK b->y[j]
#define AIA_S_UK b->u[j + 1]
#define AIA_S_UP b->u[j]
#define AIA_S_KR ((aia_real)k)
#define AIA_S_KP b->kp[j]
#define AIA_S_KI b->ki[j]
#define AIA_S_KD b->kd[j]
#define AIA_S_SAT b->sat[j]
#define AIA_S_C(f) (rc->f)
#define AIA_S_HDT ((aia_real)0.5 * dt)
#define AIA_S_OUT() (a_last_out = k)
#define AIA_S_NSAT() (a_n_sat++)
#define AIA_S_NREV() (a_n_rev++)
#define AIA_S_HUNT H
#define AIA_S_RISE(bb)                                                                   \
    do {                                                                                 \
        if ((bb) == 1) {                                                                 \
            a_t10 = AIA_RISE_TIME(k, t, dt, rc->lvl10, a_py, b->y[j]);                   \
        } else {                                                                         \
            a_t90 = AIA_RISE_TIME(k, t, dt, rc->lvl90, a_py, b->y[j]);                   \
        }                                                                                \
    } while (0)
#include "aia_sum_body.h"
#include "aia_sum_body_undef.h"
    }
#define AIA_X_BACK(f) acc->f = a_##f;
    AIA_ACC_OUT(AIA_X_BACK)
    AIA_ACC_AUX(AIA_X_BACK)
#undef AIA_X_BACK
    acc->last_out = a_last_out;
    acc->n_sat = a_n_sat;
    acc->n_rev = a_n_rev;
}

#if defined(__GNUC__)
#define AIA_NOINLINE __attribute__((noinline))
#else
#define AIA_NOINLINE
#endif
#define AIA_SUM_DEF(name, H)                                                             \
    AIA_NOINLINE AIA_CLONE_ATTR AIA_RUN_ATTR static void name(                           \
        aia_run_sumacc *acc, const aia_run_consts *rc,                                   \
        const aia_run_sumbuf *b, long k0, long k1, aia_real dt)                          \
    {                                                                                    \
        aia_run_sum_loop(acc, rc, b, k0, k1, dt, H);                                     \
    }
AIA_SUM_DEF(aia_run_sum_chunk, 0)
AIA_SUM_DEF(aia_run_sum_chunk_h, 1)

/* x <- A x + B u on the plant held in locals (aia_lss_advance, term for term) */
#define AIA_RUN_LSS_ADVANCE()                                                            \
    do {                                                                                 \
        aia_real xn[AIA_RUN_NREG];                                                       \
        for (i = 0; i < N; i++) {                                                        \
            aia_real a = 0;                                                              \
            for (jj = 0; jj < N; jj++) {                                                 \
                a += pa[i * N + jj] * px[jj];                                            \
            }                                                                            \
            xn[i] = a + pb[i] * u;                                                       \
        }                                                                                \
        for (i = 0; i < N; i++) {                                                        \
            px[i] = xn[i];                                                               \
        }                                                                                \
    } while (0)

/*
 * The loop of aia_sim_run.  N > 0: a linear plant of order N, held in local
 * variables (the arithmetic of aia_lss_output / aia_lss_advance in
 * aia_plant.c, term for term); N == 0: any plant, through aia_plant_output /
 * aia_plant_advance.  The controller state lives in locals s_* for the run
 * and is written back on every exit.  FEAT: the AIA_B_GATEs compiled in (a
 * gate of a feature not in FEAT is false: the caller knows the run does not
 * need it, aia_lane_features).
 */
AIA_RUN_ATTR AIA_INLINE aia_status aia_run_loop(aia_ctrl *ctrl, aia_plant *plant,
                                                const aia_sim_opts *opts, const aia_ref *ref,
                                                aia_trace *tr, aia_summary *sum, const int N,
                                                const unsigned FEAT)
{
    const aia_ctrl_config cf = ctrl->cfg;
    const long n = opts->n_steps;
    const aia_real dt = opts->dt;
    const int dl = opts->delay_samples;
    const aia_real noise = opts->noise_std, yq = opts->y_quantum, dlim = opts->diverge_limit;
    aia_real ring[AIA_MAX_DELAY + 1];
    aia_real pa[AIA_RUN_NREG * AIA_RUN_NREG], pb[AIA_RUN_NREG], pc[AIA_RUN_NREG];
    aia_real px[AIA_RUN_NREG], pd = 0;
    aia_real u_held = ctrl->u, y_first = 0, y = 0;
    aia_run_consts rc;
    aia_run_acc acc;
    aia_run_sumacc sa;
    aia_pos_consts pos_c;
    aia_pos_acc pos_a;
    aia_run_sumbuf sb;
    long k, k0, n_faults = 0, diverged_at = -1, rcur = 0;
    uint64_t rs = opts->noise_seed;
    aia_status st = AIA_OK;
    int i, jj, substeps = 1;
    const int sensor = dl > 0 || noise > 0 || yq > 0;
    const int lim_on = dlim < INFINITY;
    /* controller state */
    aia_real s_kp = ctrl->kp, s_ki = ctrl->ki, s_kd = ctrl->kd, s_integ = ctrl->integ;
    aia_real s_deriv = ctrl->deriv, s_e = ctrl->e, s_p_term = ctrl->p_term;
    aia_real s_i_term = ctrl->i_term, s_d_term = ctrl->d_term, s_u_unsat = ctrl->u_unsat;
    aia_real s_u = ctrl->u, s_eta = ctrl->eta, s_prev_y = ctrl->prev_y, s_prev_e = ctrl->prev_e;
    const aia_real s_tau = ctrl->tau;
    aia_real s_r_f = ctrl->r_f;
    int s_in_band = ctrl->in_band;
    aia_real s_hold_t = ctrl->hold_t;
    aia_land_state s_land = ctrl->land;
    unsigned int s_flags = ctrl->flags;
    unsigned long s_n_steps = ctrl->n_steps, s_n_faults = ctrl->n_faults;

    memset(&sa, 0, sizeof sa);
    sa.t10 = sa.t90 = AIA_NAN;
    sa.wmax = -INFINITY;
    sa.wmin = INFINITY;
    sa.last_out = -1;
    if (N > 0) {
        const aia_lss *l = &plant->m.lss;
        substeps = l->substeps;
        for (i = 0; i < N; i++) {
            for (jj = 0; jj < N; jj++) {
                pa[i * N + jj] = l->A[i * N + jj];
            }
            pb[i] = l->B[i];
            pc[i] = l->C[i];
            px[i] = l->x[i];
        }
        pd = l->D;
    }
    aia_run_consts_init(&rc, opts, aia_ref_at(ref, n - 1));
    aia_pos_init(&pos_c, &pos_a, opts, &rc);

    /* The samples are stepped in chunks of at most AIA_RUN_SUMBLK: first the
     * closed loop (steps 1-4 and 6 of aia_sim.h), which records what the
     * summary reads (aia_run_sumbuf), then the summary (step 5) of the chunk
     * in a loop of its own.  The accumulators see the same values in the
     * same order as in one fused loop, so the figures are the same bits; the
     * loop-carried chains of the closed loop (x -> y -> e -> K -> u -> x) no
     * longer share the registers with two dozen accumulators (on AMD Zen 3
     * they were spilled to the stack and every step paid store-to-load
     * forwarding on its critical path). */
    for (k0 = 0; k0 < n && diverged_at < 0 && st == AIA_OK; k0 = k) {
        const long k1 = (n - k0 < AIA_RUN_SUMBLK) ? n : k0 + AIA_RUN_SUMBLK;
        sb.u[0] = u_held;
        (void)aia_ref_fill(ref, &rcur, k0, k1 - k0, sb.r, 1);
        for (k = k0; k < k1; k++) {
            aia_real ym, u;
            int fault;
            /* 1. plant output */
            if (N > 0) {
                aia_real a = 0;
                for (i = 0; i < N; i++) {
                    a += pc[i] * px[i];
                }
                y = a + pd * u_held;
            } else {
                st = aia_plant_output(plant, u_held, &y);
                if (st != AIA_OK) {
                    break;
                }
            }
            /* a non-finite r_k is not a divergence: the controller reports it as a fault */
            if (!isfinite(y) || (lim_on && AIA_DIVERGED(sb.r[k - k0], y, dlim))) {
                diverged_at = k;
                break;
            }
            /* 2. sensor */
            ym = y;
            if (sensor) {
                if (k == 0) {
                    y_first = y;
                }
                if (dl > 0) {
                    ring[k % (dl + 1)] = y;
                    ym = (k >= dl) ? ring[(k - dl) % (dl + 1)] : y_first;
                }
                if (noise > 0) {
                    ym = ym + (aia_real)((double)noise * aia_gauss(&rs));
                }
                if (yq > 0) {
                    ym = yq * aia_round_away(ym / yq);
                }
            }
            /* 3. controller */
#define AIA_B_CF(f) (cf.f)
#define AIA_B_ST(f) (s_##f)
#define AIA_B_R sb.r[k - k0]
#define AIA_B_Y ym
#define AIA_B_FIRST (s_n_steps == 0)
#define AIA_B_SQRT_EMAX AIA_SQRT(cf.e_max)
#include "aia_ctrl_body_scalar.h"
#undef AIA_B_GATE
#define AIA_B_GATE(feature, cond) ((((FEAT) & (feature)) != 0) && (cond))
#define AIA_B_SET(f, v) (s_##f = (v))
#define AIA_B_COUNT(ok, bad)                                                             \
    do {                                                                                 \
        s_n_steps += (unsigned long)(ok);                                                \
        s_n_faults += (unsigned long)(bad);                                              \
    } while (0)
#define AIA_B_UOUT u
#define AIA_B_FAULT fault
#include "aia_ctrl_body.h"
#include "aia_ctrl_body_undef.h"
            n_faults += fault;
            /* 4. trace */
            if (tr != NULL) {
                AIA_TRACE_PUT(tr, k, y, ym, u, s_kp, s_ki, s_kd, s_eta, s_i_term, s_flags);
            }
            /* what the summary of this sample reads */
            sb.y[k - k0] = y;
            sb.u[k - k0 + 1] = u;
            sb.kp[k - k0] = s_kp;
            sb.ki[k - k0] = s_ki;
            sb.kd[k - k0] = s_kd;
            sb.sat[k - k0] = (s_flags & (AIA_FLAG_SAT_HIGH | AIA_FLAG_SAT_LOW)) != 0;
            /* 6. plant */
            if (N > 0) {
                int s;
                AIA_RUN_LSS_ADVANCE();
                if (AIA_UNLIKELY(substeps > 1)) {
                    for (s = 1; s < substeps; s++) {
                        AIA_RUN_LSS_ADVANCE();
                    }
                }
            } else {
                st = aia_plant_advance(plant, u, dt);
                if (st != AIA_OK) {
                    k++; /* sample k is complete but for the plant: it is summarised */
                    break;
                }
            }
            u_held = u;
        }
        /* 5. summary of the samples k0 .. k-1 of this chunk */
        if (opts->hunt) {
            aia_run_sum_chunk_h(&sa, &rc, &sb, k0, k, dt);
        } else {
            aia_run_sum_chunk(&sa, &rc, &sb, k0, k, dt);
        }
        if (opts->pos) {
            aia_pos_chunk(&pos_a, &pos_c, &sb, k0, k, dt);
        }
    }

    /* write back */
    ctrl->kp = s_kp;
    ctrl->ki = s_ki;
    ctrl->kd = s_kd;
    ctrl->integ = s_integ;
    ctrl->deriv = s_deriv;
    ctrl->e = s_e;
    ctrl->p_term = s_p_term;
    ctrl->i_term = s_i_term;
    ctrl->d_term = s_d_term;
    ctrl->u_unsat = s_u_unsat;
    ctrl->u = s_u;
    ctrl->eta = s_eta;
    ctrl->prev_y = s_prev_y;
    ctrl->prev_e = s_prev_e;
    ctrl->r_f = s_r_f;
    ctrl->in_band = s_in_band;
    ctrl->hold_t = s_hold_t;
    ctrl->land = s_land;
    ctrl->flags = s_flags;
    ctrl->n_steps = s_n_steps;
    ctrl->n_faults = s_n_faults;
    if (N > 0) {
        for (i = 0; i < N; i++) {
            plant->m.lss.x[i] = px[i];
        }
    }
    aia_lss_canon(plant);
    if (st != AIA_OK) {
        return st; /* a plant error: the run stops where it happened */
    }

    if (diverged_at >= 0) {
        aia_trace_fill_nan(tr, diverged_at, n);
    }
#define AIA_X_ACC_SET(f) acc.f = sa.f;
    AIA_ACC_OUT(AIA_X_ACC_SET)
#undef AIA_X_ACC_SET
    acc.y_last = y;
    acc.n_rev = sa.n_rev;
    acc.last_out = sa.last_out;
    acc.n_sat = sa.n_sat;
    acc.n_faults = n_faults;
    acc.diverged_at = diverged_at;
    aia_sum_finish(sum, &rc, &acc, opts, ctrl);
    aia_pos_finish(sum, &pos_c, &pos_a, opts, diverged_at);
    return diverged_at >= 0 ? AIA_WARN_DIVERGED : AIA_OK;
}

/* Variants of the loop: plant order (0: any plant, through aia_plant.h) and
 * features (as in the kernel, an AIA_B_GATE of a feature no configuration of
 * the variant needs is compiled out: fewer branches, fewer live values).
 * The hunting figures are a run-time choice of the summary (the loop only
 * records the gains). */
#define AIA_RUN_FULL ((AIA_KF_FULL | AIA_KF_POS) & ~AIA_KF_HUNT)
#define AIA_RUN_DEF(name, N, FEAT, ATTR)                                                 \
    ATTR AIA_RUN_ATTR static aia_status name(aia_ctrl *c, aia_plant *p,                   \
                                             const aia_sim_opts *o, const aia_ref *r,    \
                                             aia_trace *tr, aia_summary *s)              \
    {                                                                                    \
        return aia_run_loop(c, p, o, r, tr, s, N, FEAT);                                 \
    }
#define AIA_NO_ATTR
/* any plant (the pneumatic plant's own code dominates): the baseline only */
AIA_RUN_DEF(aia_run_any, 0, AIA_RUN_FULL, AIA_NO_ATTR)
AIA_RUN_DEF(aia_run_lss1, 1, AIA_RUN_FULL, AIA_CLONE_ATTR)
AIA_RUN_DEF(aia_run_lss2, 2, AIA_RUN_FULL, AIA_CLONE_ATTR)
AIA_RUN_DEF(aia_run_lss3, 3, AIA_RUN_FULL, AIA_CLONE_ATTR)
AIA_RUN_DEF(aia_run_lss4, 4, AIA_RUN_FULL, AIA_CLONE_ATTR)
AIA_RUN_DEF(aia_run_lss1_lean, 1, AIA_KF_LEAN, AIA_CLONE_ATTR)
AIA_RUN_DEF(aia_run_lss2_lean, 2, AIA_KF_LEAN, AIA_CLONE_ATTR)
AIA_RUN_DEF(aia_run_lss3_lean, 3, AIA_KF_LEAN, AIA_CLONE_ATTR)
AIA_RUN_DEF(aia_run_lss4_lean, 4, AIA_KF_LEAN, AIA_CLONE_ATTR)

/* The loop variant for a valid, initialised run. */
static aia_status aia_run_dispatch(aia_ctrl *ctrl, aia_plant *plant, const aia_sim_opts *opts,
                                   const aia_ref *r, aia_trace *tr, aia_summary *sum)
{
    /* the quantiser is not gated in the scalar loop, the hunting figures are
     * chosen at run time */
    const unsigned f = aia_lane_features(&ctrl->cfg, opts) & ~(AIA_KF_QUANT | AIA_KF_HUNT);
    const int lean = (f & ~AIA_KF_LEAN) == 0 && aia_kernel_fields_ok(&ctrl->cfg);
    aia_status (*run)(aia_ctrl *, aia_plant *, const aia_sim_opts *, const aia_ref *,
                      aia_trace *, aia_summary *);
    aia_status st;
    if (plant->kind == AIA_PLANT_LSS && plant->m.lss.substeps >= 1 && plant->m.lss.n >= 1 &&
        plant->m.lss.n <= AIA_RUN_NREG && plant->m.lss.delay_len == 0) {
        switch (plant->m.lss.n) {
        case 1: run = lean ? aia_run_lss1_lean : aia_run_lss1; break;
        case 2: run = lean ? aia_run_lss2_lean : aia_run_lss2; break;
        case 3: run = lean ? aia_run_lss3_lean : aia_run_lss3; break;
        default: run = lean ? aia_run_lss4_lean : aia_run_lss4; break;
        }
        st = run(ctrl, plant, opts, r, tr, sum);
        AIA_AFTER_CLONE();
        return st;
    }
    st = aia_run_any(ctrl, plant, opts, r, tr, sum);
    AIA_AFTER_CLONE(); /* its summary chunks are clones */
    return st;
}

aia_status aia_sim_run_ref(aia_ctrl *ctrl, aia_plant *plant, const aia_sim_opts *opts,
                           const aia_ref *r, aia_trace *tr, aia_summary *sum)
{
    aia_status st;
    if (ctrl == NULL || plant == NULL || opts == NULL || r == NULL) {
        return AIA_ERR_NULL;
    }
    st = aia_sim_opts_check(opts);
    if (st != AIA_OK) {
        return st;
    }
    st = aia_ref_check(r, opts->dt);
    if (st != AIA_OK) {
        return st;
    }
    if (ctrl->cfg.dt != opts->dt) {
        return AIA_ERR_DT_MISMATCH;
    }
    st = aia_plant_check(plant, opts->dt); /* a struct aia_plant_from_* did not build is refused */
    if (st != AIA_OK) {
        return st;
    }
    if (ctrl->initialised != AIA_CTRL_MAGIC) {
        /* the first sample meets the controller's error, unless y_0 already
         * stops the run */
        aia_run_consts rc;
        aia_run_acc acc;
        aia_real y = 0;
        st = aia_plant_output(plant, ctrl->u, &y);
        if (st != AIA_OK) {
            return st;
        }
        if (!AIA_DIVERGED(aia_ref_at(r, 0), y, opts->diverge_limit)) {
            return AIA_ERR_STATE;
        }
        aia_trace_fill_nan(tr, 0, opts->n_steps);
        aia_run_consts_init(&rc, opts, aia_ref_at(r, opts->n_steps - 1));
        memset(&acc, 0, sizeof acc);
        acc.diverged_at = 0;
        aia_sum_finish(sum, &rc, &acc, opts, ctrl);
        {
            aia_pos_consts pc;
            aia_pos_acc pa;
            aia_pos_init(&pc, &pa, opts, &rc);
            aia_pos_finish(sum, &pc, &pa, opts, 0);
        }
        return AIA_WARN_DIVERGED;
    }
    return aia_run_dispatch(ctrl, plant, opts, r, tr, sum);
}

/* the caller's array of samples as a reference of the run's period */
static aia_ref aia_ref_of_samples(const aia_real *r, aia_real dt)
{
    aia_ref ref;
    (void)aia_ref_samples(&ref, r, (double)dt);
    return ref;
}

aia_status aia_sim_run(aia_ctrl *ctrl, aia_plant *plant, const aia_sim_opts *opts,
                       const aia_real *r, aia_trace *tr, aia_summary *sum)
{
    aia_ref ref;
    if (ctrl == NULL || plant == NULL || opts == NULL || r == NULL) {
        return AIA_ERR_NULL;
    }
    ref = aia_ref_of_samples(r, opts->dt);
    return aia_sim_run_ref(ctrl, plant, opts, &ref, tr, sum);
}

/* ================================================================= batch */

/*
 * The batch kernel.  Runs whose plant is linear (order <= AIA_KN_TOP) and
 * whose sensor has no noise and no delay are packed into blocks of AIA_BLK
 * lanes, a structure of arrays (aia_blk), and stepped in lockstep: one
 * sample of the block is a loop over the lanes whose body is the plant
 * output, the divergence test, the quantiser, aia_ctrl_body.h,
 * aia_sum_body.h and the plant update.  GCC vectorises that loop: the
 * conditions become selects (if-conversion; -fno-trapping-math for this
 * file, see CMakeLists.txt), a lane whose run has stopped (diverged, or
 * n_steps reached) is frozen by a mask.  To leave no conditional memory
 * access (which would need masked loads and stores, absent from SSE2), the
 * block is a local variable of the kernel (so every access is known to be in
 * bounds), and every field of a lane is read first and written last.
 * Lanes of a lower plant order are padded with zeros, which is exact: the
 * accumulations start from +0, so they are never -0 and adding +0 products
 * changes nothing, and padded states are held at +0.
 * Each kernel is compiled for one plant order class and one feature set
 * (AIA_KF_*: work no lane of the block needs is left out at compile time),
 * and, with GCC on x86-64, cloned for AVX-512F, AVX2 and the baseline with
 * an ifunc (target_clones): the same IEEE operations on wider vectors.
 * Stack: one aia_blk (24 KB in double, 25 KB in float).
 */
#if AIA_REAL_IS_FLOAT
typedef int32_t aia_lint; /* lane integers as wide as aia_real: one vector type */
typedef uint32_t aia_luint;
#else
typedef int64_t aia_lint;
typedef uint64_t aia_luint;
#endif
#if AIA_REAL_IS_FLOAT
typedef uint32_t aia_rbits; /* the bits of an aia_real */
#else
typedef uint64_t aia_rbits;
#endif
/* samples per kernel chunk: the lane counters stay far from overflow */
#define AIA_KCHUNK 1048576L
/* samples of the references generated at a time for the lanes of a block (aia_ref_fill) */
#define AIA_RBLK 128

/* lanes of a block: two AVX-512 vectors of aia_real (independent work for
 * the out-of-order core; more lanes measured no faster) */
#ifndef AIA_BLK
#if AIA_REAL_IS_FLOAT
#define AIA_BLK 32
#else
#define AIA_BLK 16
#endif
#endif
/* fewer runs than this in a block, or runs all shorter than this, take
 * aia_sim_run instead */
#define AIA_BLK_MIN 5
#define AIA_BLK_MIN_STEPS 16
#if AIA_MAX_ORDER < 8
#define AIA_KN_TOP AIA_MAX_ORDER
#else
#define AIA_KN_TOP 8
#endif
#if AIA_KN_TOP < 3
#define AIA_KN_LOW AIA_KN_TOP
#else
#define AIA_KN_LOW 3
#endif

#define AIA_KERNEL_ATTR AIA_CLONE_ATTR

/*
 * The fields of a kernel lane, listed once (X-macros): each list generates
 * the block's arrays (aia_blk, aia_lanes), their load from the runs
 * (aia_blk_load), the lane-local variables of a sample (aia_kern_steps) and
 * the store back (aia_blk_store).
 *  - AIA_K_CFG: the aia_ctrl_config fields aia_ctrl_body.h reads through
 *    AIA_B_CF in a kernel lane (class L of AIA_K_FIELD_* below), generated
 *    from AIA_CTRL_CONFIG_FIELDS: AIA_K_R(f) for a real, AIA_K_I(f) for an
 *    enumeration (kept as an aia_lint, one vector type), both defined by the
 *    user of the list; lane array c_f, local c_f.  A local no body reads
 *    fails the build (-Wunused-variable), so the list cannot grow stale.
 *  - AIA_K_DERIVED(R): per-run constants computed in aia_blk_load (the
 *    defaults of aia_ctrl_body.h) and read as K->c_f[l].
 *  - AIA_K_STATE(R): the aia_ctrl state fields f of the controller body,
 *    lane array s_f, local s_f (AIA_B_ST).
 *  - AIA_ACC_OUT and AIA_ACC_AUX (above): the summary accumulators, lane
 *    array f, local a_f (AIA_S).
 */
#define AIA_K_CFG_R(name, dflt) AIA_PP_IF(AIA_K_LOADED(name))(AIA_K_R(name))
#define AIA_K_CFG_E(name, type, dflt) AIA_PP_IF(AIA_K_LOADED(name))(AIA_K_I(name))
#define AIA_K_CFG AIA_CTRL_CONFIG_FIELDS(AIA_K_CFG_R, AIA_K_CFG_E)
/* a field the kernel does not implement: a constant at its default in a lane */
#define AIA_K_OFF_R(name, dflt)                                                          \
    AIA_PP_IFNOT(AIA_K_IN(name))(const aia_real c_##name = (aia_real)(dflt); (void)c_##name;)
#define AIA_K_OFF_E(name, type, dflt)                                                    \
    AIA_PP_IFNOT(AIA_K_IN(name))(const aia_lint c_##name = (dflt); (void)c_##name;)
#define AIA_K_DERIVED(R) R(sqrt_emax) R(elim) R(dz) R(tt) R(du) R(tau)
#define AIA_K_STATE(R) R(kp) R(ki) R(kd) R(integ) R(deriv) R(e) R(p_term) R(i_term) \
    R(d_term) R(u_unsat) R(u) R(eta) R(prev_y) R(prev_e)
#define AIA_X_LANE_C(f) aia_real c_##f[AIA_BLK];
#define AIA_X_LANE_CI(f) aia_lint c_##f[AIA_BLK];
#define AIA_X_LANE_S(f) aia_real s_##f[AIA_BLK];
#define AIA_X_LANE_A(f) aia_real f[AIA_BLK];

/* what a sample of the kernel updates, per lane */
typedef struct {
    AIA_K_STATE(AIA_X_LANE_S)
    aia_luint s_flags[AIA_BLK];
    aia_lint first[AIA_BLK], nfault[AIA_BLK], live[AIA_BLK], adv[AIA_BLK];
    aia_lint lastrel[AIA_BLK], divrel[AIA_BLK], nsat[AIA_BLK], ev[AIA_BLK], nrev[AIA_BLK];
    aia_real px[AIA_KN_TOP][AIA_BLK], uheld[AIA_BLK];
    AIA_ACC_OUT(AIA_X_LANE_A)
    AIA_ACC_AUX(AIA_X_LANE_A)
    aia_real evp[AIA_BLK], tym[AIA_BLK];
} aia_lanes;

typedef struct {
    /* controller configuration, its per-run constants (and the filter constant) */
#define AIA_K_R AIA_X_LANE_C
#define AIA_K_I AIA_X_LANE_CI
    AIA_K_CFG
#undef AIA_K_R
#undef AIA_K_I
    AIA_K_DERIVED(AIA_X_LANE_C)
    /* plant (A last: aia_blk_load clears only the rows the order class uses) */
    aia_real pB[AIA_KN_TOP][AIA_BLK];
    aia_real pC[AIA_KN_TOP][AIA_BLK], pD[AIA_BLK];
    aia_lint psub[AIA_BLK];
    aia_rbits pmask[AIA_KN_TOP][AIA_BLK]; /* all ones for the rows of the lane's order */
    /* run */
    aia_real dlim[AIA_BLK], yq[AIA_BLK], rk[AIA_BLK];
    aia_lint nrem[AIA_BLK];
    aia_real sgn[AIA_BLK], band[AIA_BLK], lvl10[AIA_BLK], lvl90[AIA_BLK], hdt[AIA_BLK];
    aia_real srf[AIA_BLK], s10[AIA_BLK], s90[AIA_BLK], w0[AIA_BLK];
    aia_lanes st;
    /* scalar bookkeeping */
    long last_out[AIA_BLK], div_at[AIA_BLK], n_sat[AIA_BLK], n_fault[AIA_BLK], n_rev[AIA_BLK];
    long n_steps[AIA_BLK];
    const aia_ref *rf[AIA_BLK];
    long rcur[AIA_BLK]; /* the generators' cursors */
    aia_trace *tr[AIA_BLK];
    long nmax, max_sub, rb0;
    int n_lanes, shared_r, any_trace;
    /* r of samples rb0 + j of lane l (lane 0 only for a shared reference) */
    aia_real rbuf[AIA_RBLK][AIA_BLK];
    aia_real pA[AIA_KN_TOP * AIA_KN_TOP][AIA_BLK];
} aia_blk;

/* the runs of one block */
typedef struct {
    int n_lanes, shared_r;
    aia_ctrl *c[AIA_BLK];
    aia_plant *p[AIA_BLK];
    const aia_sim_opts *o[AIA_BLK];
    aia_ref ref[AIA_BLK];
    aia_trace *tr[AIA_BLK];
    aia_summary *s[AIA_BLK];
} aia_blk_src;

/* Copy the runs into a zeroed block, padding plants to order N. */
static void aia_blk_load(aia_blk *K, const aia_blk_src *src, int N)
{
    aia_lanes *S = &K->st;
    int l, i, j;
    memset(K, 0, offsetof(aia_blk, pA) + (size_t)(N * N) * sizeof K->pA[0]);
    K->n_lanes = src->n_lanes;
    K->shared_r = src->shared_r;
    K->max_sub = 1;
    for (l = 0; l < src->n_lanes; l++) {
        const aia_ctrl *c = src->c[l];
        const aia_ctrl_config *g = &c->cfg;
        const aia_lss *p = &src->p[l]->m.lss;
        const aia_sim_opts *o = src->o[l];
        aia_run_consts rc;
        const int n = p->n;
#define AIA_X_LOAD_C(f) K->c_##f[l] = g->f;
#define AIA_X_LOAD_S(f) S->s_##f[l] = c->f;
#define AIA_K_R AIA_X_LOAD_C
#define AIA_K_I AIA_X_LOAD_C
        AIA_K_CFG
#undef AIA_K_R
#undef AIA_K_I
        AIA_K_STATE(AIA_X_LOAD_S)
#undef AIA_X_LOAD_C
#undef AIA_X_LOAD_S
        /* AIA_K_DERIVED: the defaults of aia_ctrl_body.h, once per run */
        K->c_sqrt_emax[l] = AIA_SQRT(g->e_max);
        K->c_tau[l] = c->tau;
        K->c_elim[l] = (g->clip_rule == AIA_CLIP_SQRT_EMAX) ? K->c_sqrt_emax[l] : g->e_max;
        K->c_dz[l] = (g->adapt_deadzone > 0) ? g->adapt_deadzone : -INFINITY;
        K->c_tt[l] = g->aw_tt > 0 ? g->aw_tt : g->dt;
        K->c_du[l] = g->slew_rate * g->dt;
        K->hdt[l] = (aia_real)0.5 * g->dt;
        S->s_flags[l] = c->flags;
        S->first[l] = c->n_steps == 0;
        for (i = 0; i < n; i++) {
            for (j = 0; j < n; j++) {
                K->pA[i * N + j][l] = p->A[i * n + j];
            }
            K->pB[i][l] = p->B[i];
            K->pC[i][l] = p->C[i];
            S->px[i][l] = p->x[i];
        }
        K->pD[l] = p->D;
        for (i = 0; i < n; i++) {
            K->pmask[i][l] = ~(aia_rbits)0;
        }
        K->psub[l] = p->substeps;
        if (p->substeps > K->max_sub) {
            K->max_sub = p->substeps;
        }
        K->dlim[l] = o->diverge_limit;
        K->yq[l] = o->y_quantum;
        S->uheld[l] = c->u;
        aia_run_consts_init(&rc, o, aia_ref_at(&src->ref[l], o->n_steps - 1));
        K->sgn[l] = rc.sgn;
        K->srf[l] = rc.srf;
        K->s10[l] = rc.s10;
        K->s90[l] = rc.s90;
        K->band[l] = rc.band;
        K->lvl10[l] = rc.lvl10;
        K->lvl90[l] = rc.lvl90;
        K->w0[l] = rc.w0;
        S->t10[l] = AIA_NAN;
        S->t90[l] = AIA_NAN;
        S->wmax[l] = -INFINITY;
        S->wmin[l] = INFINITY;
        K->rf[l] = &src->ref[l];
        K->rcur[l] = 0;
        K->tr[l] = src->tr[l];
        K->any_trace |= src->tr[l] != NULL;
        K->n_steps[l] = o->n_steps;
        if (o->n_steps > K->nmax) {
            K->nmax = o->n_steps;
        }
        K->last_out[l] = K->div_at[l] = -1;
    }
}

/* The references of samples ka <= k < kz (kz - ka <= AIA_RBLK) of the lanes
 * that reach them, into rbuf. */
static void aia_blk_ref_fill(aia_blk *K, long ka, long kz)
{
    int l;
    K->rb0 = ka;
    for (l = 0; l < (K->shared_r ? 1 : K->n_lanes); l++) {
        const long end = K->shared_r ? kz : (kz < K->n_steps[l] ? kz : K->n_steps[l]);
        if (end > ka) {
            (void)aia_ref_fill(K->rf[l], &K->rcur[l], ka, end - ka, &K->rbuf[0][l], AIA_BLK);
        }
    }
}

/* Lane counters of a chunk starting at sample k0. */
static void aia_blk_chunk_begin(aia_blk *K, long k0)
{
    aia_lanes *S = &K->st;
    int l;
    for (l = 0; l < K->n_lanes; l++) {
        const long rem = K->n_steps[l] - k0;
        K->nrem[l] = (aia_lint)(rem < 0 ? 0 : (rem > AIA_KCHUNK ? AIA_KCHUNK + 1 : rem));
        S->live[l] = K->div_at[l] < 0 && rem > 0;
        S->lastrel[l] = -1;
        S->divrel[l] = -1;
        S->nsat[l] = S->nfault[l] = S->nrev[l] = 0;
    }
}

static void aia_blk_chunk_end(aia_blk *K, long k0)
{
    const aia_lanes *S = &K->st;
    int l;
    for (l = 0; l < K->n_lanes; l++) {
        if (S->lastrel[l] >= 0) {
            K->last_out[l] = k0 + (long)S->lastrel[l];
        }
        if (S->divrel[l] >= 0) {
            K->div_at[l] = k0 + (long)S->divrel[l];
        }
        K->n_sat[l] += (long)S->nsat[l];
        K->n_fault[l] += (long)S->nfault[l];
        K->n_rev[l] += (long)S->nrev[l];
    }
}

/* Store every lane back: controller, plant, traces after a divergence, summary. */
static void aia_blk_store(const aia_blk *K, const aia_blk_src *src)
{
    const aia_lanes *S = &K->st;
    int l, i;
    for (l = 0; l < K->n_lanes; l++) {
        aia_ctrl *c = src->c[l];
        aia_lss *p = &src->p[l]->m.lss;
        const aia_sim_opts *o = src->o[l];
        aia_run_consts rc;
        aia_run_acc acc;
#define AIA_X_STORE_S(f) c->f = S->s_##f[l];
#define AIA_X_STORE_ACC(f) acc.f = S->f[l];
        AIA_K_STATE(AIA_X_STORE_S)
        c->flags = (unsigned int)S->s_flags[l];
        /* samples stepped: up to the divergence or all; the others faulted */
        c->n_steps += (unsigned long)((K->div_at[l] >= 0 ? K->div_at[l] : K->n_steps[l]) -
                                      K->n_fault[l]);
        c->n_faults += (unsigned long)K->n_fault[l];
        for (i = 0; i < p->n; i++) {
            p->x[i] = S->px[i][l];
        }
        aia_lss_canon(src->p[l]);
        if (K->div_at[l] >= 0) {
            aia_trace_fill_nan(src->tr[l], K->div_at[l], o->n_steps);
        }
        aia_run_consts_init(&rc, o, aia_ref_at(&src->ref[l], o->n_steps - 1));
        AIA_ACC_OUT(AIA_X_STORE_ACC)
#undef AIA_X_STORE_S
#undef AIA_X_STORE_ACC
        acc.y_last = S->py[l]; /* y of the last sample stepped (aia_sum_body.h) */
        acc.n_rev = K->n_rev[l];
        acc.last_out = K->last_out[l];
        acc.n_sat = K->n_sat[l];
        acc.n_faults = K->n_fault[l];
        acc.diverged_at = K->div_at[l];
        aia_sum_finish(src->s[l], &rc, &acc, o, c);
    }
}

/* x if m is all ones, +0 if m is 0 (bitwise: exact, and no branch) */
AIA_INLINE aia_real aia_keep(aia_real x, aia_rbits m)
{
    aia_rbits b;
    memcpy(&b, &x, sizeof b);
    b &= m;
    memcpy(&x, &b, sizeof x);
    return x;
}

/*
 * The plant update x <- A x + B u of a lane, padded rows held at +0.  At the
 * first sub-step of a stepped lane x is finite (else y would not be) and u is
 * finite, so a padded row is 0 + 0 x_0 + ... + 0 u = +0 by itself; later
 * sub-steps may start from an overflowed state, so there the padded rows are
 * cleared (mask != 0).
 */
#define AIA_K_PLANT_ADVANCE(x_in, x_out, u_, go, mask)                                   \
    do {                                                                                 \
        aia_real xn_[AIA_KN_TOP];                                                        \
        for (i = 0; i < N; i++) {                                                        \
            aia_real a_ = 0;                                                             \
            for (j = 0; j < N; j++) {                                                    \
                a_ += K->pA[i * N + j][l] * (x_in)[j];                                   \
            }                                                                            \
            xn_[i] = a_ + K->pB[i][l] * (u_);                                            \
        }                                                                                \
        for (i = 0; i < N; i++) {                                                        \
            (x_out)[i] = (go) ? ((mask) ? aia_keep(xn_[i], K->pmask[i][l]) : xn_[i])      \
                              : (x_in)[i];                                               \
        }                                                                                \
    } while (0)

/*
 * Samples k0 <= k < k1 of a block (k1 - k0 <= AIA_KCHUNK): one loop over the
 * lanes per sample, then the rare scalar parts (rise-time events, extra
 * plant sub-steps, traces).
 */
AIA_INLINE void aia_kern_steps(aia_blk *K, long kc, long k0, long k1, const int N,
                               const unsigned FEAT)
{
    long k;
    int l, i, j;
    for (k = k0; k < k1; k++) {
        const aia_real tk = (aia_real)k;
        const aia_lint kr = (aia_lint)(k - kc);
        const long kb = k - K->rb0;
        aia_lanes *const S = &K->st;
        aia_lint anyev = 0;
        if (K->shared_r) {
            const aia_real rv = K->rbuf[kb][0];
            for (l = 0; l < AIA_BLK; l++) {
                K->rk[l] = rv;
            }
        } else {
            for (l = 0; l < AIA_BLK; l++) {
                K->rk[l] = S->live[l] ? K->rbuf[kb][l] : 0;
            }
        }

        /* 2. the quantised measurement of this sample, in a loop of its own
         * (the plant output is computed again below, with the same
         * operations; in the main loop GCC would not if-convert it) */
        if (FEAT & AIA_KF_QUANT) {
            for (l = 0; l < AIA_BLK; l++) {
                const aia_real q = K->yq[l], uh = S->uheld[l];
                aia_real a = 0, y, qv;
                for (i = 0; i < N; i++) {
                    a += K->pC[i][l] * S->px[i][l];
                }
                y = a + K->pD[l] * uh;
                qv = q * aia_round_away(y / (q > 0 ? q : (aia_real)1));
                S->tym[l] = (q > 0) ? qv : y;
            }
        }

        for (l = 0; l < AIA_BLK; l++) {
#define AIA_K_LOAD_C(f) const aia_real c_##f = K->c_##f[l];
#define AIA_K_LOAD_CI(f) const aia_lint c_##f = K->c_##f[l];
#define AIA_K_LOAD_S(f) aia_real s_##f = S->s_##f[l];
#define AIA_K_STORE_S(f) S->s_##f[l] = s_##f;
#define AIA_K_LOAD_A(f) aia_real a_##f = S->f[l];
#define AIA_K_STORE_A(f) S->f[l] = a_##f;
#define AIA_K_R AIA_K_LOAD_C
#define AIA_K_I AIA_K_LOAD_CI
            AIA_K_CFG
#undef AIA_K_R
#undef AIA_K_I
            const aia_real s_tau = K->c_tau[l];
            /* the fields the kernel does not implement are at their defaults
             * in every lane (aia_kernel_fields_ok): constants, the code of
             * their features (AIA_KF_POS) is compiled out */
            AIA_CTRL_CONFIG_FIELDS(AIA_K_OFF_R, AIA_K_OFF_E)
            aia_real s_r_f = 0;
            aia_lint s_in_band = 0;
            aia_real s_hold_t = 0;
            aia_land_state s_land = {0, 0, 0, 0, 0, 0, 0, 0, 0};
            AIA_K_STATE(AIA_K_LOAD_S)
            AIA_ACC_OUT(AIA_K_LOAD_A)
            AIA_ACC_AUX(AIA_K_LOAD_A)
            const aia_lint live = S->live[l];
            const aia_real rk = K->rk[l], uheld = S->uheld[l];
            const aia_real a_py_old = a_py;
            aia_luint s_flags = S->s_flags[l];
            aia_lint first = S->first[l], nfault = S->nfault[l];
            aia_lint lastrel = S->lastrel[l], divrel = S->divrel[l], nsat = S->nsat[l];
            aia_lint nrev = S->nrev[l];
            aia_lint ev = 0, adv, fault;
            aia_real x[AIA_KN_TOP], xo[AIA_KN_TOP];
            aia_real y, ym, u;
            for (i = 0; i < N; i++) {
                x[i] = S->px[i][l];
            }
            /* 1. plant output */
            {
                aia_real a = 0;
                for (i = 0; i < N; i++) {
                    a += K->pC[i][l] * x[i];
                }
                y = a + K->pD[l] * uheld;
            }
            /* stop at a divergence (the test of AIA_DIVERGED) */
            {
                const aia_real dv = rk - y;
                const aia_lint div = !(y - y == 0) | ((dv >= 0 ? dv : -dv) > K->dlim[l]);
                divrel = (live & div) ? kr : divrel;
                adv = live & !div;
            }
            /* 2. sensor: quantiser (computed by the loop above) */
            ym = (FEAT & AIA_KF_QUANT) ? S->tym[l] : y;
            /* 3. controller */
#define AIA_B_CF(f) (c_##f)
#define AIA_B_ST(f) (s_##f)
#define AIA_B_R rk
#define AIA_B_Y ym
#define AIA_B_FIRST (first)
#define AIA_B_LIVE adv
#define AIA_B_SQRT_EMAX (K->c_sqrt_emax[l])
#define AIA_B_ELIM (K->c_elim[l])
#define AIA_B_DZ (K->c_dz[l])
#define AIA_B_TT (K->c_tt[l])
#define AIA_B_DU (K->c_du[l])
#define AIA_B_FINITE(x) ((x) - (x) == 0)
#define AIA_B_COSH(x) aia_cosh_inline(x)
#define AIA_B_GATE(feature, cond) ((FEAT & (feature)) != 0)
#define AIA_B_FLAGS_T aia_luint
#define AIA_B_BOOL aia_lint
#define AIA_B_AND(a, b) ((a) & (b))
#define AIA_B_OR(a, b) ((a) | (b))
#define AIA_B_COMMIT(ok) if (1)
#define AIA_B_SET(f, v) (s_##f = b_commit ? (v) : s_##f)
#define AIA_B_COUNT(ok, bad)                                                             \
    do {                                                                                 \
        nfault += (bad);                                                                 \
        if (FEAT & AIA_KF_PID) {                                                         \
            first = first & !(ok);                                                       \
        }                                                                                \
    } while (0)
#define AIA_B_UOUT u
#define AIA_B_FAULT fault
#include "aia_ctrl_body.h"
#include "aia_ctrl_body_undef.h"
            (void)fault;
            /* 5. summary */
#define AIA_S(f) (a_##f)
#define AIA_S_LIVE adv
#define AIA_S_T (tk * c_dt)
#define AIA_S_DT c_dt
#define AIA_S_RK rk
#define AIA_S_YK y
#define AIA_S_UK u
#define AIA_S_UP uheld
#define AIA_S_KR tk
#define AIA_S_KP s_kp
#define AIA_S_KI s_ki
#define AIA_S_KD s_kd
#define AIA_S_SAT ((s_flags & (aia_luint)(AIA_FLAG_SAT_HIGH | AIA_FLAG_SAT_LOW)) != 0)
#define AIA_S_C(f) (K->f[l])
#define AIA_S_HDT (K->hdt[l])
#define AIA_S_OUT() (lastrel = kr)
#define AIA_S_NSAT() (nsat = nsat + 1)
#define AIA_S_NREV() (nrev = nrev + 1)
#define AIA_S_HUNT ((FEAT & AIA_KF_HUNT) != 0)
#define AIA_S_RISE(b) (ev = ev | (b))
#include "aia_sum_body.h"
#include "aia_sum_body_undef.h"
            /* 6. plant, first sub-step */
            AIA_K_PLANT_ADVANCE(x, xo, u, adv, 0);
            /* write the lane */
            for (i = 0; i < N; i++) {
                S->px[i][l] = xo[i];
            }
            AIA_K_STATE(AIA_K_STORE_S)
            AIA_ACC_OUT(AIA_K_STORE_A)
            AIA_ACC_AUX(AIA_K_STORE_A)
#undef AIA_K_LOAD_C
#undef AIA_K_LOAD_CI
#undef AIA_K_LOAD_S
#undef AIA_K_STORE_S
#undef AIA_K_LOAD_A
#undef AIA_K_STORE_A
            S->s_flags[l] = s_flags;
            if (FEAT & AIA_KF_PID) {
                S->first[l] = first;
            }
            S->nfault[l] = nfault;
            S->lastrel[l] = lastrel;
            S->divrel[l] = divrel;
            S->nsat[l] = nsat;
            S->nrev[l] = nrev;
            S->ev[l] = ev;
            S->evp[l] = a_py_old;
            /* this sample, read only for stepped lanes (traces, rise events:
             * y is S->py, u is S->uheld); the held input of a stopped lane is
             * never used again */
            S->uheld[l] = u;
            S->adv[l] = adv;
            S->live[l] = adv & (kr + 1 < K->nrem[l]);
        }
        /* further plant sub-steps */
        if (K->max_sub > 1) {
            aia_lint s;
            for (s = 1; s < K->max_sub; s++) {
                for (l = 0; l < AIA_BLK; l++) {
                    aia_real x[AIA_KN_TOP], xo[AIA_KN_TOP];
                    for (i = 0; i < N; i++) {
                        x[i] = S->px[i][l];
                    }
                    AIA_K_PLANT_ADVANCE(x, xo, S->uheld[l], S->adv[l] & (s < K->psub[l]), 1);
                    for (i = 0; i < N; i++) {
                        S->px[i][l] = xo[i];
                    }
                }
            }
        }
        /* rise-time events: the interpolation of aia_sum_body.h, in scalar */
        for (l = 0; l < AIA_BLK; l++) {
            anyev |= S->ev[l];
        }
        if (anyev) {
            for (l = 0; l < AIA_BLK; l++) {
                const aia_real dtl = K->c_dt[l], t = tk * dtl;
                if (S->ev[l] & 1) {
                    S->t10[l] = AIA_RISE_TIME(k, t, dtl, K->lvl10[l], S->evp[l], S->py[l]);
                }
                if (S->ev[l] & 2) {
                    S->t90[l] = AIA_RISE_TIME(k, t, dtl, K->lvl90[l], S->evp[l], S->py[l]);
                }
            }
        }
        /* traces */
        if (K->any_trace) {
            for (l = 0; l < K->n_lanes; l++) {
                aia_trace *tr = K->tr[l];
                if (tr == NULL || !S->adv[l]) {
                    continue;
                }
                AIA_TRACE_PUT(tr, k, S->py[l], (FEAT & AIA_KF_QUANT) ? S->tym[l] : S->py[l],
                              S->uheld[l], S->s_kp[l], S->s_ki[l], S->s_kd[l], S->s_eta[l],
                              S->s_i_term[l], (unsigned int)S->s_flags[l]);
            }
        }
    }
}

/* Is any lane of the block still stepping? */
static int aia_blk_any_live(const aia_blk *K)
{
    aia_lint any = 0;
    int l;
    for (l = 0; l < K->n_lanes; l++) {
        any |= K->st.live[l];
    }
    return any != 0;
}

/* One block from load to store; the block is a local variable (see above).
 * Once every lane has stopped (diverged, or at its last sample) the block
 * stops too: a stopped lane is frozen, so the samples left would change
 * nothing (a PSO swarm whose block diverged early costs what it ran). */
AIA_INLINE void aia_kern_run(const aia_blk_src *src, const int N, const unsigned FEAT)
{
    aia_blk K;
    long k0, ka;
    int stopped = 0;
    aia_blk_load(&K, src, N);
    for (k0 = 0; k0 < K.nmax && !stopped; k0 += AIA_KCHUNK) {
        const long k1 = (K.nmax - k0 < AIA_KCHUNK) ? K.nmax : k0 + AIA_KCHUNK;
        aia_blk_chunk_begin(&K, k0);
        for (ka = k0; ka < k1; ka += AIA_RBLK) {
            const long kz = (k1 - ka < AIA_RBLK) ? k1 : ka + AIA_RBLK;
            aia_blk_ref_fill(&K, ka, kz);
            aia_kern_steps(&K, k0, ka, kz, N, FEAT);
            if (!aia_blk_any_live(&K)) {
                stopped = 1;
                break;
            }
        }
        aia_blk_chunk_end(&K, k0);
    }
    aia_blk_store(&K, src);
}

/* kernel variants: plant order classes AIA_KN_LOW (orders 1-3) and
 * AIA_KN_TOP (up to 8), and the feature sets: "lean" (fixed or nonlinear
 * adaptation, no safeguard, no PID, no quantiser: the PSO populations of the
 * paper), "leanh" (lean with the hunting figures), "leanpid" (lean with the
 * derivative: the PSO PID of the paper) and "full" (anything); for orders 1-3
 * also "plain" (no adaptation), "plainpid" (no adaptation, the derivative)
 * and "fixed" (fixed-eta adaptation): the smallest set that holds a block's
 * features is taken (aia_blk_dispatch) */
#define AIA_KERNEL_DEF(name, N, FEAT)                                                    \
    AIA_KERNEL_ATTR static void name(const aia_blk_src *src)                             \
    {                                                                                    \
        aia_kern_run(src, N, FEAT);                                                      \
    }
AIA_KERNEL_DEF(aia_kern_low_lean, AIA_KN_LOW, AIA_KF_LEAN)
AIA_KERNEL_DEF(aia_kern_low_full, AIA_KN_LOW, AIA_KF_FULL)
AIA_KERNEL_DEF(aia_kern_top_lean, AIA_KN_TOP, AIA_KF_LEAN)
AIA_KERNEL_DEF(aia_kern_top_full, AIA_KN_TOP, AIA_KF_FULL)
AIA_KERNEL_DEF(aia_kern_low_leanh, AIA_KN_LOW, AIA_KF_LEANH)
AIA_KERNEL_DEF(aia_kern_top_leanh, AIA_KN_TOP, AIA_KF_LEANH)
AIA_KERNEL_DEF(aia_kern_low_leanpid, AIA_KN_LOW, AIA_KF_LEANPID)
AIA_KERNEL_DEF(aia_kern_top_leanpid, AIA_KN_TOP, AIA_KF_LEANPID)
AIA_KERNEL_DEF(aia_kern_low_plain, AIA_KN_LOW, AIA_KF_PLAIN)
AIA_KERNEL_DEF(aia_kern_low_plainpid, AIA_KN_LOW, AIA_KF_PLAINPID)
AIA_KERNEL_DEF(aia_kern_low_fixed, AIA_KN_LOW, AIA_KF_FIXED)

/* plant order class of an order n (0: not for the kernel) */
static int aia_kn_class(int n)
{
    if (n < 1 || n > AIA_KN_TOP) {
        return 0;
    }
    return n <= AIA_KN_LOW ? AIA_KN_LOW : AIA_KN_TOP;
}

/* May the kernel take this run?  (otherwise aia_sim_run, which also
 * reports its errors) */
static int aia_kernel_eligible(const aia_ctrl *c, const aia_plant *p, const aia_sim_opts *o)
{
    return aia_sim_opts_check(o) == AIA_OK && c->initialised == AIA_CTRL_MAGIC &&
           c->cfg.dt == o->dt && aia_plant_check(p, o->dt) == AIA_OK &&
           p->kind == AIA_PLANT_LSS && aia_kn_class(p->m.lss.n) != 0 &&
           p->m.lss.substeps >= 1 && p->m.lss.delay_len == 0 && o->noise_std == 0 && o->delay_samples == 0 &&
           o->pos == 0 && aia_kernel_fields_ok(&c->cfg);
}

static void aia_blk_dispatch(const aia_blk_src *src, int cls, unsigned feat)
{
    const int lean = (feat & ~AIA_KF_LEAN) == 0, leanh = (feat & ~AIA_KF_LEANH) == 0;
    const int leanpid = (feat & ~AIA_KF_LEANPID) == 0;
    if (cls == AIA_KN_LOW) {
        if (feat == AIA_KF_PLAIN) {
            aia_kern_low_plain(src);
        } else if ((feat & ~AIA_KF_PLAINPID) == 0) {
            aia_kern_low_plainpid(src);
        } else if ((feat & ~AIA_KF_FIXED) == 0) {
            aia_kern_low_fixed(src);
        } else if (lean) {
            aia_kern_low_lean(src);
        } else if (leanh) {
            aia_kern_low_leanh(src);
        } else if (leanpid) {
            aia_kern_low_leanpid(src);
        } else {
            aia_kern_low_full(src);
        }
    } else {
        if (lean) {
            aia_kern_top_lean(src);
        } else if (leanh) {
            aia_kern_top_leanh(src);
        } else if (leanpid) {
            aia_kern_top_leanpid(src);
        } else {
            aia_kern_top_full(src);
        }
    }
    AIA_AFTER_CLONE();
}

/* Step a collected block: the kernel, or one by one if it holds few or
 * short runs. */
static void aia_blk_flush(aia_blk_src *src, int cls, unsigned feat)
{
    long nmax = 0;
    int l;
    for (l = 0; l < src->n_lanes; l++) {
        if (src->o[l]->n_steps > nmax) {
            nmax = src->o[l]->n_steps;
        }
    }
    if (src->n_lanes >= AIA_BLK_MIN && nmax >= AIA_BLK_MIN_STEPS) {
        aia_blk_dispatch(src, cls, feat);
    } else {
        /* a block costs AIA_BLK lanes whatever it holds, and about 2 us to
         * set up: a few runs, or runs of a few samples, are faster one by one
         * (same results) */
        for (l = 0; l < src->n_lanes; l++) {
            (void)aia_sim_run_ref(src->c[l], src->p[l], src->o[l], &src->ref[l], src->tr[l],
                                  src->s[l]);
        }
    }
    src->n_lanes = 0;
}

/* ====================================================== pneumatic lanes */

/*
 * The pneumatic runs of a batch, AIA_PLANES at a time, in lockstep per
 * control sample: each lane's sample (plant output, divergence test,
 * sensor, controller, trace, what the summary reads) is the arithmetic of
 * aia_run_loop (any plant, AIA_RUN_FULL) on the lane's own state, then the
 * plants of all the lanes are advanced together by aia_pneu_advance_lanes
 * (the Dormand-Prince stages of their trial steps interleaved, so that the
 * latency chains of independent runs overlap), then the summary of a lane's
 * chunk when it is complete.  A run gives the bits aia_sim_run gives it
 * alone.  Stack: AIA_PLANES aia_plane (about 5 KB each in double).
 */
#define AIA_PLANES 4

typedef struct {
    aia_ctrl *ctrl;
    aia_plant *plant;
    const aia_sim_opts *o;
    aia_ref ref;
    aia_trace *tr;
    aia_summary *sum;
    aia_real ring[AIA_MAX_DELAY + 1];
    aia_real u_held, y_first, y, u;
    aia_run_consts rc;
    aia_run_sumacc sa;
    aia_run_sumbuf sb;
    aia_pos_consts pc; /* the positioning figures (opts.pos), as aia_run_loop */
    aia_pos_acc pa;
    long k, k0, k1, n_faults, diverged_at, rcur;
    uint64_t rs;
    aia_status st, ret;
    int live;
} aia_plane;

/* The lanes of a block under construction. */
typedef struct {
    aia_plane l[AIA_PLANES];
    int n_lanes;
} aia_plane_src;

/* May the pneumatic lanes take this run?  (as aia_sim_run_ref would run it
 * through aia_run_any; otherwise aia_sim_run_ref, which reports its errors) */
static int aia_plane_eligible(const aia_ctrl *c, const aia_plant *p, const aia_sim_opts *o,
                              const aia_ref *r)
{
    return aia_sim_opts_check(o) == AIA_OK && aia_ref_check(r, o->dt) == AIA_OK &&
           c->cfg.dt == o->dt && p->kind == AIA_PLANT_PNEUMATIC && aia_plant_check(p, o->dt) == AIA_OK &&
           c->initialised == AIA_CTRL_MAGIC;
}

/* The next chunk of samples of lane P (at most AIA_RUN_SUMBLK), from P->k0. */
static void aia_plane_chunk(aia_plane *P)
{
    const long n = P->o->n_steps;
    P->k1 = (n - P->k0 < AIA_RUN_SUMBLK) ? n : P->k0 + AIA_RUN_SUMBLK;
    P->sb.u[0] = P->u_held;
    (void)aia_ref_fill(&P->ref, &P->rcur, P->k0, P->k1 - P->k0, P->sb.r, 1);
}

static void aia_plane_begin(aia_plane *P)
{
    memset(&P->sa, 0, sizeof P->sa);
    P->sa.t10 = P->sa.t90 = AIA_NAN;
    P->sa.wmax = -INFINITY;
    P->sa.wmin = INFINITY;
    P->sa.last_out = -1;
    aia_run_consts_init(&P->rc, P->o, aia_ref_at(&P->ref, P->o->n_steps - 1));
    aia_pos_init(&P->pc, &P->pa, P->o, &P->rc);
    P->u_held = P->ctrl->u;
    P->y_first = P->y = P->u = 0;
    P->n_faults = 0;
    P->diverged_at = -1;
    P->rcur = 0;
    P->rs = P->o->noise_seed;
    P->st = P->ret = AIA_OK;
    P->k = P->k0 = 0;
    P->live = 1;
    aia_plane_chunk(P);
}

/* The end of lane P's run (aia_run_loop after its loop). */
static void aia_plane_finish(aia_plane *P)
{
    aia_run_acc acc;
    P->live = 0;
    aia_lss_canon(P->plant);
    if (P->st != AIA_OK) {
        P->ret = P->st; /* a plant error: the run stops where it happened */
        return;
    }
    if (P->diverged_at >= 0) {
        aia_trace_fill_nan(P->tr, P->diverged_at, P->o->n_steps);
    }
#define AIA_X_ACC_SET(f) acc.f = P->sa.f;
    AIA_ACC_OUT(AIA_X_ACC_SET)
#undef AIA_X_ACC_SET
    acc.y_last = P->y;
    acc.n_rev = P->sa.n_rev;
    acc.last_out = P->sa.last_out;
    acc.n_sat = P->sa.n_sat;
    acc.n_faults = P->n_faults;
    acc.diverged_at = P->diverged_at;
    aia_sum_finish(P->sum, &P->rc, &acc, P->o, P->ctrl);
    aia_pos_finish(P->sum, &P->pc, &P->pa, P->o, P->diverged_at);
    P->ret = P->diverged_at >= 0 ? AIA_WARN_DIVERGED : AIA_OK;
}

/* The summary of lane P's samples k0 .. k-1; then the next chunk, or the
 * end of the run (all samples done, divergence, a plant error). */
static void aia_plane_chunk_end(aia_plane *P)
{
    if (P->o->hunt) {
        aia_run_sum_chunk_h(&P->sa, &P->rc, &P->sb, P->k0, P->k, P->o->dt);
    } else {
        aia_run_sum_chunk(&P->sa, &P->rc, &P->sb, P->k0, P->k, P->o->dt);
    }
    if (P->o->pos) {
        aia_pos_chunk(&P->pa, &P->pc, &P->sb, P->k0, P->k, P->o->dt);
    }
    AIA_AFTER_CLONE(); /* the plant's code that follows is legacy SSE */
    P->k0 = P->k;
    if (P->k0 < P->o->n_steps && P->diverged_at < 0 && P->st == AIA_OK) {
        aia_plane_chunk(P);
    } else {
        aia_plane_finish(P);
    }
}

/*
 * Steps 1-4 of sample k of lane P (aia_run_loop's arithmetic, the
 * controller state in P->ctrl): 1 with the command for the plant in P->u,
 * or 0 if the run stops at this sample (plant output error, divergence).
 */
static int aia_plane_sample(aia_plane *P)
{
    aia_ctrl *const ctrl = P->ctrl;
    const aia_ctrl_config *const cfp = &ctrl->cfg;
    const aia_sim_opts *const o = P->o;
    const long k = P->k, k0 = P->k0;
    const int dl = o->delay_samples;
    aia_real ym, u, y;
    int fault;
    P->st = aia_plant_output(P->plant, P->u_held, &y);
    if (P->st != AIA_OK) {
        return 0;
    }
    P->y = y;
    if (!isfinite(y) || (o->diverge_limit < INFINITY && AIA_DIVERGED(P->sb.r[k - k0], y, o->diverge_limit))) {
        P->diverged_at = k;
        return 0;
    }
    ym = y;
    if (dl > 0 || o->noise_std > 0 || o->y_quantum > 0) {
        if (k == 0) {
            P->y_first = y;
        }
        if (dl > 0) {
            P->ring[k % (dl + 1)] = y;
            ym = (k >= dl) ? P->ring[(k - dl) % (dl + 1)] : P->y_first;
        }
        if (o->noise_std > 0) {
            ym = ym + (aia_real)((double)o->noise_std * aia_gauss(&P->rs));
        }
        if (o->y_quantum > 0) {
            ym = o->y_quantum * aia_round_away(ym / o->y_quantum);
        }
    }
#define AIA_B_CF(f) (cfp->f)
#define AIA_B_ST(f) (ctrl->f)
#define AIA_B_R P->sb.r[k - k0]
#define AIA_B_Y ym
#define AIA_B_FIRST (ctrl->n_steps == 0)
#define AIA_B_SQRT_EMAX AIA_SQRT(cfp->e_max)
#include "aia_ctrl_body_scalar.h"
#undef AIA_B_GATE
#define AIA_B_GATE(feature, cond) ((((AIA_RUN_FULL) & (feature)) != 0) && (cond))
#define AIA_B_SET(f, v) (ctrl->f = (v))
#define AIA_B_COUNT(ok, bad)                                                             \
    do {                                                                                 \
        ctrl->n_steps += (unsigned long)(ok);                                            \
        ctrl->n_faults += (unsigned long)(bad);                                          \
    } while (0)
#define AIA_B_UOUT u
#define AIA_B_FAULT fault
#include "aia_ctrl_body.h"
#include "aia_ctrl_body_undef.h"
    P->n_faults += fault;
    if (P->tr != NULL) {
        AIA_TRACE_PUT(P->tr, k, y, ym, u, ctrl->kp, ctrl->ki, ctrl->kd, ctrl->eta, ctrl->i_term, ctrl->flags);
    }
    P->sb.y[k - k0] = y;
    P->sb.u[k - k0 + 1] = u;
    P->sb.kp[k - k0] = ctrl->kp;
    P->sb.ki[k - k0] = ctrl->ki;
    P->sb.kd[k - k0] = ctrl->kd;
    P->sb.sat[k - k0] = (ctrl->flags & (AIA_FLAG_SAT_HIGH | AIA_FLAG_SAT_LOW)) != 0;
    P->u = u;
    return 1;
}

/*
 * Run the lanes of a block to their ends.  Rounds: every live lane does its
 * next sample (ending its chunk, or its run, where that sample says so),
 * then the plants of the lanes with a command are advanced side by side.
 * Every round advances each live lane by one sample, so the loop ends after
 * the longest run's n_steps rounds.  Returns the first error in lane order
 * (every lane's run is completed), else AIA_OK.
 */
static aia_status aia_plane_flush(aia_plane_src *src)
{
    aia_pneu *ps[AIA_PLANES];
    aia_real us[AIA_PLANES], dts[AIA_PLANES];
    aia_status sts[AIA_PLANES];
    aia_plane *act[AIA_PLANES];
    aia_status ret = AIA_OK;
    const int n = src->n_lanes;
    int i, j;
    for (i = 0; i < n; i++) {
        aia_plane_begin(&src->l[i]);
    }
    for (;;) {
        int m = 0;
        for (i = 0; i < n; i++) {
            aia_plane *P = &src->l[i];
            while (P->live) {
                if (aia_plane_sample(P)) {
                    act[m] = P;
                    ps[m] = &P->plant->m.pneu;
                    us[m] = P->u;
                    dts[m] = P->o->dt;
                    m++;
                    break;
                }
                aia_plane_chunk_end(P); /* the run stops at this sample */
            }
        }
        if (m == 0) {
            break;
        }
        (void)aia_pneu_advance_lanes(ps, us, dts, m, sts);
        for (j = 0; j < m; j++) {
            aia_plane *P = act[j];
            P->st = sts[j];
            P->k++; /* sample k is complete (but for the plant, on an error): it is summarised */
            if (P->st != AIA_OK) {
                aia_plane_chunk_end(P);
                continue;
            }
            P->u_held = P->u;
            if (P->k == P->k1) {
                aia_plane_chunk_end(P);
            }
        }
    }
    for (i = 0; i < n; i++) {
        if (ret == AIA_OK && src->l[i].ret < 0) {
            ret = src->l[i].ret;
        }
    }
    src->n_lanes = 0;
    return ret;
}

/* The batch of runs of aia_sim_batch (r: samples, refs NULL) or
 * aia_sim_batch_ref (refs, r NULL). */
static aia_status aia_sim_batch_any(size_t n_runs, aia_ctrl *ctrls, aia_plant *plants,
                                    const aia_sim_opts *opts, size_t opts_stride,
                                    const aia_ref *refs, const aia_real *r, size_t r_stride,
                                    aia_trace *traces, aia_summary *sums)
{
    /* one block under construction per plant order class, one of pneumatic runs */
    aia_blk_src src[2];
    aia_plane_src psrc;
    unsigned feat[2] = {0, 0};
    aia_status ret = AIA_OK, pret = AIA_OK;
    size_t i;
    int b;

    if (n_runs == 0) {
        return AIA_OK;
    }
    if (ctrls == NULL || plants == NULL || opts == NULL || (r == NULL && refs == NULL)) {
        return AIA_ERR_NULL;
    }
    for (b = 0; b < 2; b++) {
        src[b].n_lanes = 0;
        src[b].shared_r = r_stride == 0;
    }
    psrc.n_lanes = 0;
    /* In index order: a run the kernel does not take is stepped at once by
     * aia_sim_run; the others are collected into blocks, stepped when full.
     * The first error stops the batch; the runs before it (in pending blocks
     * too) are completed, the runs after it are not touched. */
    for (i = 0; i < n_runs; i++) {
        const aia_sim_opts *o = opts + i * opts_stride;
        const aia_ref ri = refs ? refs[i * r_stride] : aia_ref_of_samples(r + i * r_stride, o->dt);
        aia_blk_src *q;
        if (aia_plane_eligible(&ctrls[i], &plants[i], o, &ri)) {
            aia_plane *P = &psrc.l[psrc.n_lanes];
            P->ctrl = &ctrls[i];
            P->plant = &plants[i];
            P->o = o;
            P->ref = ri;
            P->tr = traces ? &traces[i] : NULL;
            P->sum = sums ? &sums[i] : NULL;
            if (++psrc.n_lanes == AIA_PLANES) {
                pret = aia_plane_flush(&psrc);
                if (pret < 0) {
                    break;
                }
            }
            continue;
        }
        if (!aia_kernel_eligible(&ctrls[i], &plants[i], o) || aia_ref_check(&ri, o->dt) != AIA_OK) {
            ret = aia_sim_run_ref(&ctrls[i], &plants[i], o, &ri,
                                  traces ? &traces[i] : NULL, sums ? &sums[i] : NULL);
            if (ret < 0) {
                break;
            }
            ret = AIA_OK;
            continue;
        }
        b = aia_kn_class(plants[i].m.lss.n) == AIA_KN_LOW ? 0 : 1;
        q = &src[b];
        feat[b] |= aia_lane_features(&ctrls[i].cfg, o);
        q->c[q->n_lanes] = &ctrls[i];
        q->p[q->n_lanes] = &plants[i];
        q->o[q->n_lanes] = o;
        q->ref[q->n_lanes] = ri;
        q->tr[q->n_lanes] = traces ? &traces[i] : NULL;
        q->s[q->n_lanes] = sums ? &sums[i] : NULL;
        if (++q->n_lanes == AIA_BLK) {
            aia_blk_flush(q, b == 0 ? AIA_KN_LOW : AIA_KN_TOP, feat[b]);
            feat[b] = 0;
        }
    }
    for (b = 0; b < 2; b++) {
        if (src[b].n_lanes > 0) {
            aia_blk_flush(&src[b], b == 0 ? AIA_KN_LOW : AIA_KN_TOP, feat[b]);
        }
    }
    if (psrc.n_lanes > 0) {
        pret = aia_plane_flush(&psrc);
    }
    /* a pneumatic block's error comes first: its runs precede the run that
     * stopped the batch */
    return pret < 0 ? pret : ret;
}

aia_status aia_sim_batch(size_t n_runs, aia_ctrl *ctrls, aia_plant *plants,
                         const aia_sim_opts *opts, size_t opts_stride,
                         const aia_real *r, size_t r_stride,
                         aia_trace *traces, aia_summary *sums)
{
    if (n_runs > 0 && r == NULL) {
        return AIA_ERR_NULL;
    }
    return aia_sim_batch_any(n_runs, ctrls, plants, opts, opts_stride, NULL, r, r_stride, traces,
                             sums);
}

aia_status aia_sim_batch_ref(size_t n_runs, aia_ctrl *ctrls, aia_plant *plants,
                             const aia_sim_opts *opts, size_t opts_stride,
                             const aia_ref *refs, size_t ref_stride,
                             aia_trace *traces, aia_summary *sums)
{
    if (n_runs > 0 && refs == NULL) {
        return AIA_ERR_NULL;
    }
    return aia_sim_batch_any(n_runs, ctrls, plants, opts, opts_stride, refs, NULL, ref_stride,
                             traces, sums);
}

/* ====================================================== external controller */

aia_status aia_sim_ext_begin(aia_sim_ext *s, aia_plant *plant, const aia_sim_opts *opts,
                             const aia_real *r, const aia_trace *tr, aia_real u_initial)
{
    aia_status st;
    if (s == NULL || plant == NULL || opts == NULL || r == NULL || tr == NULL || tr->y == NULL ||
        tr->u == NULL || tr->kp == NULL || tr->ki == NULL || tr->kd == NULL || tr->flags == NULL) {
        return AIA_ERR_NULL;
    }
    st = aia_sim_opts_check(opts);
    if (st != AIA_OK) {
        return st;
    }
    st = aia_plant_check(plant, opts->dt);
    if (st != AIA_OK) {
        return st;
    }
    memset(s, 0, sizeof *s);
    s->opts = *opts;
    s->plant = plant;
    s->r = r;
    s->tr = *tr;
    s->diverged_at = -1;
    s->rng = opts->noise_seed;
    s->u_held = s->u_start = u_initial;
    return AIA_OK;
}

aia_status aia_sim_ext_measure(aia_sim_ext *s, aia_real *ym)
{
    const aia_sim_opts *o;
    aia_real y, m;
    aia_status st;
    long k;
    int dl;
    if (s == NULL || ym == NULL) {
        return AIA_ERR_NULL;
    }
    o = &s->opts;
    k = s->k;
    if (s->phase != 0 || k >= o->n_steps) {
        return AIA_ERR_STATE;
    }
    /* 1. plant output */
    st = aia_plant_output(s->plant, s->u_held, &y);
    if (st != AIA_OK) {
        return st;
    }
    if (!isfinite(y) || (o->diverge_limit < INFINITY && AIA_DIVERGED(s->r[k], y, o->diverge_limit))) {
        s->diverged_at = k;
        return AIA_WARN_DIVERGED;
    }
    /* 2. sensor (the arithmetic of aia_run_loop) */
    dl = o->delay_samples;
    m = y;
    if (k == 0) {
        s->y_first = y;
    }
    if (dl > 0) {
        s->ring[k % (dl + 1)] = y;
        m = (k >= dl) ? s->ring[(k - dl) % (dl + 1)] : s->y_first;
    }
    if (o->noise_std > 0) {
        m = m + (aia_real)((double)o->noise_std * aia_gauss(&s->rng));
    }
    if (o->y_quantum > 0) {
        m = o->y_quantum * aia_round_away(m / o->y_quantum);
    }
    s->y = y;
    s->ym = m;
    s->phase = 1;
    *ym = m;
    return AIA_OK;
}

aia_status aia_sim_ext_apply(aia_sim_ext *s, aia_real u, aia_real kp, aia_real ki, aia_real kd,
                             aia_real eta, aia_real i_term, unsigned int flags, int fault)
{
    aia_status st;
    long k;
    if (s == NULL) {
        return AIA_ERR_NULL;
    }
    if (s->phase != 1) {
        return AIA_ERR_STATE;
    }
    k = s->k;
    /* 4. trace */
    AIA_TRACE_PUT(&s->tr, k, s->y, s->ym, u, kp, ki, kd, eta, i_term, flags);
    s->n_faults += fault != 0;
    s->phase = 0;
    s->k = k + 1;
    /* 6. plant */
    st = aia_plant_advance(s->plant, u, s->opts.dt);
    s->u_held = u;
    return st;
}

aia_status aia_sim_ext_end(aia_sim_ext *s, aia_summary *sum, aia_real final_kp, aia_real final_ki,
                           aia_real final_kd)
{
    const aia_sim_opts *o;
    const aia_trace *tr;
    aia_run_consts rc;
    aia_run_acc acc;
    aia_run_sumacc sa;
    aia_run_sumbuf sb;
    aia_pos_consts pc;
    aia_pos_acc pa;
    aia_ctrl gains;
    long k0, j, n_done;
    if (s == NULL) {
        return AIA_ERR_NULL;
    }
    if (s->phase == 2) {
        return AIA_ERR_STATE;
    }
    o = &s->opts;
    tr = &s->tr;
    n_done = s->k;
    if (s->diverged_at < 0 && n_done < o->n_steps) {
        s->diverged_at = n_done; /* stopped by the caller */
    }
    s->phase = 2;
    if (s->diverged_at >= 0) {
        aia_trace_fill_nan(&s->tr, s->diverged_at, o->n_steps);
    }
    /* 5. summary: the chunks of aia_run_loop, from the trace */
    memset(&sa, 0, sizeof sa);
    sa.t10 = sa.t90 = AIA_NAN;
    sa.wmax = -INFINITY;
    sa.wmin = INFINITY;
    sa.last_out = -1;
    aia_run_consts_init(&rc, o, s->r[o->n_steps - 1]);
    aia_pos_init(&pc, &pa, o, &rc);
    for (k0 = 0; k0 < n_done; k0 += AIA_RUN_SUMBLK) {
        const long k1 = (n_done - k0 < AIA_RUN_SUMBLK) ? n_done : k0 + AIA_RUN_SUMBLK;
        sb.u[0] = k0 == 0 ? s->u_start : tr->u[k0 - 1];
        for (j = 0; j < k1 - k0; j++) {
            sb.r[j] = s->r[k0 + j];
            sb.y[j] = tr->y[k0 + j];
            sb.u[j + 1] = tr->u[k0 + j];
            sb.kp[j] = tr->kp[k0 + j];
            sb.ki[j] = tr->ki[k0 + j];
            sb.kd[j] = tr->kd[k0 + j];
            sb.sat[j] = (tr->flags[k0 + j] & (AIA_FLAG_SAT_HIGH | AIA_FLAG_SAT_LOW)) != 0;
        }
        if (o->hunt) {
            aia_run_sum_chunk_h(&sa, &rc, &sb, k0, k1, o->dt);
        } else {
            aia_run_sum_chunk(&sa, &rc, &sb, k0, k1, o->dt);
        }
        if (o->pos) {
            aia_pos_chunk(&pa, &pc, &sb, k0, k1, o->dt);
        }
    }
    AIA_AFTER_CLONE();
#define AIA_X_ACC_SET(f) acc.f = sa.f;
    AIA_ACC_OUT(AIA_X_ACC_SET)
#undef AIA_X_ACC_SET
    acc.y_last = n_done > 0 ? tr->y[n_done - 1] : 0;
    acc.n_rev = sa.n_rev;
    acc.last_out = sa.last_out;
    acc.n_sat = sa.n_sat;
    acc.n_faults = s->n_faults;
    acc.diverged_at = s->diverged_at;
    memset(&gains, 0, sizeof gains);
    gains.kp = final_kp;
    gains.ki = final_ki;
    gains.kd = final_kd;
    aia_sum_finish(sum, &rc, &acc, o, &gains);
    aia_pos_finish(sum, &pc, &pa, o, s->diverged_at);
    return s->diverged_at >= 0 ? AIA_WARN_DIVERGED : AIA_OK;
}

aia_status aia_sim_run_fx(aia_fx_ctrl *ctrl, aia_plant *plant, const aia_sim_opts *opts,
                          const aia_real *r, aia_trace *tr, aia_summary *sum)
{
    aia_sim_ext s;
    aia_status st, st2;
    double dt_fx;
    if (ctrl == NULL || opts == NULL) {
        return AIA_ERR_NULL;
    }
    if (ctrl->initialised == 0) {
        return AIA_ERR_STATE;
    }
    dt_fx = (double)ctrl->cfg.dt * (1.0 / 4294967296.0);
    if (!(fabs(dt_fx - (double)opts->dt) <= 1e-9 * (double)opts->dt + 2.4e-10)) {
        return AIA_ERR_DT_MISMATCH;
    }
    st = aia_sim_ext_begin(&s, plant, opts, r, tr, aia_fx_to_real(ctrl->u));
    if (st != AIA_OK) {
        return st;
    }
    while (s.k < opts->n_steps) {
        aia_real ym;
        aia_q16 u;
        st = aia_sim_ext_measure(&s, &ym);
        if (st != AIA_OK) {
            break;
        }
        st = aia_fx_step(ctrl, aia_fx_from_real(r[s.k]), aia_fx_from_real(ym), &u);
        if (st != AIA_OK) {
            break;
        }
        st = aia_sim_ext_apply(&s, aia_fx_to_real(u), aia_fx_q32_to_real(ctrl->kp),
                               aia_fx_q32_to_real(ctrl->ki), 0, aia_fx_q32_to_real(ctrl->eta),
                               aia_fx_to_real(ctrl->i_term), ctrl->flags, 0);
        if (st != AIA_OK) {
            break;
        }
    }
    st2 = aia_sim_ext_end(&s, sum, aia_fx_q32_to_real(ctrl->kp), aia_fx_q32_to_real(ctrl->ki), 0);
    if (st < 0) {
        return st;
    }
    return st2;
}
