/*
 * Transport delay of a linear plant (aia_lss_set_delay): the sampled output of
 * k/((1 + T1 s)(1 + T2 s)) e^{-tau s} + D under a piecewise-constant input
 * against the exact continuous response (superposition of delayed steps,
 * evaluated in long double) for whole, fractional and sub-sample delays at 1
 * and several sub-steps; a delay far beyond any fixed cap; aia_sim_batch
 * against aia_sim_run bit for bit on delayed plants; reset; the refusals.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "aia_test.h"

#define T1 0.5L
#define T2 0.1L
#define KG 3.0L
#define NS 400

/* unit-step response of k/((1+T1 s)(1+T2 s)) (no direct term) */
static long double step_resp(long double t)
{
    if (t <= 0) {
        return 0;
    }
    return KG * (1 - (T1 * expl(-t / T1) - T2 * expl(-t / T2)) / (T1 - T2));
}

/* Modal realisation at h: x1' = -x1/T1 + u, x2' = -x2/T2 + u, y = c (x1 - x2) + D u,
 * c = k/(T1 - T2).  Gamma(t) = [T1 (1 - e^{-t/T1}), T2 (1 - e^{-t/T2})]. */
static void plant_delayed(aia_plant *pl, aia_real *buf, long buf_len, double dt, int substeps, double tau,
                          aia_real D)
{
    const long double h = (long double)dt / substeps;
    aia_real A[4] = {0, 0, 0, 0}, B[2], C[2], Bn[2], Bo[2];
    aia_lss l;
    long d = (long)floorl((long double)tau / dt + 1e-12L);
    long double theta = (long double)tau - d * (long double)dt, phi;
    int m;
    if (theta < 0) {
        theta = 0;
    }
    m = (int)floorl(theta / h + 1e-12L);
    if (m >= substeps) {
        m = substeps - 1;
    }
    phi = theta - m * h;
    if (phi < 1e-15L) {
        phi = 0;
    }
    A[0] = (aia_real)expl(-h / T1);
    A[3] = (aia_real)expl(-h / T2);
    B[0] = (aia_real)(T1 * (1 - expl(-h / T1)));
    B[1] = (aia_real)(T2 * (1 - expl(-h / T2)));
    C[0] = (aia_real)(KG / (T1 - T2));
    C[1] = -C[0];
    AIA_CHECK_EQ_INT(aia_lss_init(&l, 2, A, B, C, D, NULL, substeps), AIA_OK);
    if (phi > 0) {
        Bn[0] = (aia_real)(T1 * (1 - expl(-(h - phi) / T1)));
        Bn[1] = (aia_real)(T2 * (1 - expl(-(h - phi) / T2)));
        Bo[0] = B[0] - Bn[0];
        Bo[1] = B[1] - Bn[1];
        AIA_CHECK_EQ_INT(aia_lss_set_delay(&l, d, m, Bn, Bo, buf, buf_len, 0), AIA_OK);
    } else {
        AIA_CHECK_EQ_INT(aia_lss_set_delay(&l, d, m, NULL, NULL, buf, buf_len, 0), AIA_OK);
    }
    AIA_CHECK_EQ_INT(aia_plant_from_lss(pl, &l), AIA_OK);
}

static aia_real input(int k)
{
    /* piecewise constant, changes of both signs */
    static const aia_real seq[7] = {1.0, 1.0, -0.5, 2.0, 2.0, 0.0, -1.0};
    return k < 0 ? 0 : seq[(k / 3) % 7];
}

static void check_exact(double dt, int substeps, double tau, aia_real D, double tol)
{
    static aia_real buf[256];
    aia_plant pl;
    const long d = (long)floorl((long double)tau / dt + 1e-12L);
    int k, j;
    double worst = 0;
    plant_delayed(&pl, buf, 256, dt, substeps, tau, D);
    for (k = 0; k < NS; k++) {
        aia_real y;
        long double ref = 0;
        AIA_CHECK_EQ_INT(aia_plant_output(&pl, k > 0 ? input(k - 1) : 0, &y), AIA_OK);
        for (j = 0; j < k; j++) {
            ref += (input(j) - input(j - 1)) * step_resp((long double)(k - j) * dt - tau);
        }
        ref += D * (k - 1 - d >= 0 ? input((int)(k - 1 - d)) : 0);
        if (fabs((double)(y - ref)) > worst) {
            worst = fabs((double)(y - ref));
        }
        AIA_CHECK_EQ_INT(aia_plant_advance(&pl, input(k), dt), AIA_OK);
    }
    AIA_CHECK_MSG(worst <= tol, "dt %g substeps %d tau %g: max |y - exact| = %.3g > %.3g", dt, substeps, tau,
                  worst, tol);
}

static void test_exact(void)
{
    const double tol = AIA_REAL_IS_FLOAT ? 2e-5 : 1e-12;
    check_exact(0.01, 1, 0.0237, 0, tol);   /* 2 samples + 0.37 */
    check_exact(0.01, 4, 0.0237, 0, tol);   /* the split in sub-step 1 */
    check_exact(0.01, 1, 0.03, 0, tol);     /* whole samples */
    check_exact(0.01, 1, 0.004, 0, tol);    /* less than one sample */
    check_exact(0.01, 5, 0.004, 0, tol);    /* exactly two sub-steps */
    check_exact(0.02, 3, 0.5, 0.25, tol);   /* 25 samples, biproper: D u_{k-d-1} */
    check_exact(0.01, 2, 0.0811, 0.5, tol); /* the fraction and D together */
}

/* a delay of 200 000 samples: nothing until then, then the first sample of the response */
static void test_long(void)
{
    static aia_real big[200001];
    aia_plant pl;
    aia_real y;
    long k;
    int zero = 1;
    plant_delayed(&pl, big, 200001, 0.001, 1, 200.0, 0);
    for (k = 0; k <= 200001; k++) {
        AIA_CHECK_EQ_INT(aia_plant_output(&pl, 1, &y), AIA_OK);
        if (k <= 200000 && y != 0) {
            zero = 0;
        }
        if (k < 200001) {
            AIA_CHECK_EQ_INT(aia_plant_advance(&pl, 1, 0.001), AIA_OK);
        }
    }
    AIA_CHECK(zero);
    AIA_CHECK_NEAR(y, (double)step_resp(0.001L), AIA_REAL_IS_FLOAT ? 1e-6 : 1e-14);
    /* reset refills the ring: the response starts again */
    AIA_CHECK_EQ_INT(aia_plant_reset(&pl), AIA_OK);
    AIA_CHECK_EQ_INT(aia_plant_advance(&pl, 1, 0.001), AIA_OK);
    AIA_CHECK_EQ_INT(aia_plant_output(&pl, 1, &y), AIA_OK);
    AIA_CHECK(y == 0);
}

static void test_batch_bits(void)
{
    enum { R = 3, K = 2000 };
    static aia_real bufs[R][64], bufs2[R][64];
    static aia_real ys[R][K], yb[R][K], us[R][K], ub[R][K], r[K];
    aia_plant single[R], batch[R];
    aia_ctrl cs[R], cb[R];
    aia_ctrl_config cfg;
    aia_sim_opts o;
    aia_trace ts[R], tb[R];
    aia_summary ss[R], sb[R];
    const double taus[R] = {0.0237, 0.05, 0.0111};
    int i, k, same = 1;
    for (k = 0; k < K; k++) {
        r[k] = k < 10 ? 0 : 1;
    }
    AIA_CHECK_EQ_INT(aia_sim_opts_default(&o, K, 0.01), AIA_OK);
    memset(ts, 0, sizeof ts);
    memset(tb, 0, sizeof tb);
    for (i = 0; i < R; i++) {
        plant_delayed(&single[i], bufs[i], 64, 0.01, 1 + i, taus[i], 0);
        plant_delayed(&batch[i], bufs2[i], 64, 0.01, 1 + i, taus[i], 0);
        AIA_CHECK_EQ_INT(aia_test_unit_pi(&cfg), AIA_OK);
        cfg.dt = 0.01;
        cfg.kp = 0.3;
        cfg.ki = 1.0 + i;
        AIA_CHECK_EQ_INT(aia_ctrl_init(&cs[i], &cfg), AIA_OK);
        AIA_CHECK_EQ_INT(aia_ctrl_init(&cb[i], &cfg), AIA_OK);
        ts[i].y = ys[i];
        ts[i].u = us[i];
        tb[i].y = yb[i];
        tb[i].u = ub[i];
        AIA_CHECK_EQ_INT(aia_sim_run(&cs[i], &single[i], &o, r, &ts[i], &ss[i]), AIA_OK);
    }
    AIA_CHECK_EQ_INT(aia_sim_batch(R, cb, batch, &o, 0, r, 0, tb, sb), AIA_OK);
    for (i = 0; i < R; i++) {
        for (k = 0; k < K; k++) {
            same &= aia_test_same_bits(ys[i][k], yb[i][k]) && aia_test_same_bits(us[i][k], ub[i][k]);
        }
        same &= aia_test_same_bits(ss[i].iae, sb[i].iae) && aia_test_same_bits(ss[i].overshoot, sb[i].overshoot);
        /* the loop settles on the reference: the delay did not break the loop */
        AIA_CHECK_NEAR(ys[i][K - 1], 1.0, 1e-3);
    }
    AIA_CHECK(same);
}

static void test_refusals(void)
{
    const aia_real a = 0.5, b = 1, c = 1, v[1] = {0.1}, bad[1] = {NAN};
    aia_real buf[4];
    aia_lss l;
    AIA_CHECK_EQ_INT(aia_lss_set_delay(NULL, 1, 0, NULL, NULL, buf, 4, 0), AIA_ERR_NULL);
    memset(&l, 0, sizeof l);
    AIA_CHECK_EQ_INT(aia_lss_set_delay(&l, 1, 0, NULL, NULL, buf, 4, 0), AIA_ERR_STATE);
    AIA_CHECK_EQ_INT(aia_lss_init(&l, 1, &a, &b, &c, 0, NULL, 2), AIA_OK);
    AIA_CHECK_EQ_INT(aia_lss_set_delay(&l, 4, 0, NULL, NULL, buf, 4, 0), AIA_ERR_PLANT_DELAY);
    AIA_CHECK_EQ_INT(aia_lss_set_delay(&l, -1, 0, NULL, NULL, buf, 4, 0), AIA_ERR_PLANT_DELAY);
    AIA_CHECK_EQ_INT(aia_lss_set_delay(&l, 1, 2, NULL, NULL, buf, 4, 0), AIA_ERR_PLANT_DELAY);
    AIA_CHECK_EQ_INT(aia_lss_set_delay(&l, 1, 0, v, NULL, buf, 4, 0), AIA_ERR_PLANT_DELAY);
    AIA_CHECK_EQ_INT(aia_lss_set_delay(&l, 1, 0, v, bad, buf, 4, 0), AIA_ERR_PLANT_VALUE);
    AIA_CHECK_EQ_INT(aia_lss_set_delay(&l, 1, 0, NULL, NULL, buf, 4, NAN), AIA_ERR_PLANT_VALUE);
    AIA_CHECK_EQ_INT(aia_lss_set_delay(&l, 1, 0, NULL, NULL, NULL, 4, 0), AIA_ERR_NULL);
    AIA_CHECK_EQ_INT(l.delay_len, 0); /* nothing was changed */
    AIA_CHECK_EQ_INT(aia_lss_set_delay(&l, 3, 1, v, v, buf, 4, 2), AIA_OK);
    AIA_CHECK(buf[0] == 2 && buf[3] == 2);
    /* a struct whose delay fields were broken is refused by every entry point */
    l.delay_pos = 7;
    AIA_CHECK_EQ_INT(aia_lss_reset(&l), AIA_ERR_PLANT_DELAY);
    l.delay_pos = 0;
    AIA_CHECK_EQ_INT(aia_lss_set_delay(&l, 0, 0, NULL, NULL, NULL, 0, 0), AIA_OK); /* removed */
    AIA_CHECK_EQ_INT(l.delay_len, 0);
}

int main(void)
{
    AIA_RUN(test_exact);
    AIA_RUN(test_long);
    AIA_RUN(test_batch_bits);
    AIA_RUN(test_refusals);
    return AIA_TEST_END();
}
