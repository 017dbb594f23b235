/*
 * aia_params: controller parameters exported by `aiactl export` (aiactl 0.1.0).
 * Do not edit; regenerate from the source configuration below.
 *
 * Controller: nonlinear AIA, PI structure; sample period dt = 0.01 s.
 * Bounds: u in [-100, 100], kp in [0, 150], ki in [0, 10]
 * Validated by the C core (aia_ctrl_config_validate) in the double and the
 * float build.  Every field of aia_ctrl_config is given, in struct order, as
 * an exact hexadecimal literal cast to aia_real (rounded to nearest in a
 * float build, exactly as the Python side rounds it).
 *
 * Source: ipa_controller.toml
 * SHA-256 of the source text: a5c4221b7ea60870afc2cb11d5fc73683f8a3bb1f1677a29e396122c79670b6e
 * ---- source configuration ----
 *   # The IPA's position controller for the example firmware: the paper's
 *   # nonlinear AIA PI (Eq. 19-20) at 100 Hz, with the valve's limits
 *   # (|u| <= 100 % duty), conditional anti-windup and bounds on the adaptive
 *   # gains (without them K_p grows without limit while the valve saturates).
 *   # Export:  aiactl export --config ipa_controller.toml --out aiactl_params.h --fixed
 *
 *   [simulation]
 *   dt = 0.01
 *
 *   [controller]
 *   type = "nonlinear_aia"
 *   kp = 27.0
 *   ki = 3.5
 *   k_n = 0.05
 *   e_max = 10.0
 *   clip = "emax"
 *   reading = "branch"
 *   u_min = -100.0
 *   u_max = 100.0
 *   antiwindup = "conditional"
 *   kp_min = 0.0
 *   kp_max = 150.0
 *   ki_min = 0.0
 *   ki_max = 10.0
 * ------------------------------
 */
#ifndef AIACTL_EXPORT_AIACTL_PARAMS_H
#define AIACTL_EXPORT_AIACTL_PARAMS_H

#include <math.h>
#include <stdint.h>

#include "aiactl/aia_controller.h"

/** Sample period the parameters were validated for, s. */
#define AIA_PARAMS_DT ((aia_real)0x1.47ae147ae147bp-7) /* 0.01 s */
/** Sample rate, Hz (rounded). */
#define AIA_PARAMS_RATE_HZ 100u
/** SHA-256 of the source configuration text. */
#define AIA_PARAMS_SHA256 "a5c4221b7ea60870afc2cb11d5fc73683f8a3bb1f1677a29e396122c79670b6e"

static const aia_ctrl_config aia_params = {
    .dt = (aia_real)0x1.47ae147ae147bp-7, /* 0.01 */
    .kp = (aia_real)0x1.bp+4, /* 27.0 */
    .ki = (aia_real)0x1.cp+1, /* 3.5 */
    .kd = (aia_real)0x0p+0, /* 0.0 */
    .deriv = AIA_DERIV_NONE,
    .d_filter_tau = (aia_real)0x0p+0, /* 0.0 */
    .d_filter_n = (aia_real)0x0p+0, /* 0.0 */
    .adapt = AIA_ADAPT_NONLINEAR,
    .reading = AIA_READING_BRANCH,
    .eta = (aia_real)0x0p+0, /* 0.0 */
    .k_n = (aia_real)0x1.999999999999ap-5, /* 0.05 */
    .e_max = (aia_real)0x1.4p+3, /* 10.0 */
    .clip_rule = AIA_CLIP_EMAX,
    .u_min = (aia_real)-0x1.9p+6, /* -100.0 */
    .u_max = (aia_real)0x1.9p+6, /* 100.0 */
    .antiwindup = AIA_AW_CONDITIONAL,
    .aw_tt = (aia_real)0x0p+0, /* 0.0 */
    .slew_rate = INFINITY, /* inf */
    .i_term_max = INFINITY, /* inf */
    .kp_min = (aia_real)0x0p+0, /* 0.0 */
    .kp_max = (aia_real)0x1.2cp+7, /* 150.0 */
    .ki_min = (aia_real)0x0p+0, /* 0.0 */
    .ki_max = (aia_real)0x1.4p+3, /* 10.0 */
    .kd_min = -INFINITY, /* -inf */
    .kd_max = INFINITY, /* inf */
    .leakage = (aia_real)0x0p+0, /* 0.0 */
    .adapt_deadzone = (aia_real)0x0p+0, /* 0.0 */
    .fault_policy = AIA_FAULT_HOLD,
    .u_safe = (aia_real)0x0p+0, /* 0.0 */
    .u_initial = (aia_real)0x0p+0, /* 0.0 */
    .r_rate = INFINITY, /* inf */
    .band = (aia_real)0x0p+0, /* 0.0 */
    .band_exit = (aia_real)0x0p+0, /* 0.0 */
    .u_dz = (aia_real)0x0p+0, /* 0.0 */
    .r_min = -INFINITY, /* -inf */
    .r_max = INFINITY, /* inf */
    .cap_zone = (aia_real)0x0p+0, /* 0.0 */
    .cap_u = (aia_real)0x0p+0, /* 0.0 */
    .band_retry = (aia_real)0x0p+0, /* 0.0 */
    .cap_band = (aia_real)0x0p+0, /* 0.0 */
    .kp_far = (aia_real)0x1p+0, /* 1.0 */
    .kd_far = (aia_real)0x1p+0, /* 1.0 */
    .u_ff = (aia_real)0x0p+0, /* 0.0 */
    .land_zone = (aia_real)0x0p+0, /* 0.0 */
    .land_u_pos = (aia_real)0x1.18p+6, /* 70.0 */
    .land_u_neg = (aia_real)0x1.fp+5, /* 62.0 */
    .land_tau_pos = (aia_real)0x1.f0c34c1a8ac5cp-8, /* 0.00758 */
    .land_tau_neg = (aia_real)0x1.67caea747d806p-8, /* 0.00549 */
    .land_taux_pos = (aia_real)0x1.2be48a58b3f64p-14, /* 7.15e-05 */
    .land_taux_neg = (aia_real)0x1.e2584f4c6e6dap-14, /* 0.000115 */
    .land_pulse_pos = (aia_real)0x1.9652bd3c36113p-8, /* 0.0062 */
    .land_pulse_neg = (aia_real)0x1.374bc6a7ef9dbp-7, /* 0.0095 */
    .land_pwm = (aia_real)0x1.47ae147ae147bp-7, /* 0.01 */
    .land_tau_v = (aia_real)0x1.0624dd2f1a9fcp-8, /* 0.004 */
    .land_back = (aia_real)0x0p+0, /* 0.0 */
    .land_retry = (aia_real)0x0p+0, /* 0.0 */
    .land_stay = (aia_real)0x0p+0, /* 0.0 */
    .land_still = (aia_real)0x1.8p+1, /* 3.0 */
    .land_wait = (aia_real)0x1.999999999999ap-5, /* 0.05 */
};

/** aia_ctrl_init(c, &aia_params). */
static inline aia_status aia_params_init(aia_ctrl *c)
{
    return aia_ctrl_init(c, &aia_params);
}

#ifdef AIACTL_AIA_FIXED_H
/* The same controller for aia_fixed.h (integer-only step), as
 * aia_fx_config_from_real(&aia_params) gives it from the double values.
 * Include aiactl/aia_fixed.h before this header to get it. */
static const aia_fx_config aia_params_fx = {
    .dt = 42949673u, /* Q0.32 of 0.01 s */
    .kp = INT64_C(115964116992), /* Q32.32 of 27.0 */
    .ki = INT64_C(15032385536), /* Q32.32 of 3.5 */
    .adapt = AIA_ADAPT_NONLINEAR,
    .reading = AIA_READING_BRANCH,
    .eta = INT64_C(0), /* Q32.32 of 0.0 */
    .k_n = 3277, /* Q16.16 of 0.05 */
    .e_max = 655360, /* Q16.16 of 10.0 */
    .clip_rule = AIA_CLIP_EMAX,
    .u_min = -6553600, /* Q16.16 of -100.0 */
    .u_max = 6553600, /* Q16.16 of 100.0 */
    .antiwindup = AIA_AW_CONDITIONAL,
    .kp_min = INT64_C(0), /* Q32.32 of 0.0 */
    .kp_max = INT64_C(644245094400), /* Q32.32 of 150.0 */
    .ki_min = INT64_C(0), /* Q32.32 of 0.0 */
    .ki_max = INT64_C(42949672960), /* Q32.32 of 10.0 */
    .leakage = 0, /* Q16.16 of 0.0 */
    .adapt_deadzone = 0, /* Q16.16 of 0.0 */
    .u_initial = 0, /* Q16.16 of 0.0 */
    .r_rate = 0, /* inf: none (0 = off in fixed point) */
    .band = 0, /* Q16.16 of 0.0 */
    .band_exit = 0, /* Q16.16 of 0.0 */
    .u_dz = 0, /* Q16.16 of 0.0 */
    .r_min = AIA_Q16_MIN, /* Q16.16 of -inf */
    .r_max = AIA_Q16_MAX, /* Q16.16 of inf */
    .cap_zone = 0, /* Q16.16 of 0.0 */
    .cap_u = 0, /* Q16.16 of 0.0 */
    .band_retry_n = 0u, /* floor(0.0 s / dt) samples */
    .cap_band = 0, /* Q16.16 of 0.0 */
    .u_ff = 0, /* Q16.16 of 0.0 */
    .kp_slope = INT64_C(0), /* Q32.32 of (kp_far - 1) / (r_max - r_min) = 0.0 */
};

/** aia_fx_init(c, &aia_params_fx). */
static inline aia_status aia_params_fx_init(aia_fx_ctrl *c)
{
    return aia_fx_init(c, &aia_params_fx);
}
#endif /* AIACTL_AIA_FIXED_H */

#endif /* AIACTL_EXPORT_AIACTL_PARAMS_H */
