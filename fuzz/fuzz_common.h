/*
 * Shared by the fuzz targets: a reader that turns the fuzzer's bytes into
 * values (with NaN, +-Inf, denormals and huge numbers on purpose), and
 * FZ_PROMISE, which aborts (a libFuzzer finding) when a promise of the core
 * is broken.  Private to fuzz/; not part of the library.
 */
#ifndef AIACTL_FUZZ_COMMON_H
#define AIACTL_FUZZ_COMMON_H

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "aiactl/aiactl.h"

#define FZ_PROMISE(cond)                                                             \
    do {                                                                             \
        if (!(cond)) {                                                               \
            fprintf(stderr, "broken promise at %s:%d: %s\n", __FILE__, __LINE__, #cond); \
            abort();                                                                 \
        }                                                                            \
    } while (0)

typedef struct {
    const uint8_t *p;
    size_t n;
} fz_in;

/* k <= 8 bytes, little endian; zeros once the input is used up */
static inline uint64_t fz_bytes(fz_in *in, int k)
{
    uint64_t v = 0;
    int i;
    for (i = 0; i < k; i++) {
        uint64_t b = 0;
        if (in->n > 0) {
            b = in->p[0];
            in->p++;
            in->n--;
        }
        v |= b << (8 * i);
    }
    return v;
}

static inline unsigned fz_u8(fz_in *in) { return (unsigned)fz_bytes(in, 1); }

/* an integer in [lo, hi] */
static inline int fz_int(fz_in *in, int lo, int hi)
{
    uint64_t span = (uint64_t)((int64_t)hi - lo) + 1;
    return (int)((int64_t)lo + (int64_t)(fz_bytes(in, 2) % span));
}

/* sign * m * 2^e with a 16-bit mantissa m: ordinary values of either sign,
 * from about 2^-20 to 2^20 */
static inline double fz_moderate(fz_in *in)
{
    uint64_t b = fz_bytes(in, 3);
    double m = (double)(b & 0xFFFFu) / 65536.0 * 8.0;
    int e = (int)((b >> 16) & 0x1Fu) - 16;
    return ((b >> 21) & 1u ? -1.0 : 1.0) * ldexp(m, e);
}

/* any aia_real, the special ones often: NaN, +-Inf, +-0, denormals, the
 * largest finite numbers, huge and tiny powers, raw bit patterns */
static inline aia_real fz_wild(fz_in *in)
{
    unsigned s = fz_u8(in);
    double sign = (s & 0x80u) ? -1.0 : 1.0;
    switch (s & 0x0Fu) {
    case 0: return (aia_real)NAN;
    case 1: return (aia_real)(sign * INFINITY);
    case 2: return (aia_real)(sign * 0.0);
#if AIA_REAL_IS_FLOAT
    case 3: return (aia_real)sign * (FLT_MIN * FLT_EPSILON) * (aia_real)(1 + fz_u8(in));
    case 4: return (aia_real)sign * FLT_MAX;
    case 5: return (aia_real)sign * FLT_MIN;
    case 6: {
        uint32_t bits = (uint32_t)fz_bytes(in, 4);
        float f;
        memcpy(&f, &bits, sizeof f);
        return f;
    }
#else
    case 3: return (aia_real)(sign * (DBL_MIN * DBL_EPSILON) * (double)(1 + fz_u8(in)));
    case 4: return (aia_real)(sign * DBL_MAX);
    case 5: return (aia_real)(sign * DBL_MIN);
    case 6: {
        uint64_t bits = fz_bytes(in, 8);
        double d;
        memcpy(&d, &bits, sizeof d);
        return d;
    }
#endif
    case 7: return (aia_real)(sign * ldexp(1.0, fz_int(in, -1100, 1100))); /* huge / tiny, inf / 0 once rounded */
    case 8: return (aia_real)(sign * pow(10.0, (double)fz_int(in, -40, 40)));
    default: return (aia_real)fz_moderate(in);
    }
}

/* mostly moderate, sometimes wild (one byte decides) */
static inline aia_real fz_real(fz_in *in)
{
    return (fz_u8(in) < 200) ? (aia_real)fz_moderate(in) : fz_wild(in);
}

static inline int fz_same(aia_real a, aia_real b)
{
    return (a != a && b != b) || memcmp(&a, &b, sizeof a) == 0;
}

/* a controller configuration: the default PI with fields set from the input
 * (each real field moderate, wild, or left; the enums anywhere in -1..3) */
static inline void fz_ctrl_config(fz_in *in, aia_ctrl_config *c)
{
    aia_real *reals[] = {&c->kp, &c->ki, &c->kd, &c->d_filter_tau, &c->d_filter_n, &c->eta,
                         &c->k_n, &c->e_max, &c->u_min, &c->u_max, &c->aw_tt, &c->slew_rate,
                         &c->i_term_max, &c->kp_min, &c->kp_max, &c->ki_min, &c->ki_max,
                         &c->kd_min, &c->kd_max, &c->leakage, &c->adapt_deadzone, &c->u_safe,
                         &c->u_initial};
    const double dts[] = {1e-3, 1e-2, 0.1, 0.5};
    uint32_t set = (uint32_t)fz_bytes(in, 4);
    size_t i;
    aia_ctrl_config_default(c);
    c->dt = (set & 1u) ? fz_wild(in) : (aia_real)dts[fz_u8(in) & 3u];
    for (i = 0; i < sizeof reals / sizeof reals[0]; i++) {
        if (set & (2u << i)) {
            *reals[i] = fz_real(in);
        }
    }
    if (set & 0x80000000u) {
        c->deriv = fz_int(in, -1, 3);
        c->adapt = fz_int(in, -1, 3);
        c->reading = fz_int(in, -1, 2);
        c->clip_rule = fz_int(in, -1, 2);
        c->antiwindup = fz_int(in, -1, 3);
        c->fault_policy = fz_int(in, -1, 2);
    } else {
        c->adapt = (int)(fz_u8(in) % 3u);
    }
    /* the bounds must contain the initial gains for init to accept them:
     * make that likely (a NaN bound is left as it is) */
    if (c->kp_min > c->kp) c->kp_min = -c->kp_min;
    if (c->kp_max < c->kp) c->kp_max = INFINITY;
    if (c->ki_min > c->ki) c->ki_min = -INFINITY;
    if (c->ki_max < c->ki) c->ki_max = INFINITY;
    if (c->kd_min > c->kd) c->kd_min = -INFINITY;
    if (c->kd_max < c->kd) c->kd_max = INFINITY;
    if (c->u_min >= c->u_max) c->u_min = -INFINITY;
    if (c->d_filter_tau > 0 && c->d_filter_n > 0) c->d_filter_n = 0;
    if (c->d_filter_tau < 0) c->d_filter_tau = 0;
    if (c->d_filter_n < 0) c->d_filter_n = 0;
    if (c->eta < 0) c->eta = -c->eta;
    if (c->e_max <= 0) c->e_max = 1;
    if (c->aw_tt < 0) c->aw_tt = -c->aw_tt;
    if (c->slew_rate <= 0) c->slew_rate = INFINITY;
    if (c->i_term_max <= 0) c->i_term_max = INFINITY;
    if (c->leakage < 0) c->leakage = -c->leakage;
    if (c->adapt_deadzone < 0) c->adapt_deadzone = -c->adapt_deadzone;
    /* the positioning, whole-stroke and landing fields (steps 0, 2b-2d, 5b-5d of aia_controller.h),
     * each moderate, wild or left, from a second mask read last (the bytes above keep their meaning);
     * aia_ctrl_config_validate decides, and the fixed-point conversion refuses what it has not */
    {
        aia_real *pos[] = {&c->r_rate, &c->band, &c->band_exit, &c->u_dz, &c->r_min, &c->r_max,
                           &c->cap_zone, &c->cap_u, &c->band_retry, &c->cap_band, &c->kp_far, &c->kd_far,
                           &c->u_ff, &c->land_zone, &c->land_u_pos, &c->land_u_neg, &c->land_tau_pos,
                           &c->land_tau_neg, &c->land_taux_pos, &c->land_taux_neg, &c->land_pulse_pos,
                           &c->land_pulse_neg, &c->land_pwm, &c->land_tau_v, &c->land_back, &c->land_retry,
                           &c->land_stay, &c->land_still, &c->land_wait};
        const uint32_t set2 = (uint32_t)fz_bytes(in, 4);
        for (i = 0; i < sizeof pos / sizeof pos[0]; i++) {
            if (set2 & (1u << i)) {
                *pos[i] = fz_real(in);
            }
        }
    }
}

#endif /* AIACTL_FUZZ_COMMON_H */
