/*
 * Private: the branch-free cosh of the nonlinear AIA gain, shared by the
 * public aia_cosh(), aia_ctrl_step(), aia_sim_run() and the batch kernel, so
 * every code path computes eta(e) with the same operations, bit for bit.
 *
 * For x = |x| clamped to [0, AIA_COSH_XMAX] (saturates instead of
 * overflowing; NaN stays NaN):
 *   x = n ln2 + r, |r| <= ln2/2, n by the round-to-nearest "shifter" trick,
 *   ln2 split in a high part with trailing zero bits and a low part as in
 *   fdlibm (n ln2_hi and x - n ln2_hi are exact);
 *   e^r = 1 + r + c + s and e^-r = 1 - r + c - s with the even part
 *   c = cosh(r) - 1 and the odd part s = sinh(r) - r, two Taylor
 *   polynomials in z = r^2 evaluated with Estrin's scheme, side by side
 *   (no division, short dependency chains):
 *     double: c up to r^12, s up to r^13, truncation < 5e-18 relative;
 *     float:  c up to r^8,  s up to r^7,  truncation < 1e-9 relative;
 *   cosh(x) = 1 + c if n = 0 (then r = |x|), else
 *   cosh(x) = 2^(n-1) e^r + 2^(-n-1) e^-r, evaluated as
 *     hi + (hi r + (hi (c + s) + lo ((1 - r) + (c - s)))),
 *   hi = 2^(n-1), lo = 2^(-n-1) built from exponent bits (lo is held at
 *   2^-601 / 2^-61 for large n, where it is far below half an ulp), so the
 *   large terms are exact scalings and are added last.
 * cosh(0) == 1 + 0 == 1 exactly, which the k_n = 0 equivalence (nonlinear
 * AIA == fixed eta = 1, bit for bit) needs.  aia_cosh_scalar() gives the
 * same values with a branch to the n = 0 formula (half the latency).
 * Error (measured, docs/performance.md): <= 1.06 ulp against a long double
 * reference, <= 1 ulp from glibc cosh/coshf on test_controller's 3.2 M
 * points (the test allows 2).  The exponent bits are read from the bit
 * pattern of the shifted value, so no float-to-integer conversion (undefined
 * for NaN) is made: straight-line code that GCC vectorises.
 */
#ifndef AIACTL_AIA_COSH_IMPL_H
#define AIACTL_AIA_COSH_IMPL_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "aiactl/aia_types.h"

/* n = 0 for |x| below this (|x| / ln2 < 0.4999 rounds to 0), and then
 * r = |x| exactly */
#define AIA_COSH_N0 0.3465

#if AIA_REAL_IS_FLOAT
#define AIA_COSH_XMAX 88.0f
/* c = cosh(r) - 1 = z (1/2 + z/24 + z^2/720 + z^3/40320) */
#define AIA_COSH_EVEN(z, z2) ((z) * ((0.5f + (z) * (1.0f / 24.0f)) + (z2) * (1.0f / 720.0f + (z) * (1.0f / 40320.0f))))
static inline float aia_cosh_inline(float x)
{
    const float shifter = 12582912.0f; /* 1.5 * 2^23 */
    float ax = fabsf(x);
    float t, n, r, z, z2, c, s, hi, lo, g;
    uint32_t tb, nb, nl, hb, lb;
    ax = ax > AIA_COSH_XMAX ? AIA_COSH_XMAX : ax; /* NaN stays NaN */
    t = ax * 1.44269504088896341f + shifter;
    n = t - shifter;
    r = (ax - n * 6.9313812256e-01f) - n * 9.0580006145e-06f;
    memcpy(&tb, &t, sizeof tb);
    nb = tb - 0x4B400000u;                /* n as an integer (0..127) */
    nl = nb < 60u ? nb : 60u;             /* 2^(-n-1) below 2^-61 is noise */
    hb = (nb + 126u) << 23;               /* 2^(n-1) */
    lb = (126u - nl) << 23;               /* 2^(-n-1) */
    memcpy(&hi, &hb, sizeof hi);
    memcpy(&lo, &lb, sizeof lo);
    z = r * r;
    z2 = z * z;
    c = AIA_COSH_EVEN(z, z2);
    /* s = sinh(r) - r = r z (1/6 + z/120 + z^2/5040) */
    s = (r * z) * ((1.0f / 6.0f + z * (1.0f / 120.0f)) + z2 * (1.0f / 5040.0f));
    /* 2^(n-1) (1 + r + c + s) + 2^(-n-1) (1 - r + c - s), large parts last */
    g = hi + (hi * r + (hi * (c + s) + lo * ((1 - r) + (c - s))));
    return nb == 0 ? 1.0f + c : g;
}
/* the same values; the scalar paths take the short chain of n = 0 with a
 * branch (it has half the latency of the general path) */
static inline float aia_cosh_scalar(float x)
{
    const float ax = fabsf(x);
    if (ax < (float)AIA_COSH_N0) {
        const float z = ax * ax, z2 = z * z;
        return 1.0f + AIA_COSH_EVEN(z, z2);
    }
    return aia_cosh_inline(x);
}
#else
#define AIA_COSH_XMAX 708.0
/* c = cosh(r) - 1 = z sum_{k=0..5} z^k / (2k+2)! */
#define AIA_COSH_EVEN(z, z2, z4)                                                         \
    ((z) * (((0.5 + (z) * (1.0 / 24.0)) + (z2) * (1.0 / 720.0 + (z) * (1.0 / 40320.0))) +  \
            (z4) * (1.0 / 3628800.0 + (z) * (1.0 / 479001600.0))))
static inline double aia_cosh_inline(double x)
{
    const double shifter = 6755399441055744.0; /* 1.5 * 2^52 */
    double ax = fabs(x);
    double t, n, r, z, z2, z4, c, s, hi, lo, g;
    uint64_t tb, nb, nl, hb, lb;
    ax = ax > AIA_COSH_XMAX ? AIA_COSH_XMAX : ax; /* NaN stays NaN */
    t = ax * 1.44269504088896338700e+00 + shifter;
    n = t - shifter;
    r = (ax - n * 6.93147180369123816490e-01) - n * 1.90821492927058770002e-10;
    memcpy(&tb, &t, sizeof tb);
    nb = tb - UINT64_C(0x4338000000000000); /* n as an integer (0..1021) */
    nl = nb < 600u ? nb : 600u;             /* 2^(-n-1) below 2^-601 is noise */
    hb = (nb + 1022u) << 52;                /* 2^(n-1) */
    lb = (1022u - nl) << 52;                /* 2^(-n-1) */
    memcpy(&hi, &hb, sizeof hi);
    memcpy(&lo, &lb, sizeof lo);
    z = r * r;
    z2 = z * z;
    z4 = z2 * z2;
    c = AIA_COSH_EVEN(z, z2, z4);
    /* s = sinh(r) - r = r z sum_{k=0..5} z^k / (2k+3)! */
    s = (r * z) * (((1.0 / 6.0 + z * (1.0 / 120.0)) + z2 * (1.0 / 5040.0 + z * (1.0 / 362880.0))) +
                   z4 * (1.0 / 39916800.0 + z * (1.0 / 6227020800.0)));
    /* 2^(n-1) (1 + r + c + s) + 2^(-n-1) (1 - r + c - s), large parts last */
    g = hi + (hi * r + (hi * (c + s) + lo * ((1 - r) + (c - s))));
    return nb == 0 ? 1.0 + c : g;
}
/* the same values; the scalar paths take the short chain of n = 0 with a
 * branch (it has half the latency of the general path) */
static inline double aia_cosh_scalar(double x)
{
    const double ax = fabs(x);
    if (ax < AIA_COSH_N0) {
        const double z = ax * ax, z2 = z * z, z4 = z2 * z2;
        return 1.0 + AIA_COSH_EVEN(z, z2, z4);
    }
    return aia_cosh_inline(x);
}
#endif

#endif /* AIACTL_AIA_COSH_IMPL_H */
