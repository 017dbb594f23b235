/*
 * Fixed-point PI, AIA PI and nonlinear AIA PI (see aiactl/aia_fixed.h for
 * the formats, the subset and the error bounds).  aia_fx_step() and
 * aia_fx_cosh() use integer arithmetic only; the conversions from aia_real
 * (aia_fx_config_from_real, aia_fx_from_real) are for start-up or the host.
 */
#include <stdint.h>
#include <string.h>
#include <math.h>

#include "aiactl/aia_fixed.h"
#include "aia_internal.h"
#include "aia_rule.h"

#define AIA_FX_MAGIC 0x41494651

/* The right shift of a negative integer must be arithmetic (floor). */
typedef char aia_fx_asr_is_arithmetic[(((int32_t)-3) >> 1) == -2 ? 1 : -1];

/* ------------------------------------------------------------ primitives */

static aia_q16 fx_sat32(int64_t v, unsigned int *fl)
{
    if (v > INT32_MAX) {
        *fl |= AIA_FX_FLAG_SATURATED;
        return INT32_MAX;
    }
    if (v < INT32_MIN) {
        *fl |= AIA_FX_FLAG_SATURATED;
        return INT32_MIN;
    }
    return (aia_q16)v;
}

static int64_t fx_add64(int64_t a, int64_t b, unsigned int *fl)
{
    if (b > 0 && a > INT64_MAX - b) {
        *fl |= AIA_FX_FLAG_SATURATED;
        return INT64_MAX;
    }
    if (b < 0 && a < INT64_MIN - b) {
        *fl |= AIA_FX_FLAG_SATURATED;
        return INT64_MIN;
    }
    return a + b;
}

static int64_t fx_sub64(int64_t a, int64_t b, unsigned int *fl)
{
    if (b < 0 && a > INT64_MAX + b) {
        *fl |= AIA_FX_FLAG_SATURATED;
        return INT64_MAX;
    }
    if (b > 0 && a < INT64_MIN + b) {
        *fl |= AIA_FX_FLAG_SATURATED;
        return INT64_MIN;
    }
    return a - b;
}

/* round(x / 2^s), ties towards +infinity, without overflow: floor(x/2^s + 1/2) */
#define FX_RSHR(x, s) (((x) >> (s)) + (((x) >> ((s) - 1)) & 1))

/* Q16.16 x Q16.16 -> Q16.16 */
static aia_q16 fx_mul_q16(aia_q16 a, aia_q16 b, unsigned int *fl)
{
    int64_t p = (int64_t)a * b;
    return fx_sat32(FX_RSHR(p, 16), fl);
}

/* Q32.32 x Q16.16 -> Q32.32: round(a b / 2^16) with a 96-bit product
 * a b = ah b 2^32 + al b (ah signed high word, al unsigned low word). */
static aia_q32 fx_mul_w16(aia_q32 a, aia_q16 b, unsigned int *fl)
{
    int64_t hi = (int64_t)(int32_t)(a >> 32) * b;
    int64_t lo = (int64_t)(uint32_t)a * b;
    if (hi > (INT64_MAX >> 16)) {
        *fl |= AIA_FX_FLAG_SATURATED;
        return INT64_MAX;
    }
    if (hi < (INT64_MIN >> 16)) {
        *fl |= AIA_FX_FLAG_SATURATED;
        return INT64_MIN;
    }
    return fx_add64(hi * 65536, FX_RSHR(lo, 16), fl);
}

/* Q32.32 x Q16.16 -> Q16.16: round(a b / 2^32) */
static aia_q16 fx_mul_w16_q16(aia_q32 a, aia_q16 b, unsigned int *fl)
{
    int64_t hi = (int64_t)(int32_t)(a >> 32) * b;
    int64_t lo = (int64_t)(uint32_t)a * b;
    return fx_sat32(hi + FX_RSHR(lo, 32), fl);
}

/* Q32.32 x Q0.32 -> Q32.32: round(a dt / 2^32); |result| <= |a|, no overflow */
static aia_q32 fx_mul_dt(aia_q32 a, uint32_t dt)
{
    int64_t hi = (int64_t)(int32_t)(a >> 32) * (int64_t)dt;
    uint64_t lo = (uint64_t)(uint32_t)a * dt;
    return hi + (int64_t)((lo >> 32) + ((lo >> 31) & 1u));
}

/* Q32.32 -> Q16.16, rounded, saturating */
static aia_q16 fx_q32_to_q16(aia_q32 a, unsigned int *fl)
{
    return fx_sat32(FX_RSHR(a, 16), fl);
}

static aia_q16 fx_abs16(aia_q16 x)
{
    if (x == INT32_MIN) {
        return INT32_MAX;
    }
    return x < 0 ? -x : x;
}

static int fx_sign64(int64_t x)
{
    return (x > 0) - (x < 0);
}

/* ------------------------------------------------------------------ cosh */

#define FX_LN2_Q30 744261118LL     /* round(ln 2 * 2^30) */
#define FX_INVLN2_Q30 1549082005LL /* round(2^30 / ln 2) */
#define FX_COSH_XSAT 726818        /* cosh(x) > 32768 for x >= this (Q16.16) */

/* 2^30 / k!, k = 0..9 (Taylor coefficients of exp in Q2.30) */
static const int32_t fx_exp_coef[10] = {
    1073741824, 1073741824, 536870912, 178956971, 44739243,
    8947849, 1491308, 213044, 26631, 2959
};

/* exp(r) in Q2.30 for r (Q2.30) in about [-ln2/2^16, ln2] */
static int64_t fx_exp_poly(int64_t r30)
{
    int64_t p = fx_exp_coef[9];
    int k;
    for (k = 8; k >= 0; k--) {
        p = FX_RSHR(p * r30, 30) + fx_exp_coef[k];
    }
    return p;
}

aia_q16 aia_fx_cosh(aia_q16 x)
{
    int32_t ax = fx_abs16(x);
    int64_t n, r30, ep, em, sum;
    if (ax >= FX_COSH_XSAT) {
        return AIA_Q16_MAX;
    }
    /* ax = n ln2 + r, n = floor(ax / ln2) (ax < 2^20: the product fits) */
    n = (int64_t)(((uint64_t)ax * (uint64_t)FX_INVLN2_Q30) >> 46);
    r30 = (int64_t)ax * 16384 - n * FX_LN2_Q30;
    ep = fx_exp_poly(r30);      /* e^r, Q2.30, in [1, 2] */
    em = fx_exp_poly(-r30);     /* e^-r, Q2.30, in [1/2, 1] */
    /* Q32.32: e^ax = e^r 2^n, e^-ax = e^-r 2^-n (n <= 15: e^ax < 2^48) */
    em *= 4;
    sum = ep * ((int64_t)4 << n) + (n == 0 ? em : FX_RSHR(em, n));
    /* cosh = sum / 2, Q32.32 -> Q16.16 */
    sum = FX_RSHR(sum, 17);
    return sum > INT32_MAX ? AIA_Q16_MAX : (aia_q16)sum;
}

aia_q16 aia_fx_sqrt(aia_q16 x)
{
    /* sqrt(x / 2^16) 2^16 = sqrt(x 2^16): integer square root, bit by bit */
    uint64_t v, res = 0, bit = (uint64_t)1 << 46;
    if (x <= 0) {
        return 0;
    }
    v = (uint64_t)x << 16;
    while (bit > v) {
        bit >>= 2;
    }
    while (bit != 0) {
        if (v >= res + bit) {
            v -= res + bit;
            res = (res >> 1) + bit;
        } else {
            res >>= 1;
        }
        bit >>= 2;
    }
    return (aia_q16)res;
}

static aia_q16 fx_clip_limit(const aia_fx_config *cfg)
{
    return cfg->clip_rule == AIA_CLIP_SQRT_EMAX ? aia_fx_sqrt(cfg->e_max) : cfg->e_max;
}

static aia_q16 fx_eta_of(aia_q16 e, aia_q16 k_n, aia_q16 e_max, aia_q16 lim, unsigned int *fl)
{
    aia_q16 eb = e;
    if (fx_abs16(e) > e_max) {
        eb = e > 0 ? lim : -lim;
    }
    return aia_fx_cosh(fx_mul_q16(k_n, eb, fl));
}

aia_q16 aia_fx_nonlinear_eta(aia_q16 e, aia_q16 k_n, aia_q16 e_max, int clip_rule)
{
    unsigned int fl = 0;
    aia_q16 lim = clip_rule == AIA_CLIP_SQRT_EMAX ? aia_fx_sqrt(e_max) : e_max;
    return fx_eta_of(e, k_n, e_max, lim, &fl);
}

/* ------------------------------------------------------------ conversions */

#if AIA_REAL_IS_FLOAT
#define FX_EXACT_INT ((aia_real)8388608.0)   /* 2^23: above, every float is an integer */
#else
#define FX_EXACT_INT ((aia_real)4503599627370496.0) /* 2^52 */
#endif

/* Round half away from zero of a value already known to fit the target,
 * returned as an integer-valued aia_real (the conversion that follows is then
 * exact).  v - trunc(v) is exact below 2^52 (2^23), so the tie test is exact:
 * adding 0.5 instead would round 0.49999999999999994 up to 1. */
static aia_real fx_round_real(aia_real v)
{
    aia_real a = v >= 0 ? v : -v, t;
    if (!(a < FX_EXACT_INT)) {
        return v; /* an integer already */
    }
    t = (aia_real)(int64_t)a;
    if (a - t >= (aia_real)0.5) {
        t += 1;
    }
    return v >= 0 ? t : -t;
}

/* *v = x * scale rounded (0 for NaN), returning 0; or +1 / -1 where
 * x * scale is at or beyond hi / lo: the caller saturates */
static int fx_scale_real(aia_real x, aia_real scale, aia_real hi, aia_real lo, aia_real *v)
{
    if (x != x) {
        *v = 0;
        return 0;
    }
    *v = x * scale;
    if (*v >= hi) {
        return 1;
    }
    if (*v <= lo) {
        return -1;
    }
    *v = fx_round_real(*v);
    return 0;
}

/* Range of the rounded values the casts below accept: exactly the values
 * fx_scale_real() lets through (|v| below the limit it compares against,
 * rounded half away from zero), all representable in the target type. */
#define FX_Q16_FITS(v) ((v) > (aia_real)-2147483648.5 && (v) < (aia_real)2147483647.5)
#define FX_Q32_FITS(v) ((v) > (aia_real)-9223372036854775807.0 && (v) < (aia_real)9223372036854775807.0)

aia_q16 aia_fx_from_real(aia_real x)
{
    aia_real v;
    int over = fx_scale_real(x, (aia_real)65536.0, (aia_real)2147483647.0, (aia_real)-2147483648.0, &v);
    if (over == 0 && !FX_Q16_FITS(v)) {
        over = v > 0 ? 1 : -1; /* not reached: defensive, the cast below is never UB */
    }
    return over > 0 ? AIA_Q16_MAX : over < 0 ? AIA_Q16_MIN : (aia_q16)v;
}

aia_real aia_fx_to_real(aia_q16 x)
{
    return (aia_real)x * (aia_real)(1.0 / 65536.0);
}

aia_q32 aia_fx_q32_from_real(aia_real x)
{
    aia_real v;
    int over = fx_scale_real(x, (aia_real)4294967296.0, (aia_real)9223372036854775807.0,
                             (aia_real)-9223372036854775807.0, &v);
    if (over == 0 && !FX_Q32_FITS(v)) {
        over = v > 0 ? 1 : -1; /* not reached: defensive, the cast below is never UB */
    }
    return over > 0 ? AIA_Q32_MAX : over < 0 ? AIA_Q32_MIN : (aia_q32)v;
}

aia_real aia_fx_q32_to_real(aia_q32 x)
{
    return (aia_real)x * (aia_real)(1.0 / 4294967296.0);
}

/* ---------------------------------------------------------- configuration */

aia_status aia_fx_config_default(aia_fx_config *cfg)
{
    if (cfg == NULL) {
        return AIA_ERR_NULL;
    }
    memset(cfg, 0, sizeof *cfg);
    cfg->dt = AIA_UQ32(0.001);
    cfg->kp = AIA_Q32(1.0);
    cfg->ki = 0;
    cfg->adapt = AIA_ADAPT_NONE;
    cfg->reading = AIA_READING_SIGNAL;
    cfg->eta = 0;
    cfg->k_n = 0;
    cfg->e_max = AIA_Q16_ONE;
    cfg->clip_rule = AIA_CLIP_EMAX;
    cfg->u_min = AIA_Q16_MIN;
    cfg->u_max = AIA_Q16_MAX;
    cfg->antiwindup = AIA_AW_CONDITIONAL;
    cfg->kp_min = AIA_Q32_MIN;
    cfg->kp_max = AIA_Q32_MAX;
    cfg->ki_min = AIA_Q32_MIN;
    cfg->ki_max = AIA_Q32_MAX;
    cfg->leakage = 0;
    cfg->adapt_deadzone = 0;
    cfg->u_initial = 0;
    cfg->r_min = AIA_Q16_MIN;
    cfg->r_max = AIA_Q16_MAX;
    return AIA_OK;
}

/* the first failing rule: its status and the field it is stated for (the
 * shared rule of aia_rule.h; the fixed-point checks give no reason text) */
#define FX_CHECK(cond, status, field) AIA_RULE(cond, status, field, "")

aia_status aia_fx_config_check(const aia_fx_config *cfg, const char **bad_field)
{
    const char **const reason = NULL;
    if (bad_field != NULL) {
        *bad_field = NULL;
    }
    if (cfg == NULL) {
        return AIA_ERR_NULL;
    }
    FX_CHECK(cfg->dt != 0, AIA_ERR_DT, "dt");
    FX_CHECK(cfg->adapt == AIA_ADAPT_NONE || cfg->adapt == AIA_ADAPT_FIXED ||
             cfg->adapt == AIA_ADAPT_NONLINEAR, AIA_ERR_ADAPT, "adapt");
    FX_CHECK(cfg->reading == AIA_READING_SIGNAL || cfg->reading == AIA_READING_BRANCH,
             AIA_ERR_ADAPT, "reading");
    FX_CHECK(cfg->eta >= 0, AIA_ERR_ETA, "eta");
    FX_CHECK(cfg->e_max > 0, AIA_ERR_NONLINEAR, "e_max");
    FX_CHECK(cfg->clip_rule == AIA_CLIP_EMAX || cfg->clip_rule == AIA_CLIP_SQRT_EMAX,
             AIA_ERR_NONLINEAR, "clip_rule");
    FX_CHECK(cfg->u_min < cfg->u_max, AIA_ERR_OUTPUT_LIMITS, "u_max");
    FX_CHECK(cfg->antiwindup == AIA_AW_NONE || cfg->antiwindup == AIA_AW_CONDITIONAL,
             AIA_ERR_ANTIWINDUP, "antiwindup");
    FX_CHECK(cfg->kp_min <= cfg->kp, AIA_ERR_GAIN_BOUNDS, "kp_min");
    FX_CHECK(cfg->kp <= cfg->kp_max, AIA_ERR_GAIN_BOUNDS, "kp_max");
    FX_CHECK(cfg->ki_min <= cfg->ki, AIA_ERR_GAIN_BOUNDS, "ki_min");
    FX_CHECK(cfg->ki <= cfg->ki_max, AIA_ERR_GAIN_BOUNDS, "ki_max");
    FX_CHECK(cfg->leakage >= 0, AIA_ERR_LEAKAGE, "leakage");
    FX_CHECK(cfg->adapt_deadzone >= 0, AIA_ERR_DEADZONE, "adapt_deadzone");
    /* a rate limit must move r' by at least one Q32.32 LSB per sample */
    FX_CHECK(cfg->r_rate == 0 || (cfg->r_rate > 0 && fx_mul_dt(cfg->r_rate, cfg->dt) > 0),
             AIA_ERR_POSITIONING, "r_rate");
    FX_CHECK(cfg->band >= 0, AIA_ERR_POSITIONING, "band");
    FX_CHECK(cfg->band_exit >= 0, AIA_ERR_POSITIONING, "band_exit");
    FX_CHECK(cfg->u_dz >= 0, AIA_ERR_POSITIONING, "u_dz");
    FX_CHECK(cfg->r_min <= cfg->r_max, AIA_ERR_POSITIONING, "r_max");
    FX_CHECK(cfg->cap_zone >= 0, AIA_ERR_POSITIONING, "cap_zone");
    FX_CHECK(cfg->cap_u >= 0, AIA_ERR_POSITIONING, "cap_u");
    FX_CHECK(cfg->cap_band >= 0, AIA_ERR_POSITIONING, "cap_band");
    FX_CHECK(cfg->u_ff >= 0, AIA_ERR_POSITIONING, "u_ff");
    FX_CHECK(cfg->kp_slope == 0 || (cfg->r_min < cfg->r_max && (int64_t)cfg->r_max - cfg->r_min < ((int64_t)1 << 31)),
             AIA_ERR_POSITIONING, "kp_slope");
    return AIA_OK;
}

#undef FX_CHECK

aia_status aia_fx_config_validate(const aia_fx_config *cfg)
{
    return aia_fx_config_check(cfg, NULL);
}

/* name the field (if asked) and return st */
static aia_status aia_fx_refuse(const char **bad_field, const char *name, aia_status st)
{
    if (bad_field != NULL) {
        *bad_field = name;
    }
    return st;
}

/* |v| < lim (NaN is refused by the validated configuration already) */
static int fx_fits(aia_real v, aia_real lim)
{
    return v < lim && v > -lim;
}

static aia_q32 fx_bound_q32(aia_real v)
{
    return aia_fx_q32_from_real(v); /* saturates: +-inf -> "no bound" */
}

/*
 * AIA_FX_FIELD_<f>: THE list of the aia_ctrl_config fields the fixed-point
 * controller implements (converted below), or that have no meaning for a
 * PI in fixed point (kd and the derivative fields: aia_fx_config_from_real
 * refuses a PID, a PI ignores them as in floating point; aw_tt: only for
 * back-calculation, refused; fault_policy, u_safe: an integer input is never
 * non-finite).  aia_fx_config_from_real() refuses any other field at a value
 * other than its default with AIA_ERR_FIXED_UNSUPPORTED and names it
 * (aia_fx_config_from_real_check): implementing a field in fixed point is
 * converting it below and listing it here.
 */
#define AIA_FX_FIELD_dt AIA_PP_MARK(1)
#define AIA_FX_FIELD_kp AIA_PP_MARK(1)
#define AIA_FX_FIELD_ki AIA_PP_MARK(1)
#define AIA_FX_FIELD_kd AIA_PP_MARK(1)
#define AIA_FX_FIELD_deriv AIA_PP_MARK(1)
#define AIA_FX_FIELD_d_filter_tau AIA_PP_MARK(1)
#define AIA_FX_FIELD_d_filter_n AIA_PP_MARK(1)
#define AIA_FX_FIELD_adapt AIA_PP_MARK(1)
#define AIA_FX_FIELD_reading AIA_PP_MARK(1)
#define AIA_FX_FIELD_eta AIA_PP_MARK(1)
#define AIA_FX_FIELD_k_n AIA_PP_MARK(1)
#define AIA_FX_FIELD_e_max AIA_PP_MARK(1)
#define AIA_FX_FIELD_clip_rule AIA_PP_MARK(1)
#define AIA_FX_FIELD_u_min AIA_PP_MARK(1)
#define AIA_FX_FIELD_u_max AIA_PP_MARK(1)
#define AIA_FX_FIELD_antiwindup AIA_PP_MARK(1)
#define AIA_FX_FIELD_aw_tt AIA_PP_MARK(1)
#define AIA_FX_FIELD_kp_min AIA_PP_MARK(1)
#define AIA_FX_FIELD_kp_max AIA_PP_MARK(1)
#define AIA_FX_FIELD_ki_min AIA_PP_MARK(1)
#define AIA_FX_FIELD_ki_max AIA_PP_MARK(1)
#define AIA_FX_FIELD_kd_min AIA_PP_MARK(1)
#define AIA_FX_FIELD_kd_max AIA_PP_MARK(1)
#define AIA_FX_FIELD_leakage AIA_PP_MARK(1)
#define AIA_FX_FIELD_adapt_deadzone AIA_PP_MARK(1)
#define AIA_FX_FIELD_fault_policy AIA_PP_MARK(1)
#define AIA_FX_FIELD_u_safe AIA_PP_MARK(1)
#define AIA_FX_FIELD_u_initial AIA_PP_MARK(1)
#define AIA_FX_FIELD_r_rate AIA_PP_MARK(1)
#define AIA_FX_FIELD_band AIA_PP_MARK(1)
#define AIA_FX_FIELD_band_exit AIA_PP_MARK(1)
#define AIA_FX_FIELD_u_dz AIA_PP_MARK(1)
#define AIA_FX_FIELD_r_min AIA_PP_MARK(1)
#define AIA_FX_FIELD_r_max AIA_PP_MARK(1)
#define AIA_FX_FIELD_cap_zone AIA_PP_MARK(1)
#define AIA_FX_FIELD_cap_u AIA_PP_MARK(1)
#define AIA_FX_FIELD_band_retry AIA_PP_MARK(1)
#define AIA_FX_FIELD_cap_band AIA_PP_MARK(1)
#define AIA_FX_FIELD_kp_far AIA_PP_MARK(1)
#define AIA_FX_FIELD_u_ff AIA_PP_MARK(1)
/* the landing law's parameters act only with land_zone > 0, which the fixed-point core refuses
 * (land_zone is not listed): with land_zone 0 any value of them is the law without landing */
#define AIA_FX_FIELD_land_u_pos AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_u_neg AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_tau_pos AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_tau_neg AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_taux_pos AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_taux_neg AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_pulse_pos AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_pulse_neg AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_pwm AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_tau_v AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_back AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_retry AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_stay AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_still AIA_PP_MARK(1)
#define AIA_FX_FIELD_land_wait AIA_PP_MARK(1)

/* the first field outside AIA_FX_FIELD_* that is not at its default, or NULL
 * (generated from AIA_CTRL_CONFIG_FIELDS; a NaN is never a default) */
static const char *fx_unsupported_field(const aia_ctrl_config *cfg)
{
#define FX_OFF_R(name, dflt)                                                             \
    AIA_PP_IFNOT(AIA_PP_CLASS(AIA_FX_FIELD_##name))(                                     \
        if (!(cfg->name == (aia_real)(dflt))) return #name;)
#define FX_OFF_E(name, type, dflt)                                                       \
    AIA_PP_IFNOT(AIA_PP_CLASS(AIA_FX_FIELD_##name))(if (cfg->name != (dflt)) return #name;)
    AIA_CTRL_CONFIG_FIELDS(FX_OFF_R, FX_OFF_E)
#undef FX_OFF_R
#undef FX_OFF_E
    return NULL;
}

/* The positioning features (cfg validated): r_rate (INFINITY = off -> 0),
 * band, band_exit, u_dz.  Refuses (AIA_ERR_POSITIONING) a value beyond the
 * format, and a feature that is on in cfg but would round to off. */
static aia_status fx_pos_from_real(aia_fx_config *out, const aia_ctrl_config *cfg, const char **bad_field)
{
    const aia_real q16_lim = (aia_real)32768.0;
    out->r_rate = 0;
    if (cfg->r_rate < INFINITY) {
        out->r_rate = aia_fx_q32_from_real(cfg->r_rate);
        if (!fx_fits(cfg->r_rate, (aia_real)2147483648.0) || out->r_rate <= 0) {
            return aia_fx_refuse(bad_field, "r_rate", AIA_ERR_POSITIONING);
        }
    }
    if (!fx_fits(cfg->band, q16_lim)) {
        return aia_fx_refuse(bad_field, "band", AIA_ERR_POSITIONING);
    }
    if (!fx_fits(cfg->band_exit, q16_lim)) {
        return aia_fx_refuse(bad_field, "band_exit", AIA_ERR_POSITIONING);
    }
    if (!fx_fits(cfg->u_dz, q16_lim)) {
        return aia_fx_refuse(bad_field, "u_dz", AIA_ERR_POSITIONING);
    }
    out->band = aia_fx_from_real(cfg->band);
    out->band_exit = aia_fx_from_real(cfg->band_exit);
    out->u_dz = aia_fx_from_real(cfg->u_dz);
    if (cfg->band > 0 && out->band == 0) {
        return aia_fx_refuse(bad_field, "band", AIA_ERR_POSITIONING);
    }
    if (cfg->u_dz > 0 && out->u_dz == 0) {
        return aia_fx_refuse(bad_field, "u_dz", AIA_ERR_POSITIONING);
    }
    /* whole-stroke features: an infinite end is the format's extreme (off) */
    out->r_min = AIA_Q16_MIN;
    out->r_max = AIA_Q16_MAX;
    if (cfg->r_min > -INFINITY) {
        if (!fx_fits(cfg->r_min, q16_lim)) {
            return aia_fx_refuse(bad_field, "r_min", AIA_ERR_POSITIONING);
        }
        out->r_min = aia_fx_from_real(cfg->r_min);
    }
    if (cfg->r_max < INFINITY) {
        if (!fx_fits(cfg->r_max, q16_lim)) {
            return aia_fx_refuse(bad_field, "r_max", AIA_ERR_POSITIONING);
        }
        out->r_max = aia_fx_from_real(cfg->r_max);
    }
    if (!fx_fits(cfg->cap_zone, q16_lim)) {
        return aia_fx_refuse(bad_field, "cap_zone", AIA_ERR_POSITIONING);
    }
    if (!fx_fits(cfg->cap_u, q16_lim)) {
        return aia_fx_refuse(bad_field, "cap_u", AIA_ERR_POSITIONING);
    }
    if (!fx_fits(cfg->cap_band, q16_lim)) {
        return aia_fx_refuse(bad_field, "cap_band", AIA_ERR_POSITIONING);
    }
    out->cap_band = aia_fx_from_real(cfg->cap_band);
    if (cfg->cap_band > 0 && out->cap_band == 0) {
        return aia_fx_refuse(bad_field, "cap_band", AIA_ERR_POSITIONING);
    }
    out->cap_zone = aia_fx_from_real(cfg->cap_zone);
    out->cap_u = aia_fx_from_real(cfg->cap_u);
    if (cfg->cap_zone > 0 && out->cap_zone == 0) {
        return aia_fx_refuse(bad_field, "cap_zone", AIA_ERR_POSITIONING);
    }
    if (!fx_fits(cfg->u_ff, q16_lim)) {
        return aia_fx_refuse(bad_field, "u_ff", AIA_ERR_POSITIONING);
    }
    out->u_ff = aia_fx_from_real(cfg->u_ff);
    if (cfg->u_ff > 0 && out->u_ff == 0) {
        return aia_fx_refuse(bad_field, "u_ff", AIA_ERR_POSITIONING);
    }
    /* 5a. the Kp schedule as a slope per output unit (kd_far: no derivative in fixed point) */
    out->kp_slope = 0;
    if (cfg->kp_far != 1) {
        const aia_real span = cfg->r_max - cfg->r_min; /* finite: aia_ctrl_config_check */
        const aia_real slope = (cfg->kp_far - 1) / span;
        if (!(span < q16_lim) || !fx_fits(slope, (aia_real)2147483648.0)) {
            return aia_fx_refuse(bad_field, "kp_far", AIA_ERR_POSITIONING);
        }
        out->kp_slope = aia_fx_q32_from_real(slope);
        if (out->kp_slope == 0) {
            return aia_fx_refuse(bad_field, "kp_far", AIA_ERR_POSITIONING);
        }
    }
    /* the hold retry counts samples: it leaves after floor(band_retry / dt) + 1 of them */
    out->band_retry_n = 0;
    if (cfg->band_retry > 0) {
        const aia_real n = cfg->band_retry / cfg->dt;
        if (!(n < (aia_real)4294967295.0)) {
            return aia_fx_refuse(bad_field, "band_retry", AIA_ERR_POSITIONING);
        }
        out->band_retry_n = (uint32_t)n; /* floor: n >= 0 */
        if (out->band_retry_n == 0) {
            return aia_fx_refuse(bad_field, "band_retry", AIA_ERR_POSITIONING);
        }
    }
    return AIA_OK;
}

aia_status aia_fx_config_from_real(aia_fx_config *fx, const aia_ctrl_config *cfg)
{
    return aia_fx_config_from_real_check(fx, cfg, NULL);
}

aia_status aia_fx_config_from_real_check(aia_fx_config *fx, const aia_ctrl_config *cfg,
                                         const char **bad_field)
{
    aia_fx_config out;
    aia_status st;
    const aia_real q16_lim = (aia_real)32768.0;
    const aia_real q32_lim = (aia_real)2147483648.0;
    const char *unsupported;
    aia_real v;
    if (bad_field != NULL) {
        *bad_field = NULL;
    }
    if (fx == NULL || cfg == NULL) {
        return AIA_ERR_NULL;
    }
    st = aia_ctrl_config_check(cfg, bad_field);
    if (st != AIA_OK) {
        return st;
    }
    if (cfg->deriv != AIA_DERIV_NONE) {
        return aia_fx_refuse(bad_field, "deriv", AIA_ERR_STRUCTURE);
    }
    if (cfg->antiwindup == AIA_AW_BACKCALC) {
        return aia_fx_refuse(bad_field, "antiwindup", AIA_ERR_ANTIWINDUP);
    }
    unsupported = fx_unsupported_field(cfg);
    if (unsupported != NULL) {
        return aia_fx_refuse(bad_field, unsupported, AIA_ERR_FIXED_UNSUPPORTED);
    }
    if (!(cfg->dt < 1)) {
        return AIA_ERR_DT;
    }
    if (!fx_fits(cfg->kp, q32_lim) || !fx_fits(cfg->ki, q32_lim)) {
        return AIA_ERR_GAIN;
    }
    if (!fx_fits(cfg->eta, q32_lim)) {
        return AIA_ERR_ETA;
    }
    if (!fx_fits(cfg->k_n, q16_lim) || !fx_fits(cfg->e_max, q16_lim)) {
        return AIA_ERR_NONLINEAR;
    }
    if (!fx_fits(cfg->leakage, q16_lim)) {
        return AIA_ERR_LEAKAGE;
    }
    if (!fx_fits(cfg->adapt_deadzone, q16_lim)) {
        return AIA_ERR_DEADZONE;
    }
    memset(&out, 0, sizeof out);
    /* dt as UQ0.32 in [1, 2^32 - 1]: range-checked before the conversion
     * (dt just below 1 s rounds to 2^32, which a uint32_t cannot hold) */
    v = cfg->dt * (aia_real)4294967296.0;
    if (!(v >= (aia_real)0.5 && v < (aia_real)4294967295.5)) {
        return AIA_ERR_DT;
    }
    v = fx_round_real(v); /* an integer in [1, 2^32 - 1] */
    out.dt = (uint32_t)v;
    out.kp = aia_fx_q32_from_real(cfg->kp);
    out.ki = aia_fx_q32_from_real(cfg->ki);
    out.adapt = cfg->adapt;
    out.reading = cfg->reading;
    out.eta = aia_fx_q32_from_real(cfg->eta);
    out.k_n = aia_fx_from_real(cfg->k_n);
    out.e_max = aia_fx_from_real(cfg->e_max);
    if (out.e_max <= 0) {
        return AIA_ERR_NONLINEAR;
    }
    out.clip_rule = cfg->clip_rule;
    out.u_min = aia_fx_from_real(cfg->u_min); /* saturates: beyond the range = no limit */
    out.u_max = aia_fx_from_real(cfg->u_max);
    out.antiwindup = cfg->antiwindup;
    out.kp_min = fx_bound_q32(cfg->kp_min);
    out.kp_max = fx_bound_q32(cfg->kp_max);
    out.ki_min = fx_bound_q32(cfg->ki_min);
    out.ki_max = fx_bound_q32(cfg->ki_max);
    out.leakage = aia_fx_from_real(cfg->leakage);
    out.adapt_deadzone = aia_fx_from_real(cfg->adapt_deadzone);
    out.u_initial = aia_fx_from_real(cfg->u_initial);
    st = fx_pos_from_real(&out, cfg, bad_field);
    if (st != AIA_OK) {
        return st;
    }
    st = aia_fx_config_check(&out, bad_field); /* the fields of aia_fx_config have the same names */
    if (st != AIA_OK) {
        return st;
    }
    *fx = out;
    return AIA_OK;
}

aia_status aia_fx_init(aia_fx_ctrl *c, const aia_fx_config *cfg)
{
    aia_status st;
    if (c == NULL || cfg == NULL) {
        return AIA_ERR_NULL;
    }
    st = aia_fx_config_validate(cfg);
    if (st != AIA_OK) {
        return st;
    }
    memset(c, 0, sizeof *c);
    c->cfg = *cfg;
    c->initialised = AIA_FX_MAGIC;
    return aia_fx_reset(c);
}

aia_status aia_fx_reset(aia_fx_ctrl *c)
{
    if (c == NULL) {
        return AIA_ERR_NULL;
    }
    if (c->initialised != AIA_FX_MAGIC) {
        return AIA_ERR_STATE;
    }
    c->kp = c->cfg.kp;
    c->ki = c->cfg.ki;
    c->integ = 0;
    c->eta = 0;
    c->e = 0;
    c->p_term = 0;
    c->i_term = 0;
    c->u_unsat = c->cfg.u_initial;
    c->u = c->cfg.u_initial;
    c->clip_lim = fx_clip_limit(&c->cfg);
    c->flags = 0;
    c->n_steps = 0;
    c->r_f = 0;
    c->in_band = 0;
    c->hold_n = 0;
    return AIA_OK;
}

/* ------------------------------------------------------------------- step */

static aia_q16 fx_limit(aia_q16 umin, aia_q16 umax, aia_q16 v, unsigned int *fl)
{
    if (v > umax) {
        *fl |= AIA_FLAG_SAT_HIGH;
        return umax;
    }
    if (v < umin) {
        *fl |= AIA_FLAG_SAT_LOW;
        return umin;
    }
    return v;
}

static aia_q32 fx_adapt(aia_q32 k, aia_q32 k0, aia_q32 g_y, uint32_t dt, aia_q16 leakage,
                        aia_q32 kmin, aia_q32 kmax, unsigned int *fl)
{
    aia_q32 rate = g_y, kn;
    if (leakage > 0) {
        rate = fx_sub64(g_y, fx_mul_w16(fx_sub64(k, k0, fl), leakage, fl), fl);
    }
    kn = fx_add64(k, fx_mul_dt(rate, dt), fl);
    if (kn > kmax) {
        kn = kmax;
        *fl |= AIA_FLAG_GAIN_BOUND;
    } else if (kn < kmin) {
        kn = kmin;
        *fl |= AIA_FLAG_GAIN_BOUND;
    }
    return kn;
}

/* steps 5, 5b and 5c: u_unsat = P + I, plus sign(P + I) u_dz and sign(e) u_ff outside the band, saturated once
 * (the offset goes the way of the sum: saturating before it would give the same value) */
static aia_q16 fx_u_unsat(const aia_fx_config *cfg, int in_band, aia_q16 e, aia_q16 p, aia_q16 iterm,
                          unsigned int *fl)
{
    int64_t s = (int64_t)p + iterm;
    if (cfg->u_dz > 0 && !in_band) {
        s += s > 0 ? cfg->u_dz : (s < 0 ? -(int64_t)cfg->u_dz : 0);
    }
    /* 5c. Coulomb feed-forward sign(e) u_ff */
    if (cfg->u_ff > 0 && !in_band) {
        s += e > 0 ? cfg->u_ff : (e < 0 ? -(int64_t)cfg->u_ff : 0);
    }
    return fx_sat32(s, fl);
}

aia_status aia_fx_step(aia_fx_ctrl *c, aia_q16 r, aia_q16 y, aia_q16 *u_out)
{
    const aia_fx_config *cfg;
    unsigned int fl = 0;
    aia_q16 e, kp16, ki16, p, iterm, u_unsat, u, rf16 = r;
    aia_q32 integ, eta = 0;
    aia_q32 rq; /* r in Q32.32 */
    aia_q32 rf;
    aia_q16 umin, umax;
    int in_band = 0;
    uint32_t hold_n = 0;

    if (c == NULL || u_out == NULL) {
        return AIA_ERR_NULL;
    }
    if (c->initialised != AIA_FX_MAGIC) {
        return AIA_ERR_STATE;
    }
    cfg = &c->cfg;

    /* 1a. usable stroke (r_min = r_max, as a zero initialiser leaves them: none) */
    if (cfg->r_min == cfg->r_max) {
        /* off */
    } else if (r < cfg->r_min) {
        r = cfg->r_min;
    } else if (r > cfg->r_max) {
        r = cfg->r_max;
    }
    rf16 = r;
    rq = (aia_q32)r * 65536;
    rf = rq;
    /* 1b. reference rate limit: r' = clip(r, r'_{k-1} -+ r_rate dt) in Q32.32,
     * r'_{-1} = y_0 (|r|, |r'| < 2^47: the differences cannot overflow) */
    if (cfg->r_rate > 0) {
        const aia_q32 ro = c->n_steps == 0 ? (aia_q32)y * 65536 : c->r_f;
        const aia_q32 dr = fx_mul_dt(cfg->r_rate, cfg->dt);
        if (rq - ro > dr) {
            rf = ro + dr;
        } else if (rq - ro < -dr) {
            rf = ro - dr;
        }
        rf16 = fx_sat32(FX_RSHR(rf, 16), &fl); /* inside [r, r'_{k-1}]: no saturation */
    }
    /* 2. error */
    e = fx_sat32((int64_t)rf16 - y, &fl);
    /* 2b. error dead-band with hysteresis: enter at |e| <= band once r' = r,
     * leave at |e| > max(band, band_exit) */
    if (cfg->band > 0) {
        const aia_q16 ae = fx_abs16(e);
        const aia_q16 bx = cfg->band_exit > cfg->band ? cfg->band_exit : cfg->band;
        int near = 0, stay;
        /* 2b'. short of a target next to a cap by <= cap_band, inside its braking zone */
        if (cfg->cap_band > 0 && cfg->cap_zone > 0) {
            const int lo = (int64_t)y < (int64_t)cfg->r_min + cfg->cap_zone;
            const int hi = (int64_t)y > (int64_t)cfg->r_max - cfg->cap_zone;
            const int64_t etw = lo ? -(int64_t)e : (int64_t)e;
            near = (lo || hi) && etw > 0 && etw <= cfg->cap_band;
        }
        stay = c->in_band && (ae <= bx || near);
        /* 2c. hold retry: held with |e| > band for more than band_retry_n samples (not in 2b') */
        if (cfg->band_retry_n > 0 && stay && ae > cfg->band && !near) {
            hold_n = c->hold_n + 1;
            if (hold_n > cfg->band_retry_n) {
                stay = 0;
                hold_n = 0;
            }
        }
        if (stay || ((ae <= cfg->band || near) && rf == rq)) {
            in_band = 1;
            fl |= AIA_FLAG_BAND;
        }
    }
    /* 4. integral, rectangle rule: I += dt e (Q16.16 x Q0.32 = Q16.48 -> Q32.32); held in the band */
    integ = in_band ? c->integ : fx_add64(c->integ, FX_RSHR((int64_t)e * (int64_t)cfg->dt, 16), &fl);
    /* 5. unsaturated output with the gains rounded to Q16.16 (no P action in the band), 5b */
    kp16 = fx_q32_to_q16(c->kp, &fl);
    ki16 = fx_q32_to_q16(c->ki, &fl);
    p = in_band ? 0 : fx_mul_q16(kp16, e, &fl);
    /* 5a. Kp scheduled on the position: p (1 + kp_slope (clip(y) - r_min)), the factor in Q32.32 */
    if (cfg->kp_slope != 0 && p != 0) {
        const aia_q16 yc = y < cfg->r_min ? cfg->r_min : (y > cfg->r_max ? cfg->r_max : y);
        const aia_q32 f = fx_add64((aia_q32)1 << 32, fx_mul_w16(cfg->kp_slope, (aia_q16)((int64_t)yc - cfg->r_min), &fl), &fl);
        p = fx_mul_w16_q16(f, p, &fl);
    }
    iterm = fx_mul_w16_q16(integ, ki16, &fl);
    u_unsat = fx_u_unsat(cfg, in_band, e, p, iterm, &fl);
    /* 6. output limits, 6b. braking near the ends of the usable stroke */
    umin = cfg->u_min;
    umax = cfg->u_max;
    if (cfg->cap_zone > 0) {
        if ((int64_t)y < (int64_t)cfg->r_min + cfg->cap_zone && umin < -cfg->cap_u && -cfg->cap_u <= umax) {
            umin = -cfg->cap_u;
        }
        if ((int64_t)y > (int64_t)cfg->r_max - cfg->cap_zone && umax > cfg->cap_u && cfg->cap_u >= umin) {
            umax = cfg->cap_u;
        }
    }
    u = fx_limit(umin, umax, u_unsat, &fl);
    /* 7. conditional integration: undo step 4 if K_i e pushes further into the limit */
    if (u != u_unsat && cfg->antiwindup == AIA_AW_CONDITIONAL &&
        fx_sign64((int64_t)u_unsat - u) * fx_sign64(c->ki) * fx_sign64(e) > 0) {
        integ = c->integ;
        fl |= AIA_FLAG_INT_HELD;
        iterm = fx_mul_w16_q16(integ, ki16, &fl);
        u_unsat = fx_u_unsat(cfg, in_band, e, p, iterm, &fl);
        fl &= ~(unsigned int)(AIA_FLAG_SAT_HIGH | AIA_FLAG_SAT_LOW);
        u = fx_limit(umin, umax, u_unsat, &fl);
    }
    /* 8. adaptation: gains of the next sample */
    if (cfg->adapt != AIA_ADAPT_NONE) {
        aia_q32 g;
        aia_q16 yp, yi, ae = fx_abs16(e);
        int branch = cfg->reading == AIA_READING_BRANCH;
        if (cfg->adapt == AIA_ADAPT_FIXED) {
            eta = cfg->eta;
        } else {
            aia_q16 eta16 = fx_eta_of(e, cfg->k_n, cfg->e_max, c->clip_lim, &fl);
            if (eta16 == AIA_Q16_MAX) {
                fl |= AIA_FX_FLAG_SATURATED;
            }
            if (ae > cfg->e_max) {
                fl |= AIA_FLAG_ETA_CLIPPED;
            }
            eta = (aia_q32)eta16 * 65536;
        }
        if (cfg->adapt_deadzone > 0 && ae <= cfg->adapt_deadzone) {
            g = 0;
            fl |= AIA_FLAG_DEADZONE;
        } else {
            g = fx_mul_w16(eta, e, &fl);
        }
        if (in_band) {
            g = 0; /* no gradient step in the error dead-band */
        }
        yp = branch ? p : e;
        yi = branch ? iterm : fx_q32_to_q16(integ, &fl);
        c->kp = fx_adapt(c->kp, cfg->kp, fx_mul_w16(g, yp, &fl), cfg->dt, cfg->leakage,
                         cfg->kp_min, cfg->kp_max, &fl);
        c->ki = fx_adapt(c->ki, cfg->ki, fx_mul_w16(g, yi, &fl), cfg->dt, cfg->leakage,
                         cfg->ki_min, cfg->ki_max, &fl);
    }
    /* 9. store */
    c->integ = integ;
    c->e = e;
    c->p_term = p;
    c->i_term = iterm;
    c->u_unsat = u_unsat;
    c->u = u;
    c->eta = eta;
    c->flags = fl;
    c->n_steps++;
    c->r_f = rf;
    c->in_band = in_band;
    c->hold_n = hold_n;
    *u_out = u;
    return AIA_OK;
}
