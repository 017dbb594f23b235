/*
 * PI, PID, AIA PI/PID and nonlinear AIA PI/PID.  The discretisation is
 * documented step by step in aiactl/aia_controller.h; the numbers in the
 * comments below refer to it.
 */
#include <math.h>
#include <string.h>
#include <stdint.h>

#include "aiactl/aia_controller.h"

#define AIA_CTRL_MAGIC 0x41494131

#if AIA_REAL_IS_FLOAT
#define AIA_FABS(x) fabsf(x)
#define AIA_SQRT(x) sqrtf(x)
#else
#define AIA_FABS(x) fabs(x)
#define AIA_SQRT(x) sqrt(x)
#endif

/* ------------------------------------------------------------------ cosh */

/*
 * exp(x) for 0 <= x <= AIA_EXP_XMAX without branches: x = n ln2 + r with
 * |r| <= ln2/2 (n by the round-to-nearest "shifter" trick, ln2 split in a
 * high part with trailing zero bits and a low part, as in fdlibm), exp(r) by
 * its Taylor polynomial (degree 13 in double, 7 in float; truncation error
 * below 1e-17 and 6e-9 relative), 2^n by building the exponent bits.
 */
#if AIA_REAL_IS_FLOAT
#define AIA_EXP_XMAX 88.0f
static float aia_exp_nonneg(float x)
{
    const float shifter = 12582912.0f; /* 1.5 * 2^23 */
    float t = x * 1.44269504088896341f + shifter;
    float n = t - shifter;
    float r = (x - n * 6.9313812256e-01f) - n * 9.0580006145e-06f;
    float p = 1.0f / 5040.0f;
    float scale;
    uint32_t bits;
    p = p * r + 1.0f / 720.0f;
    p = p * r + 1.0f / 120.0f;
    p = p * r + 1.0f / 24.0f;
    p = p * r + 1.0f / 6.0f;
    p = p * r + 0.5f;
    p = p * r + 1.0f;
    p = p * r + 1.0f;
    bits = (uint32_t)((int32_t)n + 127) << 23;
    memcpy(&scale, &bits, sizeof scale);
    return p * scale;
}
#else
#define AIA_EXP_XMAX 708.0
static double aia_exp_nonneg(double x)
{
    const double shifter = 6755399441055744.0; /* 1.5 * 2^52 */
    double t = x * 1.44269504088896338700e+00 + shifter;
    double n = t - shifter;
    double r = (x - n * 6.93147180369123816490e-01) - n * 1.90821492927058770002e-10;
    double p = 1.0 / 6227020800.0;
    double scale;
    uint64_t bits;
    p = p * r + 1.0 / 479001600.0;
    p = p * r + 1.0 / 39916800.0;
    p = p * r + 1.0 / 3628800.0;
    p = p * r + 1.0 / 362880.0;
    p = p * r + 1.0 / 40320.0;
    p = p * r + 1.0 / 5040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    bits = (uint64_t)((int64_t)n + 1023) << 52;
    memcpy(&scale, &bits, sizeof scale);
    return p * scale;
}
#endif

aia_real aia_cosh(aia_real x)
{
    aia_real ax = AIA_FABS(x);
    aia_real ex;
    /* saturate instead of overflowing; NaN propagates through the compare */
    ax = ax > (aia_real)AIA_EXP_XMAX ? (aia_real)AIA_EXP_XMAX : ax;
    if (ax != ax) {
        return ax;
    }
    ex = aia_exp_nonneg(ax);
    return (aia_real)0.5 * (ex + (aia_real)1 / ex);
}

aia_real aia_nonlinear_eta(aia_real e, aia_real k_n, aia_real e_max, int clip_rule)
{
    aia_real eb = e;
    if (AIA_FABS(e) > e_max) {
        aia_real lim = (clip_rule == AIA_CLIP_SQRT_EMAX) ? AIA_SQRT(e_max) : e_max;
        eb = (e > 0) ? lim : -lim;
    }
    return aia_cosh(k_n * eb);
}

/* ------------------------------------------------------------ configuration */

aia_status aia_ctrl_config_default(aia_ctrl_config *cfg)
{
    if (cfg == NULL) {
        return AIA_ERR_NULL;
    }
    memset(cfg, 0, sizeof *cfg);
    cfg->dt = (aia_real)0.001;
    cfg->kp = 1;
    cfg->ki = 0;
    cfg->kd = 0;
    cfg->deriv = AIA_DERIV_NONE;
    cfg->d_filter_tau = 0;
    cfg->d_filter_n = 0;
    cfg->adapt = AIA_ADAPT_NONE;
    cfg->reading = AIA_READING_SIGNAL;
    cfg->eta = 0;
    cfg->k_n = 0;
    cfg->e_max = 1;
    cfg->clip_rule = AIA_CLIP_EMAX;
    cfg->u_min = -INFINITY;
    cfg->u_max = INFINITY;
    cfg->antiwindup = AIA_AW_CONDITIONAL;
    cfg->aw_tt = 0;
    cfg->slew_rate = INFINITY;
    cfg->i_term_max = INFINITY;
    cfg->kp_min = -INFINITY;
    cfg->kp_max = INFINITY;
    cfg->ki_min = -INFINITY;
    cfg->ki_max = INFINITY;
    cfg->kd_min = -INFINITY;
    cfg->kd_max = INFINITY;
    cfg->leakage = 0;
    cfg->adapt_deadzone = 0;
    cfg->fault_policy = AIA_FAULT_HOLD;
    cfg->u_safe = 0;
    cfg->u_initial = 0;
    return AIA_OK;
}

static int aia_bounds_ok(aia_real lo, aia_real k0, aia_real hi)
{
    /* comparisons are false for NaN, so NaN bounds are rejected */
    return lo <= k0 && k0 <= hi;
}

static int aia_nonneg_finite(aia_real v)
{
    return isfinite(v) && v >= 0;
}

aia_status aia_ctrl_config_validate(const aia_ctrl_config *cfg)
{
    if (cfg == NULL) {
        return AIA_ERR_NULL;
    }
    if (!isfinite(cfg->dt) || !(cfg->dt > 0)) {
        return AIA_ERR_DT;
    }
    if (!isfinite(cfg->kp) || !isfinite(cfg->ki) || !isfinite(cfg->kd)) {
        return AIA_ERR_GAIN;
    }
    if (cfg->deriv != AIA_DERIV_NONE && cfg->deriv != AIA_DERIV_MEASUREMENT &&
        cfg->deriv != AIA_DERIV_ERROR) {
        return AIA_ERR_STRUCTURE;
    }
    if (!aia_nonneg_finite(cfg->d_filter_tau) || !aia_nonneg_finite(cfg->d_filter_n) ||
        (cfg->d_filter_tau > 0 && cfg->d_filter_n > 0)) {
        return AIA_ERR_FILTER;
    }
    if (cfg->d_filter_n > 0 && cfg->deriv != AIA_DERIV_NONE) {
        aia_real tau;
        if (cfg->kp == 0) {
            return AIA_ERR_FILTER;
        }
        tau = cfg->kd / (cfg->kp * cfg->d_filter_n);
        if (!aia_nonneg_finite(tau)) {
            return AIA_ERR_FILTER;
        }
    }
    if ((cfg->adapt != AIA_ADAPT_NONE && cfg->adapt != AIA_ADAPT_FIXED &&
         cfg->adapt != AIA_ADAPT_NONLINEAR) ||
        (cfg->reading != AIA_READING_SIGNAL && cfg->reading != AIA_READING_BRANCH)) {
        return AIA_ERR_ADAPT;
    }
    if (!aia_nonneg_finite(cfg->eta)) {
        return AIA_ERR_ETA;
    }
    if (!isfinite(cfg->k_n) || !isfinite(cfg->e_max) || !(cfg->e_max > 0) ||
        (cfg->clip_rule != AIA_CLIP_EMAX && cfg->clip_rule != AIA_CLIP_SQRT_EMAX)) {
        return AIA_ERR_NONLINEAR;
    }
    if (!(cfg->u_min < cfg->u_max)) {
        return AIA_ERR_OUTPUT_LIMITS;
    }
    if ((cfg->antiwindup != AIA_AW_NONE && cfg->antiwindup != AIA_AW_CONDITIONAL &&
         cfg->antiwindup != AIA_AW_BACKCALC) ||
        !aia_nonneg_finite(cfg->aw_tt)) {
        return AIA_ERR_ANTIWINDUP;
    }
    if (!(cfg->slew_rate > 0)) {
        return AIA_ERR_SLEW;
    }
    if (!(cfg->i_term_max > 0)) {
        return AIA_ERR_INTEGRAL_LIMIT;
    }
    if (!aia_bounds_ok(cfg->kp_min, cfg->kp, cfg->kp_max) ||
        !aia_bounds_ok(cfg->ki_min, cfg->ki, cfg->ki_max) ||
        !aia_bounds_ok(cfg->kd_min, cfg->kd, cfg->kd_max)) {
        return AIA_ERR_GAIN_BOUNDS;
    }
    if (!aia_nonneg_finite(cfg->leakage)) {
        return AIA_ERR_LEAKAGE;
    }
    if (!aia_nonneg_finite(cfg->adapt_deadzone)) {
        return AIA_ERR_DEADZONE;
    }
    if ((cfg->fault_policy != AIA_FAULT_HOLD && cfg->fault_policy != AIA_FAULT_SAFE) ||
        !isfinite(cfg->u_safe) || !isfinite(cfg->u_initial) ||
        (cfg->fault_policy == AIA_FAULT_SAFE &&
         !(cfg->u_min <= cfg->u_safe && cfg->u_safe <= cfg->u_max))) {
        return AIA_ERR_FAULT_POLICY;
    }
    return AIA_OK;
}

aia_status aia_ctrl_init(aia_ctrl *c, const aia_ctrl_config *cfg)
{
    aia_status st;
    if (c == NULL || cfg == NULL) {
        return AIA_ERR_NULL;
    }
    st = aia_ctrl_config_validate(cfg);
    if (st != AIA_OK) {
        return st;
    }
    memset(c, 0, sizeof *c);
    c->cfg = *cfg;
    c->initialised = AIA_CTRL_MAGIC;
    return aia_ctrl_reset(c);
}

aia_status aia_ctrl_reset(aia_ctrl *c)
{
    const aia_ctrl_config *cfg;
    if (c == NULL) {
        return AIA_ERR_NULL;
    }
    if (c->initialised != AIA_CTRL_MAGIC) {
        return AIA_ERR_STATE;
    }
    cfg = &c->cfg;
    c->kp = cfg->kp;
    c->ki = cfg->ki;
    c->kd = (cfg->deriv == AIA_DERIV_NONE) ? 0 : cfg->kd;
    c->tau = cfg->d_filter_tau;
    if (cfg->d_filter_n > 0 && cfg->deriv != AIA_DERIV_NONE) {
        c->tau = cfg->kd / (cfg->kp * cfg->d_filter_n);
    }
    c->integ = 0;
    c->deriv = 0;
    c->e = 0;
    c->p_term = 0;
    c->i_term = 0;
    c->d_term = 0;
    c->u_unsat = cfg->u_initial;
    c->u = cfg->u_initial;
    c->eta = 0;
    c->prev_y = 0;
    c->prev_e = 0;
    c->flags = 0;
    c->n_steps = 0;
    c->n_faults = 0;
    return AIA_OK;
}

/* ------------------------------------------------------------------- step */

/* Step 6: output limits, then slew limit relative to the last output. */
static aia_real aia_limit_output(const aia_ctrl *c, aia_real v, unsigned int *flags)
{
    const aia_ctrl_config *cfg = &c->cfg;
    if (v > cfg->u_max) {
        v = cfg->u_max;
        *flags |= AIA_FLAG_SAT_HIGH;
    } else if (v < cfg->u_min) {
        v = cfg->u_min;
        *flags |= AIA_FLAG_SAT_LOW;
    }
    if (cfg->slew_rate < INFINITY) {
        aia_real du = cfg->slew_rate * cfg->dt;
        if (v > c->u + du) {
            v = c->u + du;
            *flags |= AIA_FLAG_SLEW;
        } else if (v < c->u - du) {
            v = c->u - du;
            *flags |= AIA_FLAG_SLEW;
        }
    }
    return v;
}

/* Step 4, integral limit: |ki I| <= i_term_max. */
static aia_real aia_limit_integral(const aia_ctrl *c, aia_real integ, unsigned int *flags)
{
    if (c->cfg.i_term_max < INFINITY && c->ki != 0) {
        aia_real lim = c->cfg.i_term_max / AIA_FABS(c->ki);
        if (integ > lim) {
            integ = lim;
            *flags |= AIA_FLAG_INT_LIMIT;
        } else if (integ < -lim) {
            integ = -lim;
            *flags |= AIA_FLAG_INT_LIMIT;
        }
    }
    return integ;
}

/* Step 8: one gain update with leakage, overflow rejection and projection. */
static aia_real aia_adapt_gain(aia_real k, aia_real k0, aia_real g_y, aia_real dt,
                               aia_real leakage, aia_real kmin, aia_real kmax,
                               unsigned int *flags)
{
    aia_real kn;
    if (leakage > 0) {
        kn = k + dt * (g_y - leakage * (k - k0));
    } else {
        kn = k + dt * g_y;
    }
    if (!isfinite(kn)) {
        *flags |= AIA_FLAG_GAIN_OVERFLOW;
        kn = k;
    }
    if (kn > kmax) {
        kn = kmax;
        *flags |= AIA_FLAG_GAIN_BOUND;
    } else if (kn < kmin) {
        kn = kmin;
        *flags |= AIA_FLAG_GAIN_BOUND;
    }
    return kn;
}

#define AIA_LIMIT_FLAGS ((unsigned int)(AIA_FLAG_SAT_HIGH | AIA_FLAG_SAT_LOW | AIA_FLAG_SLEW))

/* Internal overflow (finite r, y but a non-finite u_unsat): handled like a
 * non-finite input, with the fault policy, and the state is kept. */
static aia_status aia_step_overflow(aia_ctrl *c, aia_real *u_out)
{
    c->flags = AIA_FLAG_FAULT | AIA_FLAG_GAIN_OVERFLOW;
    c->n_faults++;
    *u_out = (c->cfg.fault_policy == AIA_FAULT_SAFE) ? c->cfg.u_safe : c->u;
    return AIA_WARN_NONFINITE_INPUT;
}

aia_status aia_ctrl_step(aia_ctrl *c, aia_real r, aia_real y, aia_real *u_out)
{
    const aia_ctrl_config *cfg;
    aia_real dt, e, d = 0, integ, p, iterm, dterm = 0, u_unsat, u, eta = 0;
    unsigned int flags = 0;
    int pid;

    if (c == NULL || u_out == NULL) {
        return AIA_ERR_NULL;
    }
    if (c->initialised != AIA_CTRL_MAGIC) {
        return AIA_ERR_STATE;
    }
    cfg = &c->cfg;

    /* 1. non-finite input: hold or safe output, no other state change (c->u
     * keeps u_{k-1}, so the next finite sample, its slew limit included,
     * continues as if this sample had never happened) */
    if (!isfinite(r) || !isfinite(y)) {
        c->flags = AIA_FLAG_FAULT;
        c->n_faults++;
        *u_out = (cfg->fault_policy == AIA_FAULT_SAFE) ? cfg->u_safe : c->u;
        return AIA_WARN_NONFINITE_INPUT;
    }

    dt = cfg->dt;
    pid = cfg->deriv != AIA_DERIV_NONE;

    /* 2. error */
    e = r - y;

    /* 3. derivative (PID) */
    if (pid) {
        aia_real v = 0;
        if (c->n_steps > 0) {
            v = (cfg->deriv == AIA_DERIV_MEASUREMENT) ? -(y - c->prev_y) / dt
                                                       : (e - c->prev_e) / dt;
        }
        d = (c->tau > 0) ? (c->tau * c->deriv + dt * v) / (c->tau + dt) : v;
    }

    /* 4. integral */
    integ = aia_limit_integral(c, c->integ + dt * e, &flags);

    /* 5. unsaturated output */
    p = c->kp * e;
    iterm = c->ki * integ;
    u_unsat = p + iterm;
    if (pid) {
        dterm = c->kd * d;
        u_unsat = u_unsat + dterm;
    }
    if (!isfinite(u_unsat)) {
        return aia_step_overflow(c, u_out);
    }

    /* 6. limits */
    u = aia_limit_output(c, u_unsat, &flags);

    /* 7. anti-windup */
    if (u != u_unsat) {
        if (cfg->antiwindup == AIA_AW_CONDITIONAL) {
            if ((u_unsat - u) * (c->ki * e) > 0) {
                flags &= ~AIA_FLAG_INT_LIMIT; /* the clipped I_k was discarded */
                integ = aia_limit_integral(c, c->integ, &flags);
                flags |= AIA_FLAG_INT_HELD;
                iterm = c->ki * integ;
                u_unsat = p + iterm;
                if (pid) {
                    u_unsat = u_unsat + dterm;
                }
                if (!isfinite(u_unsat)) {
                    /* K_i I_{k-1} can overflow where K_i I_k did not */
                    return aia_step_overflow(c, u_out);
                }
                flags &= ~AIA_LIMIT_FLAGS;
                u = aia_limit_output(c, u_unsat, &flags);
            }
        } else if (cfg->antiwindup == AIA_AW_BACKCALC && c->ki != 0) {
            /* with K_i of this sample; u_k is not recomputed (acts on the next
             * sample), the adaptation of step 8 sees the corrected I_k */
            aia_real tt = (cfg->aw_tt > 0) ? cfg->aw_tt : dt;
            aia_real corr = integ + dt * (u - u_unsat) / (c->ki * tt);
            if (isfinite(corr)) {
                integ = corr;
            }
        }
    }

    /* 8. adaptation: gains for the next sample */
    if (cfg->adapt != AIA_ADAPT_NONE) {
        aia_real g, yp, yi;
        int branch = cfg->reading == AIA_READING_BRANCH;
        if (cfg->adapt == AIA_ADAPT_FIXED) {
            eta = cfg->eta;
        } else {
            eta = aia_nonlinear_eta(e, cfg->k_n, cfg->e_max, cfg->clip_rule);
            if (AIA_FABS(e) > cfg->e_max) {
                flags |= AIA_FLAG_ETA_CLIPPED;
            }
        }
        g = eta * e;
        if (cfg->adapt_deadzone > 0 && AIA_FABS(e) <= cfg->adapt_deadzone) {
            g = 0;
            flags |= AIA_FLAG_DEADZONE;
        }
        yp = branch ? p : e;
        yi = branch ? c->ki * integ : integ; /* == iterm unless back-calculation corrected I_k */
        if (pid) {
            aia_real yd = branch ? dterm : d;
            c->kd = aia_adapt_gain(c->kd, cfg->kd, g * yd, dt, cfg->leakage,
                                   cfg->kd_min, cfg->kd_max, &flags);
        }
        c->kp = aia_adapt_gain(c->kp, cfg->kp, g * yp, dt, cfg->leakage,
                               cfg->kp_min, cfg->kp_max, &flags);
        c->ki = aia_adapt_gain(c->ki, cfg->ki, g * yi, dt, cfg->leakage,
                               cfg->ki_min, cfg->ki_max, &flags);
    }

    /* 9. store */
    c->integ = integ;
    c->deriv = d;
    c->e = e;
    c->p_term = p;
    c->i_term = iterm;
    c->d_term = dterm;
    c->u_unsat = u_unsat;
    c->u = u;
    c->eta = eta;
    c->prev_y = y;
    c->prev_e = e;
    c->flags = flags;
    c->n_steps++;
    *u_out = u;
    return AIA_OK;
}

/* --------------------------------------------------------------- setters */

aia_status aia_ctrl_set_gains(aia_ctrl *c, aia_real kp, aia_real ki, aia_real kd)
{
    if (c == NULL) {
        return AIA_ERR_NULL;
    }
    if (c->initialised != AIA_CTRL_MAGIC) {
        return AIA_ERR_STATE;
    }
    if (!isfinite(kp) || !isfinite(ki) || !isfinite(kd)) {
        return AIA_ERR_GAIN;
    }
    if (!aia_bounds_ok(c->cfg.kp_min, kp, c->cfg.kp_max) ||
        !aia_bounds_ok(c->cfg.ki_min, ki, c->cfg.ki_max) ||
        !aia_bounds_ok(c->cfg.kd_min, kd, c->cfg.kd_max)) {
        return AIA_ERR_GAIN_BOUNDS;
    }
    if (ki != 0 && ki != c->ki) {
        aia_real integ = c->ki * c->integ / ki; /* keep K_i I (bumpless) */
        if (isfinite(integ)) {
            c->integ = integ;
        }
    }
    c->kp = kp;
    c->ki = ki;
    c->kd = (c->cfg.deriv == AIA_DERIV_NONE) ? 0 : kd;
    return AIA_OK;
}

aia_status aia_ctrl_set_integral_term(aia_ctrl *c, aia_real i_term)
{
    if (c == NULL) {
        return AIA_ERR_NULL;
    }
    if (c->initialised != AIA_CTRL_MAGIC) {
        return AIA_ERR_STATE;
    }
    if (!isfinite(i_term) || (c->ki == 0 && i_term != 0)) {
        return AIA_ERR_GAIN;
    }
    c->integ = (c->ki == 0) ? 0 : i_term / c->ki;
    c->i_term = i_term;
    return AIA_OK;
}

aia_status aia_ctrl_set_last_output(aia_ctrl *c, aia_real u)
{
    if (c == NULL) {
        return AIA_ERR_NULL;
    }
    if (c->initialised != AIA_CTRL_MAGIC) {
        return AIA_ERR_STATE;
    }
    if (!isfinite(u)) {
        return AIA_ERR_GAIN;
    }
    c->u = u;
    c->u_unsat = u;
    return AIA_OK;
}
