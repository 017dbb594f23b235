/*
 * PI, PID, AIA PI/PID and nonlinear AIA PI/PID.  The discretisation is
 * documented step by step in aiactl/aia_controller.h; the numbers in the
 * comments below refer to it.
 */
#include <math.h>
#include <string.h>
#include <stdint.h>

#include "aiactl/aia_controller.h"
#include "aia_internal.h"

/* ------------------------------------------------------------------ cosh */

aia_real aia_cosh(aia_real x)
{
    return aia_cosh_scalar(x);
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
    cfg->r_rate = INFINITY;
    cfg->band = 0;
    cfg->band_exit = 0;
    cfg->u_dz = 0;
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
    if (!(cfg->r_rate > 0) || !aia_nonneg_finite(cfg->band) || !aia_nonneg_finite(cfg->band_exit) ||
        !aia_nonneg_finite(cfg->u_dz)) {
        return AIA_ERR_POSITIONING;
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
    c->r_f = 0;
    c->in_band = 0;
    c->flags = 0;
    c->n_steps = 0;
    c->n_faults = 0;
    return AIA_OK;
}

/* ------------------------------------------------------------------- step */

/* The sample itself is aia_ctrl_body.h, shared with aia_sim_run() and the
 * batch kernel; here it reads and writes the fields of *c. */
aia_status aia_ctrl_step(aia_ctrl *c, aia_real r, aia_real y, aia_real *u_out)
{
    const aia_ctrl_config *cfg;
    aia_real uo;
    int fault;

    if (c == NULL || u_out == NULL) {
        return AIA_ERR_NULL;
    }
    if (c->initialised != AIA_CTRL_MAGIC) {
        return AIA_ERR_STATE;
    }
    cfg = &c->cfg;

#define AIA_B_CF(f) (cfg->f)
#define AIA_B_ST(f) (c->f)
#define AIA_B_R r
#define AIA_B_Y y
#define AIA_B_FIRST (c->n_steps == 0)
#define AIA_B_SQRT_EMAX AIA_SQRT(cfg->e_max)
#include "aia_ctrl_body_scalar.h"
#define AIA_B_SET(f, v) (c->f = (v))
#define AIA_B_COUNT(ok, bad)                                                             \
    do {                                                                                 \
        if (ok) {                                                                        \
            c->n_steps++;                                                                \
        } else if (bad) {                                                                \
            c->n_faults++;                                                               \
        }                                                                                \
    } while (0)
#define AIA_B_UOUT uo
#define AIA_B_FAULT fault
#include "aia_ctrl_body.h"
#include "aia_ctrl_body_undef.h"

    *u_out = uo;
    return fault ? AIA_WARN_NONFINITE_INPUT : AIA_OK;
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
