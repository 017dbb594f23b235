/*
 * References generated per sample from their parameters (see aiactl/aia_ref.h).
 *
 * Every value is computed in double with the operations of aiactl.references
 * (NumPy float64, left to right) and rounded once to aia_real, so a run that
 * generates its reference here sees the samples the Python package used to
 * pass as an array, bit for bit.
 */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "aiactl/aia_ref.h"

/* the tolerance of aiactl.references on a switching instant, s */
#define AIA_REF_TOL 1e-12
/* 2 pi in double (2 * numpy.pi) */
#define AIA_REF_TWO_PI 6.283185307179586

aia_status aia_ref_samples(aia_ref *ref, const aia_real *samples, double dt)
{
    if (ref == NULL) {
        return AIA_ERR_NULL;
    }
    memset(ref, 0, sizeof *ref);
    ref->kind = AIA_REF_SAMPLES;
    ref->dt = dt;
    ref->samples = samples;
    return samples == NULL ? AIA_ERR_NULL : AIA_OK;
}

aia_status aia_ref_step(aia_ref *ref, double initial, double final, double t_step, double dt)
{
    if (ref == NULL) {
        return AIA_ERR_NULL;
    }
    memset(ref, 0, sizeof *ref);
    ref->kind = AIA_REF_STEP;
    ref->dt = dt;
    ref->initial = initial;
    ref->final = final;
    ref->t0 = t_step;
    return AIA_OK;
}

static int aia_ref_finite(double v)
{
    return v - v == 0.0;
}

aia_status aia_ref_check(const aia_ref *ref, aia_real dt)
{
    long i;
    if (ref == NULL) {
        return AIA_ERR_NULL;
    }
    if (!aia_ref_finite(ref->dt) || !(ref->dt > 0) || (aia_real)ref->dt != dt) {
        return AIA_ERR_SIM_OPTIONS;
    }
    switch (ref->kind) {
    case AIA_REF_SAMPLES:
        return ref->samples == NULL ? AIA_ERR_NULL : AIA_OK;
    case AIA_REF_STEP:
        return aia_ref_finite(ref->initial) && aia_ref_finite(ref->final) &&
                       aia_ref_finite(ref->t0)
                   ? AIA_OK
                   : AIA_ERR_SIM_OPTIONS;
    case AIA_REF_RAMP:
        return aia_ref_finite(ref->initial) && aia_ref_finite(ref->slope) &&
                       aia_ref_finite(ref->t0) && (ref->has_final == 0 || ref->has_final == 1) &&
                       (!ref->has_final || aia_ref_finite(ref->final))
                   ? AIA_OK
                   : AIA_ERR_SIM_OPTIONS;
    case AIA_REF_SINE:
        return aia_ref_finite(ref->initial) && aia_ref_finite(ref->slope) &&
                       aia_ref_finite(ref->frequency) && ref->frequency > 0 &&
                       aia_ref_finite(ref->phase)
                   ? AIA_OK
                   : AIA_ERR_SIM_OPTIONS;
    case AIA_REF_PIECEWISE:
        if (ref->times == NULL || ref->values == NULL) {
            return AIA_ERR_NULL;
        }
        if (ref->n_points < 1 || !aia_ref_finite(ref->initial)) {
            return AIA_ERR_SIM_OPTIONS;
        }
        for (i = 0; i < ref->n_points; i++) {
            if (!aia_ref_finite(ref->times[i]) || !aia_ref_finite(ref->values[i]) ||
                (i > 0 && !(ref->times[i] > ref->times[i - 1]))) {
                return AIA_ERR_SIM_OPTIONS;
            }
        }
        return AIA_OK;
    default:
        return AIA_ERR_SIM_OPTIONS;
    }
}

aia_status aia_ref_fill(const aia_ref *ref, long *cursor, long k0, long n, aia_real *out,
                        size_t stride)
{
    double dt;
    long j;
    if (ref == NULL || cursor == NULL || out == NULL) {
        return AIA_ERR_NULL;
    }
    dt = ref->dt;
    if (n <= 0) {
        return AIA_OK;
    }
    switch (ref->kind) {
    case AIA_REF_SAMPLES:
        for (j = 0; j < n; j++) {
            out[(size_t)j * stride] = ref->samples[k0 + j];
        }
        break;
    case AIA_REF_STEP: {
        const double thr = ref->t0 - AIA_REF_TOL;
        const aia_real ini = (aia_real)ref->initial, fin = (aia_real)ref->final;
        /* t_k = k dt does not decrease with k: a block wholly before or after the
         * step is one value */
        const int all_fin = (double)k0 * dt >= thr;
        const int all_ini = !((double)(k0 + n - 1) * dt >= thr);
        if (all_fin || all_ini) {
            const aia_real v = all_fin ? fin : ini;
            for (j = 0; j < n; j++) {
                out[(size_t)j * stride] = v;
            }
        } else {
            for (j = 0; j < n; j++) {
                const double t = (double)(k0 + j) * dt;
                out[(size_t)j * stride] = (t >= thr) ? fin : ini;
            }
        }
        break;
    }
    case AIA_REF_PIECEWISE: {
        const double *tm = ref->times;
        const long m = ref->n_points;
        long c = *cursor;
        if (c < 0 || c > m || (c > 0 && !(tm[c - 1] <= (double)k0 * dt + AIA_REF_TOL))) {
            c = 0; /* an earlier sample than the cursor's: count again */
        }
        for (j = 0; j < n; j++) {
            const double x = (double)(k0 + j) * dt + AIA_REF_TOL;
            while (c < m && tm[c] <= x) {
                c++;
            }
            out[(size_t)j * stride] = (aia_real)(c == 0 ? ref->initial : ref->values[c - 1]);
        }
        *cursor = c;
        break;
    }
    case AIA_REF_RAMP: {
        const double a = ref->initial, s = ref->slope, t0 = ref->t0, f = ref->final;
        const int hold = ref->has_final, up = s >= 0;
        for (j = 0; j < n; j++) {
            double d = (double)(k0 + j) * dt - t0, v;
            d = d < 0.0 ? 0.0 : d;
            v = a + s * d;
            if (hold) {
                v = up ? (v < f ? v : f) : (v > f ? v : f);
            }
            out[(size_t)j * stride] = (aia_real)v;
        }
        break;
    }
    case AIA_REF_SINE: {
        const double w = AIA_REF_TWO_PI * ref->frequency;
        for (j = 0; j < n; j++) {
            const double t = (double)(k0 + j) * dt;
            out[(size_t)j * stride] = (aia_real)(ref->initial + ref->slope * sin(w * t + ref->phase));
        }
        break;
    }
    default:
        return AIA_ERR_SIM_OPTIONS;
    }
    return AIA_OK;
}

aia_real aia_ref_at(const aia_ref *ref, long k)
{
    long cur = 0;
    aia_real v = 0;
    (void)aia_ref_fill(ref, &cur, k, 1, &v, 1);
    return v;
}

/* |v| in double, +INFINITY for a non-finite v */
static double aia_ref_abs(aia_real v)
{
    const double a = fabs((double)v);
    return a <= DBL_MAX ? a : INFINITY;
}

aia_status aia_ref_absmax(const aia_ref *ref, long n_steps, double *absmax)
{
    double m = 0.0;
    if (ref == NULL || absmax == NULL) {
        return AIA_ERR_NULL;
    }
    if (n_steps < 1) {
        return AIA_ERR_SIM_OPTIONS;
    }
    if (ref->kind == AIA_REF_STEP) {
        /* the grid holds initial up to the step, final from it on */
        const double thr = ref->t0 - AIA_REF_TOL;
        if (!(0.0 >= thr)) {
            m = aia_ref_abs((aia_real)ref->initial);
        }
        if ((double)(n_steps - 1) * ref->dt >= thr) {
            const double a = aia_ref_abs((aia_real)ref->final);
            m = a > m ? a : m;
        }
    } else if (ref->kind == AIA_REF_RAMP) {
        /* monotone in t: the largest |r| is at an end */
        const double a = aia_ref_abs(aia_ref_at(ref, 0)), b = aia_ref_abs(aia_ref_at(ref, n_steps - 1));
        m = a > b ? a : b;
    } else {
        aia_real buf[256];
        long k0, cur = 0;
        int j;
        for (k0 = 0; k0 < n_steps; k0 += 256) {
            const long nb = n_steps - k0 < 256 ? n_steps - k0 : 256;
            aia_status st = aia_ref_fill(ref, &cur, k0, nb, buf, 1);
            if (st != AIA_OK) {
                return st;
            }
            for (j = 0; j < nb; j++) {
                const double a = aia_ref_abs(buf[j]);
                m = a > m ? a : m;
            }
        }
    }
    *absmax = m;
    return AIA_OK;
}

aia_status aia_ref_absmax_batch(size_t n_refs, const aia_ref *refs, size_t stride, long n_steps,
                                double *absmax)
{
    size_t i;
    if (n_refs == 0) {
        return AIA_OK;
    }
    if (refs == NULL || absmax == NULL) {
        return AIA_ERR_NULL;
    }
    for (i = 0; i < n_refs; i++) {
        aia_status st = aia_ref_absmax(refs + i * stride, n_steps, absmax + i);
        if (st != AIA_OK) {
            return st;
        }
    }
    return AIA_OK;
}
