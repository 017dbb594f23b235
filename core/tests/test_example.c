/*
 * The example of docs/core.md, compiled and run as a test: a nonlinear AIA PI
 * with output limits, anti-windup and gain bounds, stepped in a loop as a
 * firmware would (here against a toy first-order plant), with the fault path.
 */
#include <math.h>
#include <stdio.h>

#include "aiactl/aia_controller.h"

int main(void)
{
    aia_ctrl_config cfg;
    aia_ctrl ctrl;
    aia_real y = 0, u = 0;
    const aia_real r = 1; /* reference, e.g. 1 mm */
    long k;

    aia_ctrl_config_default(&cfg);      /* PI, every safeguard off */
    cfg.dt = (aia_real)0.001;           /* 1 kHz */
    cfg.kp = (aia_real)0.5;
    cfg.ki = 2;
    cfg.adapt = AIA_ADAPT_NONLINEAR;    /* eta(e) = cosh(k_n ebar) */
    cfg.k_n = (aia_real)0.5;
    cfg.e_max = 2;
    cfg.u_min = -5;                     /* actuator range */
    cfg.u_max = 5;
    cfg.antiwindup = AIA_AW_CONDITIONAL;
    cfg.kp_min = 0;                     /* keep the adapted gains sane */
    cfg.kp_max = 5;
    cfg.ki_min = 0;
    cfg.ki_max = 20;
    if (aia_ctrl_init(&ctrl, &cfg) != AIA_OK) {
        return 1;
    }

    for (k = 0; k < 5000; k++) {
        aia_real y_meas = (k == 2500) ? (aia_real)NAN : y; /* one bad sensor sample */
        aia_status st = aia_ctrl_step(&ctrl, r, y_meas, &u);
        if (st < 0) {
            return 1;                   /* error: bad pointer / not initialised */
        }
        /* st == AIA_WARN_NONFINITE_INPUT: u is the held output, state untouched */
        y += cfg.dt * (u - y) / (aia_real)0.2; /* toy plant 1/(0.2 s + 1) */
    }
    printf("y = %.4f  u = %.4f  kp = %.4f  ki = %.4f  faults = %lu\n", (double)y, (double)u,
           (double)ctrl.kp, (double)ctrl.ki, ctrl.n_faults);
    return (fabs((double)(y - r)) < 0.01 && ctrl.n_faults == 1) ? 0 : 1;
}
