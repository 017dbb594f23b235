/*
 * probe_main.c - smallest program that uses one controller type, linked with
 * --gc-sections so its size is what that controller costs in flash and RAM.
 * Build with one of -DPROBE_BASELINE, -DPROBE_PI, -DPROBE_PID, -DPROBE_AIA_PI,
 * -DPROBE_AIA_PID, -DPROBE_NLAIA_PI, -DPROBE_NLAIA_PID, -DPROBE_ALL_SAFEGUARDS,
 * -DPROBE_FIXED_PI, -DPROBE_FIXED_NLAIA_PI (embedded/tools/emb.py size).
 * The baseline (start-up, semihosting exit, the volatile I/O) is subtracted
 * in the report.  The program is linked, never run.
 */
#include "fw.h"
#include "aiactl/aia_controller.h"
#include "aiactl/aia_fixed.h"

static volatile float in_r, in_y, out_u;
static volatile int32_t in_rq, in_yq, out_uq;

#if defined(PROBE_BASELINE)

int main(void)
{
    for (;;) {
        out_u = in_r;
        out_u = in_y;
        out_uq = in_rq;
        out_uq = in_yq;
    }
}

#elif defined(PROBE_FIXED_PI) || defined(PROBE_FIXED_NLAIA_PI)

static aia_fx_ctrl ctl;
static const aia_fx_config cfg = {
    AIA_UQ32(0.01), AIA_Q32(27.0), AIA_Q32(3.5),
#if defined(PROBE_FIXED_PI)
    AIA_ADAPT_NONE,
#else
    AIA_ADAPT_NONLINEAR,
#endif
    AIA_READING_BRANCH, 0, AIA_Q16(0.05), AIA_Q16(10.0), AIA_CLIP_EMAX,
    AIA_Q16(-100.0), AIA_Q16(100.0), AIA_AW_CONDITIONAL,
    AIA_Q32_MIN, AIA_Q32_MAX, AIA_Q32_MIN, AIA_Q32_MAX, 0, 0, 0,
    0, 0, 0, 0, /* positioning features off */
    0, 0, 0, 0, 0, 0, /* whole-stroke features off */
    0, 0 /* Coulomb feed-forward and position schedule off */
};

int main(void)
{
    if (aia_fx_init(&ctl, &cfg) != AIA_OK) {
        return 1;
    }
    for (;;) {
        aia_q16 u;
        aia_fx_step(&ctl, in_rq, in_yq, &u);
        out_uq = u;
    }
}

#else

static aia_ctrl ctl;

int main(void)
{
    aia_ctrl_config c;
    aia_ctrl_config_default(&c);
    c.dt = 0.01f;
    c.kp = 27.0f;
    c.ki = 3.5f;
#if defined(PROBE_PID) || defined(PROBE_AIA_PID) || defined(PROBE_NLAIA_PID) || defined(PROBE_ALL_SAFEGUARDS)
    c.deriv = AIA_DERIV_MEASUREMENT;
    c.kd = 0.8f;
    c.d_filter_tau = 0.02f;
#endif
#if defined(PROBE_AIA_PI) || defined(PROBE_AIA_PID) || defined(PROBE_ALL_SAFEGUARDS)
    c.adapt = AIA_ADAPT_FIXED;
    c.reading = AIA_READING_BRANCH;
    c.eta = 0.01f;
#endif
#if defined(PROBE_NLAIA_PI) || defined(PROBE_NLAIA_PID)
    c.adapt = AIA_ADAPT_NONLINEAR;
    c.reading = AIA_READING_BRANCH;
    c.k_n = 0.05f;
    c.e_max = 10.0f;
#endif
#if defined(PROBE_ALL_SAFEGUARDS)
    c.u_min = -100.0f;
    c.u_max = 100.0f;
    c.slew_rate = 5000.0f;
    c.i_term_max = 50.0f;
    c.kp_min = 10.0f;
    c.kp_max = 100.0f;
    c.leakage = 0.1f;
    c.adapt_deadzone = 0.05f;
    c.fault_policy = AIA_FAULT_SAFE;
#endif
    if (aia_ctrl_init(&ctl, &c) != AIA_OK) {
        return 1;
    }
    for (;;) {
        aia_real u;
        aia_ctrl_step(&ctl, in_r, in_y, &u);
        out_u = u;
    }
}

#endif
