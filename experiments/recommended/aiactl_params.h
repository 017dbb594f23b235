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
 * SHA-256 of the source text: 8835ce54d501519898c8a4a9b2e97a61b9cd921daddf20fb58b9251e1055c4f5
 * ---- source configuration ----
 *   # The controller this study recommends for the default physics plant (docs/real-actuator.md).
 *   # Copied from experiments/physics-tuned/positioning.toml by tools/real_actuator_study.py --recommend.
 *   # Run: aiactl simulate --config experiments/recommended/controller.toml
 *   # positioning PID tuned by robust PSO on the physics plant (aiactl.tune.physics).
 *   # Cost: cvar (alpha 0.25) of composite over 16 scenarios (seed 1), 16 particles x 20 iterations, PSO seed 1.
 *   # Re-tune: python tools/real_actuator_study.py --tune
 *   [simulation]
 *   dt = 0.001
 *   t_end = 10.0
 *
 *   [plant]
 *   kind = "pneumatic"
 *   preset = "default"
 *
 *   [reference]
 *   kind = "step"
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
 *   kp = 135.46697090007342
 *   ki = 11.252035511987861
 *   u_min = -100.0
 *   u_max = 100.0
 *   antiwindup = "conditional"
 *   aw_tt = 0.0
 *   slew_rate = inf
 *   i_term_max = inf
 *   fault_policy = "hold"
 *   u_safe = 0.0
 *   u_initial = 0.0
 *   r_rate = 112.44759520048238
 *   band = 0.3535235889055468
 *   band_exit = 6.503653707103636
 *   u_dz = 2.097562790199366
 *   kd = 1.8585298199554923
 *   derivative = "measurement"
 *   d_filter_tau = 0.0012851979763089415
 *   d_filter_n = 0.0
 *
 *   [tune]
 *   family = "positioning"
 *   seed = 1
 *   particles = 16
 *   iterations = 20
 *   t_end = 6.0
 *   best_cost = 0.35437492108261465
 *   start_cost = 2.831437196283476
 *
 *   [tune.robust]
 *   metric = "composite"
 *   aggregate = "cvar"
 *   alpha = 0.25
 *   max_overshoot = 1.0
 *   max_settle_ratio = 1.2
 *   penalty_weight = 0.2
 *   t_unsettled = 10.0
 *   ratio_unsettled = 10.0
 *   worst_cost = 1000.0
 *
 *   [tune.scenarios]
 *   n = 16
 *   seed = 1
 *   step_min = 10.0
 *   step_max = 150.0
 *   directions = "both"
 *   margin = 5.0
 *   mass = 0.3
 *   supply = 0.1
 *   friction = 0.3
 *   quantum = 0.01
 *   noise_std = 0.005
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
#define AIA_PARAMS_SHA256 "8835ce54d501519898c8a4a9b2e97a61b9cd921daddf20fb58b9251e1055c4f5"

static const aia_ctrl_config aia_params = {
    .dt = (aia_real)0x1.0624dd2f1a9fcp-10, /* 0.001 */
    .kp = (aia_real)0x1.0eef16cf4fff8p+7, /* 135.46697090007342 */
    .ki = (aia_real)0x1.6810acc72d643p+3, /* 11.252035511987861 */
    .kd = (aia_real)0x1.dbc89c3b597fep+0, /* 1.8585298199554923 */
    .deriv = AIA_DERIV_MEASUREMENT,
    .d_filter_tau = (aia_real)0x1.50e82d1bc890fp-10, /* 0.0012851979763089415 */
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
    .r_rate = (aia_real)0x1.c1ca56656fac7p+6, /* 112.44759520048238 */
    .band = (aia_real)0x1.6a021672db014p-2, /* 0.3535235889055468 */
    .band_exit = (aia_real)0x1.a03bdcc2213bep+2, /* 6.503653707103636 */
    .u_dz = (aia_real)0x1.0c7cf0009b3c9p+1, /* 2.097562790199366 */
    .r_min = -INFINITY, /* -inf */
    .r_max = INFINITY, /* inf */
    .cap_zone = (aia_real)0x0p+0, /* 0.0 */
    .cap_u = (aia_real)0x0p+0, /* 0.0 */
    .band_retry = (aia_real)0x0p+0, /* 0.0 */
};

/** aia_ctrl_init(c, &aia_params). */
static inline aia_status aia_params_init(aia_ctrl *c)
{
    return aia_ctrl_init(c, &aia_params);
}

#endif /* AIACTL_EXPORT_AIACTL_PARAMS_H */
