/*
 * aia_params: controller parameters exported by `aiactl export` (aiactl 0.1.0).
 * Do not edit; regenerate from the source configuration below.
 *
 * Controller: PI, PI structure; sample period dt = 0.001 s.
 * Bounds: u in [-100, 100]
 * Validated by the C core (aia_ctrl_config_validate) in the double and the
 * float build.  Every field of aia_ctrl_config is given, in struct order, as
 * an exact hexadecimal literal cast to aia_real (rounded to nearest in a
 * float build, exactly as the Python side rounds it).
 *
 * Source: controller_fixed.toml
 * SHA-256 of the source text: 67fe71e9e5dee9942bb485b54f5f29d8f5dda6b7b70e57b2d9c85f2e8996b519
 * ---- source configuration ----
 *   # The fixed-point variant of the recommendation (an FPU-less target: aiactl export --fixed).
 *   # Copied from experiments/stroke-tuned/sched_pi.toml by tools/stroke_study.py --recommend.
 *   # Run: aiactl simulate --config experiments/recommended/controller_fixed.toml
 *   # scheduled whole-stroke PI tuned by robust PSO on the physics plant (aiactl.tune.physics).
 *   # Cost: cvar (alpha 0.25) of stroke over 24 scenarios (seed 11), 16 particles x 20 iterations, PSO seed 1.
 *   # u_ff = 20 (Coulomb feed-forward) set by hand after the tuning, on the design set (seed 13): docs/real-actuator.md, section 10.
 *   [simulation]
 *   dt = 0.001
 *   t_end = 10.0
 *
 *   [plant]
 *   type = "pneumatic"
 *   name = "pneumatic"
 *
 *   [plant.params]
 *   p_supply = 701325.0
 *   p_chamber1 = 701325.0
 *   p_atm = 101325.0
 *   t_supply = 293.15
 *   n_poly = 1.2
 *   bore = 0.02
 *   rod = 0.008
 *   stroke = 0.2
 *   v_dead2 = 2e-06
 *   mass = 0.5
 *   f_load = 0.0
 *   k_load = 0.0
 *   f_step = 0.0
 *   t_step = 0.0
 *   f_static = 8.0
 *   f_coulomb = 5.0
 *   c_viscous = 15.0
 *   v_stribeck = 0.01
 *   v_stick = 0.0005
 *   c_in = 3e-10
 *   b_in = 0.4
 *   c_out = 3e-10
 *   b_out = 0.4
 *   c_leak = 2e-13
 *   r_lam = 0.995
 *   t_pwm = 0.01
 *   t_open = 0.002
 *   t_close = 0.0015
 *   dt_int = 0.0001
 *   x_init = 0.0
 *   p2_init = 0.0
 *   rk_tol = 1e-06
 *
 *   [reference]
 *   type = "step"
 *   initial = 20.0
 *   final = 120.0
 *   t_step = 0.0
 *
 *   [sensor]
 *   quantum = 0.01
 *   noise_std = 0.005
 *   seed = 1
 *
 *   [controller]
 *   type = "pi"
 *   kp = 24.113314256014025
 *   ki = 16.739303506977212
 *   u_min = -100.0
 *   u_max = 100.0
 *   antiwindup = "conditional"
 *   aw_tt = 0.0
 *   slew_rate = inf
 *   i_term_max = inf
 *   fault_policy = "hold"
 *   u_safe = 0.0
 *   u_initial = 0.0
 *   r_rate = 922.4989683607159
 *   band = 1.0
 *   band_exit = 0.018510764675492793
 *   u_dz = 13.478525979568039
 *   r_min = 2.0
 *   r_max = 198.0
 *   cap_zone = 25.218855267102654
 *   cap_u = 87.97268227298981
 *   band_retry = 0.6619271523128695
 *   cap_band = 1.6391621710465558
 *   u_ff = 20.0
 *   kp_far = 0.26017752284414397
 *
 *   [tune]
 *   family = "sched_pi"
 *   seed = 1
 *   particles = 16
 *   iterations = 20
 *   t_end = 8.0
 *   best_cost = 5.968187161640052
 *   start_cost = 7.340464285761438
 *   kept_start = false
 *
 *   [tune.params]
 *   kp = [0.0, 200.0, "lin"]
 *   ki = [0.0, 20.0, "lin"]
 *   u_dz = [0.0, 30.0, "lin"]
 *   band = [0.005, 1.0, "log"]
 *   band_exit = [0.01, 20.0, "log"]
 *   r_rate = [20.0, 2000.0, "log"]
 *   cap_zone = [0.0, 40.0, "lin"]
 *   cap_u = [20.0, 100.0, "lin"]
 *   band_retry = [0.0, 1.0, "lin"]
 *   kp_far = [0.25, 4.0, "log"]
 *   cap_band = [0.0, 3.0, "lin"]
 *
 *   [tune.robust]
 *   metric = "stroke"
 *   aggregate = "cvar"
 *   alpha = 0.25
 *   max_settle_ratio = 1.3
 *   penalty_weight = 0.2
 *   t_unsettled = 10.0
 *   ratio_unsettled = 10.0
 *   worst_cost = 1000.0
 *   stop_cost = 5.0
 *
 *   [tune.scenarios]
 *   n = 24
 *   seed = 11
 *   step_min = 10.0
 *   step_max = 150.0
 *   directions = "both"
 *   margin = 5.0
 *   mass = 0.3
 *   supply = 0.1
 *   friction = 0.3
 *   quantum = 0.01
 *   noise_std = 0.005
 *   small_fraction = 0.35
 *   small_min = 0.1
 *   small_max = 10.0
 *   cap_fraction = 0.35
 *   cap_min = 2.0
 *   cap_max = 10.0
 *   load_fraction = 0.3
 *   load_min = 5.0
 *   load_max = 20.0
 *   load_time = 6.0
 * ------------------------------
 */
#ifndef AIACTL_EXPORT_AIACTL_PARAMS_FIXED_H
#define AIACTL_EXPORT_AIACTL_PARAMS_FIXED_H

#include <math.h>
#include <stdint.h>

#include "aiactl/aia_controller.h"

/** Sample period the parameters were validated for, s. */
#define AIA_PARAMS_DT ((aia_real)0x1.0624dd2f1a9fcp-10) /* 0.001 s */
/** Sample rate, Hz (rounded). */
#define AIA_PARAMS_RATE_HZ 1000u
/** SHA-256 of the source configuration text. */
#define AIA_PARAMS_SHA256 "67fe71e9e5dee9942bb485b54f5f29d8f5dda6b7b70e57b2d9c85f2e8996b519"

static const aia_ctrl_config aia_params = {
    .dt = (aia_real)0x1.0624dd2f1a9fcp-10, /* 0.001 */
    .kp = (aia_real)0x1.81d0229bfc035p+4, /* 24.113314256014025 */
    .ki = (aia_real)0x1.0bd42fea04905p+4, /* 16.739303506977212 */
    .kd = (aia_real)0x0p+0, /* 0.0 */
    .deriv = AIA_DERIV_NONE,
    .d_filter_tau = (aia_real)0x0p+0, /* 0.0 */
    .d_filter_n = (aia_real)0x0p+0, /* 0.0 */
    .adapt = AIA_ADAPT_NONE,
    .reading = AIA_READING_SIGNAL,
    .eta = (aia_real)0x0p+0, /* 0.0 */
    .k_n = (aia_real)0x0p+0, /* 0.0 */
    .e_max = (aia_real)0x1p+0, /* 1.0 */
    .clip_rule = AIA_CLIP_EMAX,
    .u_min = (aia_real)-0x1.9p+6, /* -100.0 */
    .u_max = (aia_real)0x1.9p+6, /* 100.0 */
    .antiwindup = AIA_AW_CONDITIONAL,
    .aw_tt = (aia_real)0x0p+0, /* 0.0 */
    .slew_rate = INFINITY, /* inf */
    .i_term_max = INFINITY, /* inf */
    .kp_min = -INFINITY, /* -inf */
    .kp_max = INFINITY, /* inf */
    .ki_min = -INFINITY, /* -inf */
    .ki_max = INFINITY, /* inf */
    .kd_min = -INFINITY, /* -inf */
    .kd_max = INFINITY, /* inf */
    .leakage = (aia_real)0x0p+0, /* 0.0 */
    .adapt_deadzone = (aia_real)0x0p+0, /* 0.0 */
    .fault_policy = AIA_FAULT_HOLD,
    .u_safe = (aia_real)0x0p+0, /* 0.0 */
    .u_initial = (aia_real)0x0p+0, /* 0.0 */
    .r_rate = (aia_real)0x1.cd3fde31fb81cp+9, /* 922.4989683607159 */
    .band = (aia_real)0x1p+0, /* 1.0 */
    .band_exit = (aia_real)0x1.2f47c639eeb12p-6, /* 0.018510764675492793 */
    .u_dz = (aia_real)0x1.af5015b710febp+3, /* 13.478525979568039 */
    .r_min = (aia_real)0x1p+1, /* 2.0 */
    .r_max = (aia_real)0x1.8cp+7, /* 198.0 */
    .cap_zone = (aia_real)0x1.93806e616c364p+4, /* 25.218855267102654 */
    .cap_u = (aia_real)0x1.5fe406d25f8f9p+6, /* 87.97268227298981 */
    .band_retry = (aia_real)0x1.52e81d9f094f9p-1, /* 0.6619271523128695 */
    .cap_band = (aia_real)0x1.a3a021cd7c3dap+0, /* 1.6391621710465558 */
    .kp_far = (aia_real)0x1.0a6bf9ff145e6p-2, /* 0.26017752284414397 */
    .kd_far = (aia_real)0x1p+0, /* 1.0 */
    .u_ff = (aia_real)0x1.4p+4, /* 20.0 */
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
    .dt = 4294967u, /* Q0.32 of 0.001 s */
    .kp = INT64_C(103565896128), /* Q32.32 of 24.113314256014025 */
    .ki = INT64_C(71894761120), /* Q32.32 of 16.739303506977212 */
    .adapt = AIA_ADAPT_NONE,
    .reading = AIA_READING_SIGNAL,
    .eta = INT64_C(0), /* Q32.32 of 0.0 */
    .k_n = 0, /* Q16.16 of 0.0 */
    .e_max = 65536, /* Q16.16 of 1.0 */
    .clip_rule = AIA_CLIP_EMAX,
    .u_min = -6553600, /* Q16.16 of -100.0 */
    .u_max = 6553600, /* Q16.16 of 100.0 */
    .antiwindup = AIA_AW_CONDITIONAL,
    .kp_min = AIA_Q32_MIN, /* Q32.32 of -inf */
    .kp_max = AIA_Q32_MAX, /* Q32.32 of inf */
    .ki_min = AIA_Q32_MIN, /* Q32.32 of -inf */
    .ki_max = AIA_Q32_MAX, /* Q32.32 of inf */
    .leakage = 0, /* Q16.16 of 0.0 */
    .adapt_deadzone = 0, /* Q16.16 of 0.0 */
    .u_initial = 0, /* Q16.16 of 0.0 */
    .r_rate = INT64_C(3962102899703), /* Q32.32 of 922.4989683607159 */
    .band = 65536, /* Q16.16 of 1.0 */
    .band_exit = 1213, /* Q16.16 of 0.018510764675492793 */
    .u_dz = 883329, /* Q16.16 of 13.478525979568039 */
    .r_min = 131072, /* Q16.16 of 2.0 */
    .r_max = 12976128, /* Q16.16 of 198.0 */
    .cap_zone = 1652743, /* Q16.16 of 25.218855267102654 */
    .cap_u = 5765378, /* Q16.16 of 87.97268227298981 */
    .band_retry_n = 661u, /* floor(0.6619271523128695 s / dt) samples */
    .cap_band = 107424, /* Q16.16 of 1.6391621710465558 */
    .u_ff = 1310720, /* Q16.16 of 20.0 */
    .kp_slope = INT64_C(-16211803), /* Q32.32 of (kp_far - 1) / (r_max - r_min) = -0.0037746044752849798 */
};

/** aia_fx_init(c, &aia_params_fx). */
static inline aia_status aia_params_fx_init(aia_fx_ctrl *c)
{
    return aia_fx_init(c, &aia_params_fx);
}
#endif /* AIACTL_AIA_FIXED_H */

#endif /* AIACTL_EXPORT_AIACTL_PARAMS_FIXED_H */
