/*
 * References generated per sample (aia_ref.h): the generator in blocks of any
 * size equals it sample by sample and the closed forms of its definition;
 * aia_sim_run_ref / aia_sim_batch_ref equal aia_sim_run / aia_sim_batch of
 * the generated samples bit for bit (traces, summaries, state), for every
 * kind, shared and per run, in the kernel's blocks and one by one;
 * aia_ref_absmax equals the largest |r_k|; bad references are refused.
 */
#include <float.h>
#include <math.h>
#include <string.h>

#include "aia_test.h"

#define NS 700   /* samples per run (not a multiple of the generator's blocks) */
#define NR 37    /* runs: two full kernel blocks and a partial one */
#define DT 0.01

static const double TIMES[3] = {0.5, 0.5 + 1e-13, 4.0};
static const double LEVELS[3] = {1.0, -0.75, 0.25};

/* reference i of kind `kind` (parameters vary with i) */
static void make_ref(aia_ref *r, int kind, int i)
{
    memset(r, 0, sizeof *r);
    r->kind = kind;
    r->dt = DT;
    switch (kind) {
    case AIA_REF_STEP:
        r->initial = 0.1 * i;
        r->final = 1.0 + 0.05 * i;
        r->t0 = (i % 4) * 0.7; /* at 0 (within the tolerance), between samples, on one */
        break;
    case AIA_REF_PIECEWISE:
        r->initial = -0.2 * (i % 3);
        r->n_points = 3;
        r->times = TIMES;
        r->values = LEVELS;
        break;
    case AIA_REF_RAMP:
        r->initial = 0.3;
        r->slope = (i % 2 ? -1.0 : 1.0) * (0.5 + 0.01 * i);
        r->t0 = 0.25;
        r->has_final = i % 3 != 0;
        r->final = i % 2 ? -1.0 : 2.0;
        break;
    default:
        r->kind = AIA_REF_SINE;
        r->initial = 0.5;
        r->slope = 0.4 + 0.01 * i;
        r->frequency = 0.3 + 0.02 * i;
        r->phase = 0.1 * i;
        break;
    }
}

static double ref_def(const aia_ref *r, long k)
{
    const double t = (double)k * r->dt;
    long c = 0, i;
    double v;
    switch (r->kind) {
    case AIA_REF_STEP:
        return t >= r->t0 - 1e-12 ? r->final : r->initial;
    case AIA_REF_PIECEWISE:
        for (i = 0; i < r->n_points; i++) {
            c += r->times[i] <= t + 1e-12;
        }
        return c == 0 ? r->initial : r->values[c - 1];
    case AIA_REF_RAMP:
        v = r->initial + r->slope * (t - r->t0 > 0 ? t - r->t0 : 0.0);
        if (r->has_final) {
            v = r->slope >= 0 ? fmin(v, r->final) : fmax(v, r->final);
        }
        return v;
    default:
        return r->initial + r->slope * sin(2 * 3.141592653589793 * r->frequency * t + r->phase);
    }
}

static void test_generator(void)
{
    int kind, i;
    for (kind = AIA_REF_STEP; kind <= AIA_REF_SINE; kind++) {
        for (i = 0; i < 8; i++) {
            aia_ref r;
            aia_real a[NS], b[NS];
            long cur = 0, k0 = 0, k, blk = 1;
            double mx = 0, am = -1;
            make_ref(&r, kind, i);
            AIA_CHECK_EQ_INT(aia_ref_check(&r, (aia_real)DT), AIA_OK);
            AIA_CHECK_EQ_INT(aia_ref_fill(&r, &cur, 0, NS, a, 1), AIA_OK);
            cur = 0;
            while (k0 < NS) { /* blocks of 1, 2, 3, ... samples, one cursor */
                const long n = NS - k0 < blk ? NS - k0 : blk;
                AIA_CHECK_EQ_INT(aia_ref_fill(&r, &cur, k0, n, b + k0, 1), AIA_OK);
                k0 += n;
                blk++;
            }
            AIA_CHECK(memcmp(a, b, sizeof a) == 0);
            for (k = 0; k < NS; k++) {
                AIA_CHECK_MSG(aia_test_same_bits(a[k], (aia_real)ref_def(&r, k)),
                              "kind %d run %d sample %ld: %.17g vs %.17g", kind, i, k,
                              (double)a[k], ref_def(&r, k));
                AIA_CHECK(aia_test_same_bits(aia_ref_at(&r, k), a[k]));
                mx = fabs((double)a[k]) > mx ? fabs((double)a[k]) : mx;
            }
            AIA_CHECK_EQ_INT(aia_ref_absmax(&r, NS, &am), AIA_OK);
            AIA_CHECK_MSG(am == mx, "kind %d: absmax %.17g, samples %.17g", kind, am, mx);
            /* an earlier block after a later one restarts the cursor */
            AIA_CHECK_EQ_INT(aia_ref_fill(&r, &cur, 3, 5, b, 1), AIA_OK);
            AIA_CHECK(memcmp(b, a + 3, 5 * sizeof a[0]) == 0);
        }
    }
}

static void setup(aia_ctrl *c, aia_plant *p, aia_sim_opts *o)
{
    static const aia_real A[4] = {1.0, 0.01, -0.01, 0.986};
    static const aia_real B[2] = {0.00005, 0.01};
    static const aia_real C[2] = {1.0, 0.0};
    static const aia_real x0[2] = {0, 0};
    int i;
    for (i = 0; i < NR; i++) {
        aia_ctrl_config cfg;
        aia_lss l;
        aia_ctrl_config_default(&cfg);
        cfg.dt = (aia_real)DT;
        cfg.kp = (aia_real)(2.0 + 0.05 * i);
        cfg.ki = (aia_real)1.0;
        cfg.adapt = AIA_ADAPT_NONLINEAR;
        cfg.eta = (aia_real)0.01;
        cfg.k_n = (aia_real)0.5;
        cfg.e_max = (aia_real)2.0;
        AIA_CHECK_EQ_INT(aia_ctrl_init(&c[i], &cfg), AIA_OK);
        AIA_CHECK_EQ_INT(aia_lss_init(&l, 2, A, B, C, 0, x0, 1), AIA_OK);
        AIA_CHECK_EQ_INT(aia_plant_from_lss(&p[i], &l), AIA_OK);
        aia_sim_opts_default(&o[i], NS - (i == 5 ? 100 : 0), (aia_real)DT);
        o[i].hunt = i % 2;
    }
}

static void test_runs(void)
{
    static aia_ctrl c1[NR], c2[NR], c3[NR];
    static aia_plant p1[NR], p2[NR], p3[NR];
    static aia_sim_opts o[NR];
    static aia_real samples[NR * NS];
    static aia_real y1[NR][NS], y2[NR][NS], y3[NR][NS], u1[NR][NS], u2[NR][NS], u3[NR][NS];
    aia_trace t1[NR], t2[NR], t3[NR];
    aia_summary s1[NR], s2[NR], s3[NR];
    aia_ref refs[NR];
    int kind, shared, i;
    for (kind = AIA_REF_STEP; kind <= AIA_REF_SINE; kind++) {
        for (shared = 0; shared < 2; shared++) {
            const size_t rs = shared ? 0 : 1;
            setup(c1, p1, o);
            memcpy(c2, c1, sizeof c1);
            memcpy(c3, c1, sizeof c1);
            memcpy(p2, p1, sizeof p1);
            memcpy(p3, p1, sizeof p1);
            memset(t1, 0, sizeof t1);
            memset(t2, 0, sizeof t2);
            memset(t3, 0, sizeof t3);
            memset(s1, 0, sizeof s1); /* the padding of the float build */
            memset(s2, 0, sizeof s2);
            memset(s3, 0, sizeof s3);
            for (i = 0; i < NR; i++) {
                long cur = 0;
                make_ref(&refs[i], kind, shared ? 0 : i);
                AIA_CHECK_EQ_INT(aia_ref_fill(&refs[i], &cur, 0, NS, samples + i * NS, 1), AIA_OK);
                t1[i].y = y1[i];
                t1[i].u = u1[i];
                t2[i].y = y2[i];
                t2[i].u = u2[i];
                t3[i].y = y3[i];
                t3[i].u = u3[i];
            }
            AIA_CHECK_EQ_INT(aia_sim_batch_ref(NR, c1, p1, o, 1, refs, rs, t1, s1), AIA_OK);
            AIA_CHECK_EQ_INT(aia_sim_batch(NR, c2, p2, o, 1, samples, shared ? 0 : NS, t2, s2),
                             AIA_OK);
            for (i = 0; i < NR; i++) {
                aia_status st = aia_sim_run_ref(&c3[i], &p3[i], &o[i], &refs[i * rs], &t3[i], &s3[i]);
                AIA_CHECK(st == AIA_OK || st == AIA_WARN_DIVERGED);
            }
            AIA_CHECK_MSG(memcmp(y1, y2, sizeof y1) == 0 && memcmp(u1, u2, sizeof u1) == 0,
                          "kind %d shared %d: batch_ref traces differ from batch", kind, shared);
            AIA_CHECK(memcmp(y1, y3, sizeof y1) == 0 && memcmp(u1, u3, sizeof u1) == 0);
            AIA_CHECK(memcmp(s1, s2, sizeof s1) == 0 && memcmp(s1, s3, sizeof s1) == 0);
            AIA_CHECK(memcmp(c1, c2, sizeof c1) == 0 && memcmp(c1, c3, sizeof c1) == 0);
            AIA_CHECK(memcmp(p1, p2, sizeof p1) == 0 && memcmp(p1, p3, sizeof p1) == 0);
            AIA_CHECK(s1[0].diverged_at == -1 && isfinite(s1[0].iae) && s1[0].iae > 0);
        }
    }
}

static void test_refusals(void)
{
    aia_ref r;
    aia_ctrl c[NR];
    aia_plant p[NR];
    aia_sim_opts o[NR];
    aia_summary s;
    double tm[2] = {1.0, 1.0}, vl[2] = {0, 1};
    make_ref(&r, AIA_REF_STEP, 1);
    AIA_CHECK_EQ_INT(aia_ref_check(NULL, (aia_real)DT), AIA_ERR_NULL);
    AIA_CHECK_EQ_INT(aia_ref_check(&r, (aia_real)(2 * DT)), AIA_ERR_SIM_OPTIONS);
    r.final = INFINITY;
    AIA_CHECK_EQ_INT(aia_ref_check(&r, (aia_real)DT), AIA_ERR_SIM_OPTIONS);
    make_ref(&r, AIA_REF_SINE, 1);
    r.frequency = 0;
    AIA_CHECK_EQ_INT(aia_ref_check(&r, (aia_real)DT), AIA_ERR_SIM_OPTIONS);
    make_ref(&r, AIA_REF_PIECEWISE, 1);
    r.times = tm; /* not increasing */
    r.values = vl;
    r.n_points = 2;
    AIA_CHECK_EQ_INT(aia_ref_check(&r, (aia_real)DT), AIA_ERR_SIM_OPTIONS);
    r.times = NULL;
    AIA_CHECK_EQ_INT(aia_ref_check(&r, (aia_real)DT), AIA_ERR_NULL);
    r.kind = 99;
    AIA_CHECK_EQ_INT(aia_ref_check(&r, (aia_real)DT), AIA_ERR_SIM_OPTIONS);
    /* a refused reference leaves the run untouched and stops the batch */
    setup(c, p, o);
    AIA_CHECK_EQ_INT(aia_sim_run_ref(&c[0], &p[0], &o[0], &r, NULL, &s), AIA_ERR_SIM_OPTIONS);
    AIA_CHECK(c[0].n_steps == 0);
    AIA_CHECK_EQ_INT(aia_sim_batch_ref(NR, c, p, o, 1, &r, 0, NULL, NULL), AIA_ERR_SIM_OPTIONS);
    AIA_CHECK_EQ_INT(aia_sim_batch_ref(NR, c, p, o, 1, NULL, 0, NULL, NULL), AIA_ERR_NULL);
}

int main(void)
{
    AIA_RUN(test_generator);
    AIA_RUN(test_runs);
    AIA_RUN(test_refusals);
    return AIA_TEST_END();
}
