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
#define AIA_KF_POS 0x200u     /* a feature the batch kernel does not implement (the positioning
                               * features r_rate, band, u_dz, and any field outside the kernel's
                               * list AIA_K_FIELD_* of aia_sim.c): never in a kernel (not in AIA_KF_FULL) */

/*
 * Membership in a list of configuration fields, for code generated from
 * AIA_CTRL_CONFIG_FIELDS (the batch kernel's and the fixed-point
 * controller's lists of the fields they implement).  A list is a set of
 * macros PREFIX##name defined as AIA_PP_MARK(c), c a class token;
 * AIA_PP_CLASS(PREFIX##name) is c for a listed field and 0 for any other
 * (a field not listed is not an error: it is "not implemented").  With c a
 * 0/1 token (directly or through AIA_PP_CAT), AIA_PP_IF(c)(x) expands to x
 * if c is 1, AIA_PP_IFNOT(c)(x) if c is 0.
 */
#define AIA_PP_MARK(c) ~, c
#define AIA_PP_SECOND(a, b, ...) b
#define AIA_PP_CLASS(...) AIA_PP_SECOND(__VA_ARGS__, 0, ~)
#define AIA_PP_CAT(a, b) AIA_PP_CAT_(a, b)
#define AIA_PP_CAT_(a, b) a##b
#define AIA_PP_IF(c) AIA_PP_CAT(AIA_PP_IF_, c)
#define AIA_PP_IF_1(x) x
#define AIA_PP_IF_0(x)
#define AIA_PP_IFNOT(c) AIA_PP_CAT(AIA_PP_IFNOT_, c)
#define AIA_PP_IFNOT_1(x)
#define AIA_PP_IFNOT_0(x) x

#endif /* AIACTL_AIA_INTERNAL_H */
