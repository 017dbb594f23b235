/*
 * aia_params: controller parameters exported by `aiactl export` (aiactl 0.1.0).
 * Do not edit; regenerate from the source configuration below.
 *
 * Controller: PID, PID structure; sample period dt = 0.001 s.
 * Bounds: u in [-100, 100]
 * Validated by the C core (aia_ctrl_config_validate) in the double and the
 * float build.  Every field of aia_ctrl_config is given, in struct order, as
 * an exact hexadecimal literal cast to aia_real (rounded to nearest in a
 * float build, exactly as the Python side rounds it).
 *
 * Source: controller.toml
 * SHA-256 of the source text: 592658d86239f68be501cc86625ec57968172bc437a0c4daacdbedc0afe01ec5
 * ---- source configuration ----
 *   # The controller this study recommends for the default physics plant (docs/real-actuator.md, section 10).
 *   # Copied from experiments/stroke-tuned/stroke_pid.toml by tools/stroke_study.py --recommend.
 *   # Run: aiactl simulate --config experiments/recommended/controller.toml
 *   # whole-stroke PID tuned by robust PSO on the physics plant (aiactl.tune.physics).
 *   # Cost: cvar (alpha 0.25) of stroke over 24 scenarios (seed 11), 16 particles x 20 iterations, PSO seed 1.
 *   [simulation]
 *   dt = 0.001
 *   t_end = 10.0
 *
 *   [plant]
 *   type = "pneumatic"
 *   preset = "default"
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
 *   type = "pid"
 *   kp = 14.98686117731366
 *   ki = 1.6532410248195364
 *   u_min = -100.0
 *   u_max = 100.0
 *   antiwindup = "conditional"
 *   aw_tt = 0.0
 *   slew_rate = inf
 *   i_term_max = inf
 *   fault_policy = "hold"
 *   u_safe = 0.0
 *   u_initial = 0.0
 *   r_rate = 230.05113467350418
 *   band = 1.0
 *   band_exit = 0.9127251450991198
 *   u_dz = 0.579590847406674
 *   r_min = 2.0
 *   r_max = 198.0
 *   cap_zone = 26.879726787402337
 *   cap_u = 60.70485787444
 *   band_retry = 0.3273815659559587
 *   kd = 1.8696147711803555
 *   derivative = "measurement"
 *   d_filter_tau = 0.0012602095003995503
 *   d_filter_n = 0.0
 *
 *   [tune]
 *   family = "stroke_pid"
 *   seed = 1
 *   particles = 16
 *   iterations = 20
 *   t_end = 8.0
 *   best_cost = 3.005400860267239
 *   start_cost = 7.781907211173947
 *   kept_start = false
 *
 *   [tune.params]
 *   kp = [0.0, 200.0, "lin"]
 *   ki = [0.0, 20.0, "lin"]
 *   kd = [0.0, 5.0, "lin"]
 *   d_filter_tau = [0.0005, 0.02, "log"]
 *   u_dz = [0.0, 30.0, "lin"]
 *   band = [0.005, 1.0, "log"]
 *   band_exit = [0.01, 20.0, "log"]
 *   r_rate = [20.0, 2000.0, "log"]
 *   cap_zone = [0.0, 40.0, "lin"]
 *   cap_u = [20.0, 100.0, "lin"]
 *   band_retry = [0.0, 1.0, "lin"]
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
#define AIA_PARAMS_SHA256 "592658d86239f68be501cc86625ec57968172bc437a0c4daacdbedc0afe01ec5"

static const aia_ctrl_config aia_params = {
    .dt = (aia_real)0x1.0624dd2f1a9fcp-10, /* 0.001 */
    .kp = (aia_real)0x1.df945de44822ap+3, /* 14.98686117731366 */
    .ki = (aia_real)0x1.a73acdc601641p+0, /* 1.6532410248195364 */
    .kd = (aia_real)0x1.de9f12da5691p+0, /* 1.8696147711803555 */
    .deriv = AIA_DERIV_MEASUREMENT,
    .d_filter_tau = (aia_real)0x1.4a5b3a5c7e0b2p-10, /* 0.0012602095003995503 */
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
    .r_rate = (aia_real)0x1.cc1a2e52ecc8cp+7, /* 230.05113467350418 */
    .band = (aia_real)0x1p+0, /* 1.0 */
    .band_exit = (aia_real)0x1.d350b5d0e009cp-1, /* 0.9127251450991198 */
    .u_dz = (aia_real)0x1.28c021ad585dep-1, /* 0.579590847406674 */
    .r_min = (aia_real)0x1p+1, /* 2.0 */
    .r_max = (aia_real)0x1.8cp+7, /* 198.0 */
    .cap_zone = (aia_real)0x1.ae135c6554ee5p+4, /* 26.879726787402337 */
    .cap_u = (aia_real)0x1.e5a38c8678621p+5, /* 60.70485787444 */
    .band_retry = (aia_real)0x1.4f3d1cfc605e4p-2, /* 0.3273815659559587 */
    .cap_band = (aia_real)0x0p+0, /* 0.0 */
    .kp_far = (aia_real)0x1p+0, /* 1.0 */
    .kd_far = (aia_real)0x1p+0, /* 1.0 */
    .u_ff = (aia_real)0x0p+0, /* 0.0 */
};

/** aia_ctrl_init(c, &aia_params). */
static inline aia_status aia_params_init(aia_ctrl *c)
{
    return aia_ctrl_init(c, &aia_params);
}

#endif /* AIACTL_EXPORT_AIACTL_PARAMS_H */
