/*
 * Private to the aiactl core: shared constants of the controller, the
 * simulator and the batch kernel.  Not installed, not part of the API.
 */
#ifndef AIACTL_AIA_INTERNAL_H
#define AIACTL_AIA_INTERNAL_H

#include <math.h>

#include "aiactl/aia_controller.h"
#include "aia_cosh_impl.h"

/* aia_ctrl::initialised after aia_ctrl_init() */
#define AIA_CTRL_MAGIC 0x41494131

#if AIA_REAL_IS_FLOAT
#define AIA_FABS(x) fabsf(x)
#define AIA_SQRT(x) sqrtf(x)
#else
#define AIA_FABS(x) fabs(x)
#define AIA_SQRT(x) sqrt(x)
#endif

/* Features of AIA_B_GATE in aia_ctrl_body.h (the batch kernel is compiled
 * once per set of features it may meet; see aia_sim.c). */
#define AIA_KF_PID 0x01u      /* derivative (divisions by dt and by tau + dt) */
#define AIA_KF_ILIM 0x02u     /* integral bound (division by |K_i|) */
#define AIA_KF_LIMITS 0x04u   /* output / slew limits and conditional anti-windup */
#define AIA_KF_BACKCALC 0x08u /* back-calculation anti-windup (division) */
#define AIA_KF_ADAPT 0x10u    /* any adaptation */
#define AIA_KF_NL 0x20u       /* nonlinear eta(e) (cosh) */
#define AIA_KF_LEAK 0x40u     /* leakage of the adaptive gains */
#define AIA_KF_QUANT 0x80u    /* sensor quantisation (simulator, division) */
#define AIA_KF_HUNT 0x100u    /* hunting figures of the summary (simulator) */
#define AIA_KF_POS 0x200u     /* positioning features (r_rate, band, u_dz): never in a kernel (not in AIA_KF_FULL) */

/* 1 if a configuration uses a positioning feature (aia_ctrl_body.h steps 1b, 2b, 5b) */
#define AIA_POS_ON(cfg) ((cfg)->r_rate < INFINITY || (cfg)->band > 0 || (cfg)->u_dz > 0)

#endif /* AIACTL_AIA_INTERNAL_H */
