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
#include "aia_rule.h"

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
#define AIA_DEFAULT_R(name, dflt) cfg->name = (aia_real)(dflt);
#define AIA_DEFAULT_E(name, type, dflt) cfg->name = (dflt);
    AIA_CTRL_CONFIG_FIELDS(AIA_DEFAULT_R, AIA_DEFAULT_E)
#undef AIA_DEFAULT_R
#undef AIA_DEFAULT_E
    return AIA_OK;
}

aia_status aia_ctrl_config_preset(aia_ctrl_config *cfg, int preset)
{
    aia_status st;
    if (preset < AIA_CTRL_PRESET_PI || preset > AIA_CTRL_PRESET_NONLINEAR_AIA) {
        return cfg == NULL ? AIA_ERR_NULL : AIA_ERR_ADAPT;
    }
    st = aia_ctrl_config_default(cfg);
    if (st != AIA_OK) {
        return st;
    }
    switch (preset) {
    case AIA_CTRL_PRESET_PID:
        cfg->deriv = AIA_DERIV_MEASUREMENT;
        break;
    case AIA_CTRL_PRESET_AIA:
        cfg->adapt = AIA_ADAPT_FIXED;
        cfg->reading = AIA_READING_BRANCH;  /* the paper's text (Eq. 19) */
        cfg->eta = (aia_real)0.01;
        break;
    case AIA_CTRL_PRESET_NONLINEAR_AIA:
        cfg->adapt = AIA_ADAPT_NONLINEAR;
        cfg->reading = AIA_READING_BRANCH;
        cfg->k_n = (aia_real)0.02;          /* the reproduction's choice: eta in [1, cosh(1)] */
        cfg->e_max = 50;
        break;
    default:
        break;
    }
    return AIA_OK;
}

/* The field table of aia_ctrl_config_field(), from the X-macro. */
static const struct {
    const char *name;
    const char *enum_type;
    const char *doc;
} aia_ctrl_fields[AIA_CTRL_N_FIELDS] = {
#define AIA_FIELD_R(name, dflt) {#name, NULL,
#define AIA_FIELD_E(name, type, dflt) {#name, #type,
#define AIA_FIELD_D(doc) doc},
    AIA_CTRL_CONFIG_FIELDS_DOC(AIA_FIELD_R, AIA_FIELD_E, AIA_FIELD_D)
#undef AIA_FIELD_R
#undef AIA_FIELD_E
#undef AIA_FIELD_D
};

aia_status aia_ctrl_config_field(int i, const char **name, const char **enum_type)
{
    if (name == NULL || enum_type == NULL) {
        return AIA_ERR_NULL;
    }
    if (i < 0 || i >= AIA_CTRL_N_FIELDS) {
        *name = NULL;
        *enum_type = NULL;
        return AIA_ERR_FIELD_INDEX;
    }
    *name = aia_ctrl_fields[i].name;
    *enum_type = aia_ctrl_fields[i].enum_type;
    return AIA_OK;
}

aia_status aia_ctrl_config_field_doc(int i, const char **doc)
{
    if (doc == NULL) {
        return AIA_ERR_NULL;
    }
    if (i < 0 || i >= AIA_CTRL_N_FIELDS) {
        *doc = NULL;
        return AIA_ERR_FIELD_INDEX;
    }
    *doc = aia_ctrl_fields[i].doc;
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

/* One rule: if cond fails, name the field and the rule, and return the status. */
#define CHECK AIA_RULE

/* k_min <= k0 <= k_max; comparisons are false for NaN, so NaN bounds are rejected */
#define AIA_BOUNDS_WHY(k) \
    "breaks the gain bounds: need " #k "_min <= " #k " <= " #k "_max (-inf/+inf: none), not NaN"
#define CHECK_BOUNDS(k)                                                                   \
    do {                                                                                  \
        CHECK(cfg->k##_min <= cfg->k, AIA_ERR_GAIN_BOUNDS, #k "_min", AIA_BOUNDS_WHY(k)); \
        CHECK(cfg->k <= cfg->k##_max, AIA_ERR_GAIN_BOUNDS, #k "_max", AIA_BOUNDS_WHY(k)); \
    } while (0)

aia_status aia_ctrl_config_check(const aia_ctrl_config *cfg, const char **bad_field)
{
    return aia_ctrl_config_explain(cfg, bad_field, NULL);
}

aia_status aia_ctrl_config_explain(const aia_ctrl_config *cfg, const char **bad_field, const char **reason)
{
    if (bad_field != NULL) {
        *bad_field = NULL;
    }
    if (reason != NULL) {
        *reason = NULL;
    }
    if (cfg == NULL) {
        return AIA_ERR_NULL;
    }
    CHECK(isfinite(cfg->dt) && cfg->dt > 0, AIA_ERR_DT, "dt", "must be finite and > 0 s");
    CHECK(isfinite(cfg->kp), AIA_ERR_GAIN, "kp", "must be finite");
    CHECK(isfinite(cfg->ki), AIA_ERR_GAIN, "ki", "must be finite");
    CHECK(isfinite(cfg->kd), AIA_ERR_GAIN, "kd", "must be finite");
    CHECK(cfg->deriv == AIA_DERIV_NONE || cfg->deriv == AIA_DERIV_MEASUREMENT ||
          cfg->deriv == AIA_DERIV_ERROR, AIA_ERR_STRUCTURE, "deriv", "must be NONE, MEASUREMENT or ERROR");
    CHECK(aia_nonneg_finite(cfg->d_filter_tau), AIA_ERR_FILTER, "d_filter_tau", "must be >= 0 s and finite");
    CHECK(aia_nonneg_finite(cfg->d_filter_n), AIA_ERR_FILTER, "d_filter_n", "must be >= 0 and finite");
    CHECK(!(cfg->d_filter_tau > 0 && cfg->d_filter_n > 0), AIA_ERR_FILTER, "d_filter_n",
          "set d_filter_tau or d_filter_n, not both");
    if (cfg->d_filter_n > 0 && cfg->deriv != AIA_DERIV_NONE) {
        CHECK(cfg->kp != 0, AIA_ERR_FILTER, "d_filter_n", "needs kp != 0 (tau = kd / (kp N))");
        CHECK(aia_nonneg_finite(cfg->kd / (cfg->kp * cfg->d_filter_n)), AIA_ERR_FILTER, "d_filter_n",
              "needs kd / kp >= 0 (tau = kd / (kp N) finite and >= 0)");
    }
    CHECK(cfg->adapt == AIA_ADAPT_NONE || cfg->adapt == AIA_ADAPT_FIXED ||
          cfg->adapt == AIA_ADAPT_NONLINEAR, AIA_ERR_ADAPT, "adapt", "must be NONE, FIXED or NONLINEAR");
    CHECK(cfg->reading == AIA_READING_SIGNAL || cfg->reading == AIA_READING_BRANCH,
          AIA_ERR_ADAPT, "reading", "must be SIGNAL or BRANCH");
    CHECK(aia_nonneg_finite(cfg->eta), AIA_ERR_ETA, "eta", "must be >= 0 and finite");
    CHECK(isfinite(cfg->k_n), AIA_ERR_NONLINEAR, "k_n", "must be finite");
    CHECK(isfinite(cfg->e_max) && cfg->e_max > 0, AIA_ERR_NONLINEAR, "e_max", "must be finite and > 0");
    CHECK(cfg->clip_rule == AIA_CLIP_EMAX || cfg->clip_rule == AIA_CLIP_SQRT_EMAX,
          AIA_ERR_NONLINEAR, "clip_rule", "must be EMAX or SQRT_EMAX");
    CHECK(!isnan(cfg->u_min), AIA_ERR_OUTPUT_LIMITS, "u_min", "must not be NaN (-inf for no limit)");
    CHECK(cfg->u_min < cfg->u_max, AIA_ERR_OUTPUT_LIMITS, "u_max",
          "must exceed u_min: need u_min < u_max (-inf/+inf for no limit), not NaN");
    CHECK(cfg->antiwindup == AIA_AW_NONE || cfg->antiwindup == AIA_AW_CONDITIONAL ||
          cfg->antiwindup == AIA_AW_BACKCALC, AIA_ERR_ANTIWINDUP, "antiwindup",
          "must be NONE, CONDITIONAL or BACKCALC");
    CHECK(aia_nonneg_finite(cfg->aw_tt), AIA_ERR_ANTIWINDUP, "aw_tt", "must be >= 0 s and finite (0 = dt)");
    CHECK(cfg->slew_rate > 0, AIA_ERR_SLEW, "slew_rate", "must be > 0 (+inf for no limit)");
    CHECK(cfg->i_term_max > 0, AIA_ERR_INTEGRAL_LIMIT, "i_term_max", "must be > 0 (+inf for no limit)");
    CHECK_BOUNDS(kp);
    CHECK_BOUNDS(ki);
    CHECK_BOUNDS(kd);
    CHECK(aia_nonneg_finite(cfg->leakage), AIA_ERR_LEAKAGE, "leakage", "must be >= 0 and finite");
    CHECK(aia_nonneg_finite(cfg->adapt_deadzone), AIA_ERR_DEADZONE, "adapt_deadzone",
          "must be >= 0 and finite");
    CHECK(cfg->fault_policy == AIA_FAULT_HOLD || cfg->fault_policy == AIA_FAULT_SAFE,
          AIA_ERR_FAULT_POLICY, "fault_policy", "must be HOLD or SAFE");
    CHECK(isfinite(cfg->u_safe), AIA_ERR_FAULT_POLICY, "u_safe", "must be finite");
    CHECK(isfinite(cfg->u_initial), AIA_ERR_FAULT_POLICY, "u_initial", "must be finite");
    CHECK(cfg->fault_policy != AIA_FAULT_SAFE ||
          (cfg->u_min <= cfg->u_safe && cfg->u_safe <= cfg->u_max), AIA_ERR_FAULT_POLICY, "u_safe",
          "must lie within [u_min, u_max] with the SAFE fault policy");
    CHECK(cfg->r_rate > 0, AIA_ERR_POSITIONING, "r_rate", "must be > 0 (+inf for no limit)");
    CHECK(aia_nonneg_finite(cfg->band), AIA_ERR_POSITIONING, "band", "must be >= 0 and finite (0 = none)");
    CHECK(aia_nonneg_finite(cfg->band_exit), AIA_ERR_POSITIONING, "band_exit", "must be >= 0 and finite");
    CHECK(aia_nonneg_finite(cfg->u_dz), AIA_ERR_POSITIONING, "u_dz", "must be >= 0 and finite (0 = none)");
    CHECK(cfg->r_min < INFINITY, AIA_ERR_POSITIONING, "r_min", "must be < +inf (-inf for no limit)");
    CHECK(cfg->r_max > -INFINITY, AIA_ERR_POSITIONING, "r_max", "must be > -inf (+inf for no limit)");
    CHECK(cfg->r_min < cfg->r_max, AIA_ERR_POSITIONING, "r_max", "must be > r_min");
    CHECK(aia_nonneg_finite(cfg->cap_zone), AIA_ERR_POSITIONING, "cap_zone", "must be >= 0 and finite (0 = none)");
    CHECK(aia_nonneg_finite(cfg->cap_u), AIA_ERR_POSITIONING, "cap_u", "must be >= 0 and finite");
    CHECK(aia_nonneg_finite(cfg->band_retry), AIA_ERR_POSITIONING, "band_retry",
          "must be >= 0 and finite (0 = never)");
    CHECK(aia_nonneg_finite(cfg->cap_band), AIA_ERR_POSITIONING, "cap_band", "must be >= 0 and finite (0 = none)");
    CHECK(cfg->kp_far > 0 && isfinite(cfg->kp_far), AIA_ERR_POSITIONING, "kp_far", "must be > 0 and finite (1 = none)");
    CHECK(cfg->kd_far > 0 && isfinite(cfg->kd_far), AIA_ERR_POSITIONING, "kd_far", "must be > 0 and finite (1 = none)");
    CHECK(aia_nonneg_finite(cfg->u_ff), AIA_ERR_POSITIONING, "u_ff", "must be >= 0 and finite (0 = none)");
    CHECK((cfg->kp_far == 1 && cfg->kd_far == 1) || (isfinite(cfg->r_min) && isfinite(cfg->r_max)),
          AIA_ERR_POSITIONING, cfg->kp_far != 1 ? "kp_far" : "kd_far",
          "needs a finite r_min and r_max (the schedule runs from r_min to r_max)");
    CHECK(aia_nonneg_finite(cfg->land_zone), AIA_ERR_POSITIONING, "land_zone", "must be >= 0 and finite (0 = off)");
    CHECK(cfg->land_zone == 0 || (isfinite(cfg->r_min) && isfinite(cfg->r_max)), AIA_ERR_POSITIONING, "land_zone",
          "needs a finite r_min and r_max (the landing model runs from r_min)");
    CHECK(cfg->land_zone == 0 || (isfinite(cfg->u_min) && isfinite(cfg->u_max)), AIA_ERR_POSITIONING, "land_zone",
          "needs a finite u_min and u_max (the full command of an approach)");
    CHECK(cfg->land_u_pos > 0 && isfinite(cfg->land_u_pos), AIA_ERR_POSITIONING, "land_u_pos", "must be > 0 and finite");
    CHECK(cfg->land_u_neg > 0 && isfinite(cfg->land_u_neg), AIA_ERR_POSITIONING, "land_u_neg", "must be > 0 and finite");
    CHECK(aia_nonneg_finite(cfg->land_tau_pos), AIA_ERR_POSITIONING, "land_tau_pos", "must be >= 0 and finite");
    CHECK(aia_nonneg_finite(cfg->land_tau_neg), AIA_ERR_POSITIONING, "land_tau_neg", "must be >= 0 and finite");
    CHECK(isfinite(cfg->land_taux_pos), AIA_ERR_POSITIONING, "land_taux_pos", "must be finite");
    CHECK(isfinite(cfg->land_taux_neg), AIA_ERR_POSITIONING, "land_taux_neg", "must be finite");
    CHECK(cfg->land_pulse_pos > 0 && isfinite(cfg->land_pulse_pos), AIA_ERR_POSITIONING, "land_pulse_pos",
          "must be > 0 and finite");
    CHECK(cfg->land_pulse_neg > 0 && isfinite(cfg->land_pulse_neg), AIA_ERR_POSITIONING, "land_pulse_neg",
          "must be > 0 and finite");
    CHECK(cfg->land_pwm > 0 && cfg->land_pwm < (aia_real)1e9 * cfg->dt, AIA_ERR_POSITIONING, "land_pwm",
          "must be > 0 and below 1e9 samples");
    CHECK(aia_nonneg_finite(cfg->land_tau_v), AIA_ERR_POSITIONING, "land_tau_v", "must be >= 0 and finite");
    CHECK(aia_nonneg_finite(cfg->land_back), AIA_ERR_POSITIONING, "land_back", "must be >= 0 and finite (0 = none)");
    CHECK(aia_nonneg_finite(cfg->land_retry), AIA_ERR_POSITIONING, "land_retry", "must be >= 0 and finite (0 = direct)");
    CHECK(aia_nonneg_finite(cfg->land_stay), AIA_ERR_POSITIONING, "land_stay", "must be >= 0 and finite");
    CHECK(cfg->land_still > 0 && isfinite(cfg->land_still), AIA_ERR_POSITIONING, "land_still", "must be > 0 and finite");
    CHECK(aia_nonneg_finite(cfg->land_wait), AIA_ERR_POSITIONING, "land_wait", "must be >= 0 and finite");
    return AIA_OK;
}

#undef CHECK_BOUNDS
#undef AIA_BOUNDS_WHY
#undef CHECK

aia_status aia_ctrl_config_validate(const aia_ctrl_config *cfg)
{
    return aia_ctrl_config_check(cfg, NULL);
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
    c->hold_t = 0;
    memset(&c->land, 0, sizeof c->land);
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
