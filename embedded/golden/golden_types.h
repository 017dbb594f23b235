/*
 * golden_types.h - layout of the golden vectors written by aiactl.embedded.golden
 * (python -m aiactl.embedded.golden) and replayed by golden_main.c.
 */
#ifndef AIACTL_GOLDEN_TYPES_H
#define AIACTL_GOLDEN_TYPES_H

#include <stddef.h>
#include <stdint.h>

#include "aiactl/aia_controller.h"

#define GV_CMP_DOUBLE 1u /* compare with the double build within the stated bound */
#define GV_FIXED 2u      /* also run the fixed-point controller (aia_fixed.h) */
#define GV_PID 4u        /* kd arrays present */
#define GV_ADAPT 8u      /* eta array present */

typedef struct {
    const char *name;
    unsigned int opts;
    unsigned int n;
    aia_ctrl_config cfg;            /* float build */
    const float *r, *y;             /* inputs */
    const float *u, *kp, *ki, *kd, *eta; /* host float, after each step (kd, eta may be NULL: 0) */
    const unsigned short *flags;    /* host float aia_ctrl::flags */
    const signed char *status;      /* host float aia_ctrl_step() status */
    const double *u_d, *kp_d, *ki_d, *kd_d; /* host double (kd_d may be NULL: 0) */
    /* host fixed point (GV_FIXED cases, else NULL): aia_fx_ctrl u (Q16.16), kp, ki (Q32.32), flags */
    const int32_t *fx_u;
    const int64_t *fx_kp, *fx_ki;
    const unsigned short *fx_flags;
} gv_case;

#endif /* AIACTL_GOLDEN_TYPES_H */
