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
 * Source: controller.toml
 * SHA-256 of the source text: 25a5fa460299f8f8e293ed1396e15ff71998128713811a6e0d46d97a69b03d1f
 * ---- source configuration ----
 *   # The controller this study recommends for the default physics plant (docs/real-actuator.md, section 10).
 *   # Copied from experiments/stroke-tuned/land.toml by tools/stroke_study.py --recommend.
 *   # Run: aiactl simulate --config experiments/recommended/controller.toml
 *   # landing law tuned by robust PSO on the physics plant (aiactl.tune.physics).
 *   # Cost: cvar (alpha 0.25) of stroke over 24 scenarios (seed 11), 16 particles x 20 iterations, PSO seed 1.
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
 *   kp = 1.0
 *   ki = 0.0
 *   u_min = -100.0
 *   u_max = 100.0
 *   antiwindup = "conditional"
 *   aw_tt = 0.0
 *   slew_rate = inf
 *   i_term_max = inf
 *   fault_policy = "hold"
 *   u_safe = 0.0
 *   u_initial = 0.0
 *   r_rate = inf
 *   band = 0.0
 *   band_exit = 2.8176096706107563
 *   u_dz = 0.0
 *   r_min = 2.0
 *   r_max = 198.0
 *   cap_zone = 0.0
 *   cap_u = 0.0
 *   band_retry = 0.0
 *   cap_band = 0.0
 *   kp_far = 1.0
 *   u_ff = 0.0
 *   land_zone = 19.983877835477088
 *   land_u_pos = 87.47643692797402
 *   land_u_neg = 72.05483152953435
 *   land_tau_pos = 0.008680236035469933
 *   land_tau_neg = 0.003677521852934557
 *   land_taux_pos = 7.15e-05
 *   land_taux_neg = 0.000115
 *   land_pulse_pos = 0.0062
 *   land_pulse_neg = 0.0095
 *   land_pwm = 0.01
 *   land_tau_v = 0.004
 *   land_back = 12.899665029558541
 *   land_retry = 0.33064189165584734
 *   land_stay = 1.5
 *   land_still = 3.0
 *   land_wait = 0.05
 *
 *   [tune]
 *   family = "land"
 *   seed = 1
 *   particles = 16
 *   iterations = 20
 *   t_end = 8.0
 *   best_cost = 1.6976582513869325
 *   start_cost = 7.276423059293324
 *   kept_start = false
 *
 *   [tune.params]
 *   land_zone = [4.0, 20.0, "lin"]
 *   land_u_pos = [55.0, 95.0, "lin"]
 *   land_u_neg = [50.0, 90.0, "lin"]
 *   land_back = [8.0, 40.0, "lin"]
 *   land_retry = [0.0, 25.0, "lin"]
 *   band_exit = [0.2, 3.0, "lin"]
 *   land_tau_pos = [0.004, 0.012, "lin"]
 *   land_tau_neg = [0.003, 0.01, "lin"]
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
#ifndef AIACTL_EXPORT_AIACTL_PARAMS_H
#define AIACTL_EXPORT_AIACTL_PARAMS_H

#include <math.h>
#include <stdint.h>

#include "aiactl/aia_controller.h"

/** Sample period the parameters were validated for, s. */
#define AIA_PARAMS_DT ((aia_real)0x1.0624dd2f1a9fcp-10) /* 0.001 s */
/** Sample rate, Hz (rounded). */
#define AIA_PARAMS_RATE_HZ 1000u
/** SHA-256 of the source configuration text. */
#define AIA_PARAMS_SHA256 "25a5fa460299f8f8e293ed1396e15ff71998128713811a6e0d46d97a69b03d1f"

static const aia_ctrl_config aia_params = {
    .dt = (aia_real)0x1.0624dd2f1a9fcp-10, /* 0.001 */
    .kp = (aia_real)0x1p+0, /* 1.0 */
    .ki = (aia_real)0x0p+0, /* 0.0 */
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
    .r_rate = INFINITY, /* inf */
    .band = (aia_real)0x0p+0, /* 0.0 */
    .band_exit = (aia_real)0x1.68a76f061550ep+1, /* 2.8176096706107563 */
    .u_dz = (aia_real)0x0p+0, /* 0.0 */
    .r_min = (aia_real)0x1p+1, /* 2.0 */
    .r_max = (aia_real)0x1.8cp+7, /* 198.0 */
    .cap_zone = (aia_real)0x0p+0, /* 0.0 */
    .cap_u = (aia_real)0x0p+0, /* 0.0 */
    .band_retry = (aia_real)0x0p+0, /* 0.0 */
    .cap_band = (aia_real)0x0p+0, /* 0.0 */
    .kp_far = (aia_real)0x1p+0, /* 1.0 */
    .kd_far = (aia_real)0x1p+0, /* 1.0 */
    .u_ff = (aia_real)0x0p+0, /* 0.0 */
    .land_zone = (aia_real)0x1.3fbdf6af6a224p+4, /* 19.983877835477088 */
    .land_u_pos = (aia_real)0x1.5de7df1501054p+6, /* 87.47643692797402 */
    .land_u_neg = (aia_real)0x1.203825c1a88f1p+6, /* 72.05483152953435 */
    .land_tau_pos = (aia_real)0x1.1c6f18f26b72cp-7, /* 0.008680236035469933 */
    .land_tau_neg = (aia_real)0x1.e205282d675dbp-9, /* 0.003677521852934557 */
    .land_taux_pos = (aia_real)0x1.2be48a58b3f64p-14, /* 7.15e-05 */
    .land_taux_neg = (aia_real)0x1.e2584f4c6e6dap-14, /* 0.000115 */
    .land_pulse_pos = (aia_real)0x1.9652bd3c36113p-8, /* 0.0062 */
    .land_pulse_neg = (aia_real)0x1.374bc6a7ef9dbp-7, /* 0.0095 */
    .land_pwm = (aia_real)0x1.47ae147ae147bp-7, /* 0.01 */
    .land_tau_v = (aia_real)0x1.0624dd2f1a9fcp-8, /* 0.004 */
    .land_back = (aia_real)0x1.9cca0e50e9e1cp+3, /* 12.899665029558541 */
    .land_retry = (aia_real)0x1.5293c9bd65d38p-2, /* 0.33064189165584734 */
    .land_stay = (aia_real)0x1.8p+0, /* 1.5 */
    .land_still = (aia_real)0x1.8p+1, /* 3.0 */
    .land_wait = (aia_real)0x1.999999999999ap-5, /* 0.05 */
};

/** aia_ctrl_init(c, &aia_params). */
static inline aia_status aia_params_init(aia_ctrl *c)
{
    return aia_ctrl_init(c, &aia_params);
}

#endif /* AIACTL_EXPORT_AIACTL_PARAMS_H */
