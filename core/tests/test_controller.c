/*
 * Controller tests: hand-checked first samples of every controller, the
 * bit-exact equivalences (AIA eta = 0 == PI, nonlinear k_n = 0 == AIA eta = 1),
 * aia_cosh against libm, the nonlinear eta(e), validation and status messages,
 * anti-windup, leakage, dead-zone, slew, fault policies and the setters.
 *
 * The hand-checked cases all use dt = 1/4, kp = 2, ki = 1/2, kd = 1/4 and
 *   r = (1, 1, 2),  y = (0, 1/2, 3/4)  =>  e = (1, 1/2, 5/4),
 *   I = dt sum e = (1/4, 3/8, 11/16).
 * Every number in these cases is a short dyadic fraction, so the double AND
 * the float builds must reproduce them exactly (compared with ==), except
 * where a division by 3 or a cosh enters (compared with a tolerance).
 */
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "aia_test.h"

static const aia_real R3[3] = {1, 1, 2};
static const aia_real Y3[3] = {0, 0.5, 0.75};

static aia_ctrl_config hand_cfg(void)
{
    aia_ctrl_config cfg;
    aia_test_unit_pi(&cfg);
    cfg.dt = 0.25;
    cfg.kp = 2;
    cfg.ki = 0.5;
    cfg.kd = 0.25;
    return cfg;
}

/* Run the three hand samples; u[k] and the gains after each step. */
static void run3(const aia_ctrl_config *cfg, aia_ctrl *c, aia_real u[3], aia_real kp[3],
                 aia_real ki[3], aia_real kd[3])
{
    int k;
    AIA_CHECK_EQ_INT(aia_ctrl_init(c, cfg), AIA_OK);
    for (k = 0; k < 3; k++) {
        AIA_CHECK_EQ_INT(aia_ctrl_step(c, R3[k], Y3[k], &u[k]), AIA_OK);
        kp[k] = c->kp;
        ki[k] = c->ki;
        kd[k] = c->kd;
    }
}

static void test_hand_pi_pid(void)
{
    aia_ctrl_config cfg = hand_cfg();
    aia_ctrl c;
    aia_real u[3], kp[3], ki[3], kd[3];
    const double tol = AIA_TOL(1e-15, 1e-6);

    /* PI: u = 2 e + 0.5 I
     *   k=0: 2*1   + 0.5*1/4   = 2 + 1/8       = 17/8  = 2.125
     *   k=1: 2*1/2 + 0.5*3/8   = 1 + 3/16      = 19/16 = 1.1875
     *   k=2: 2*5/4 + 0.5*11/16 = 5/2 + 11/32   = 91/32 = 2.84375 */
    run3(&cfg, &c, u, kp, ki, kd);
    AIA_CHECK(u[0] == (aia_real)2.125);
    AIA_CHECK(u[1] == (aia_real)1.1875);
    AIA_CHECK(u[2] == (aia_real)2.84375);
    AIA_CHECK(c.kd == 0); /* kd is ignored by a PI */
    AIA_CHECK(c.integ == (aia_real)0.6875);
    AIA_CHECK(c.p_term == (aia_real)2.5 && c.i_term == (aia_real)0.34375);

    /* PID on measurement, tau = 0: v0 = 0 (no kick), v1 = -(1/2 - 0)/(1/4) = -2,
     * v2 = -(3/4 - 1/2)/(1/4) = -1; u = PI + 1/4 d
     *   k=0: 17/8 + 0            = 2.125
     *   k=1: 19/16 + 1/4*(-2)    = 11/16 = 0.6875
     *   k=2: 91/32 + 1/4*(-1)    = 83/32 = 2.59375 */
    cfg.deriv = AIA_DERIV_MEASUREMENT;
    run3(&cfg, &c, u, kp, ki, kd);
    AIA_CHECK(u[0] == (aia_real)2.125);
    AIA_CHECK(u[1] == (aia_real)0.6875);
    AIA_CHECK(u[2] == (aia_real)2.59375);
    AIA_CHECK(c.deriv == -1 && c.d_term == (aia_real)-0.25);

    /* PID on error: v1 = (1/2 - 1)/(1/4) = -2, v2 = (5/4 - 1/2)/(1/4) = +3
     * (the reference step r1 -> r2 = 2 kicks the derivative)
     *   k=0: 17/8;  k=1: 19/16 - 1/2 = 11/16;  k=2: 91/32 + 3/4 = 115/32 = 3.59375 */
    cfg.deriv = AIA_DERIV_ERROR;
    run3(&cfg, &c, u, kp, ki, kd);
    AIA_CHECK(u[0] == (aia_real)2.125);
    AIA_CHECK(u[1] == (aia_real)0.6875);
    AIA_CHECK(u[2] == (aia_real)3.59375);

    /* PID on measurement with filter tau = 1/4 (= dt):
     * d_k = (tau d_{k-1} + dt v_k)/(tau + dt) = (d_{k-1} + v_k)/2
     *   d0 = 0, d1 = (0 - 2)/2 = -1, d2 = (-1 - 1)/2 = -1
     *   u1 = 19/16 - 1/4 = 15/16 = 0.9375,  u2 = 91/32 - 1/4 = 83/32 */
    cfg.deriv = AIA_DERIV_MEASUREMENT;
    cfg.d_filter_tau = 0.25;
    run3(&cfg, &c, u, kp, ki, kd);
    AIA_CHECK(c.tau == (aia_real)0.25);
    AIA_CHECK(u[0] == (aia_real)2.125);
    AIA_CHECK(u[1] == (aia_real)0.9375);
    AIA_CHECK(u[2] == (aia_real)2.59375);

    /* PID on measurement with N = 1/4: tau = kd/(kp N) = (1/4)/(2 * 1/4) = 1/2
     * d_k = (1/2 d_{k-1} + 1/4 v_k)/(3/4)
     *   d1 = (0 + 1/4*(-2))/(3/4)       = -2/3
     *   d2 = (1/2*(-2/3) + 1/4*(-1))/(3/4) = (-1/3 - 1/4)*4/3 = -7/9
     *   u1 = 19/16 + 1/4*(-2/3) = 19/16 - 1/6 = 49/48  = 1.0208333...
     *   u2 = 91/32 + 1/4*(-7/9) = 91/32 - 7/36 = 763/288 = 2.6493055... */
    cfg.d_filter_tau = 0;
    cfg.d_filter_n = 0.25;
    run3(&cfg, &c, u, kp, ki, kd);
    AIA_CHECK(c.tau == (aia_real)0.5);
    AIA_CHECK(u[0] == (aia_real)2.125);
    AIA_CHECK_NEAR(u[1], 49.0 / 48.0, tol);
    AIA_CHECK_NEAR(u[2], 763.0 / 288.0, tol);
}

static void test_hand_aia(void)
{
    aia_ctrl_config cfg = hand_cfg();
    aia_ctrl c;
    aia_real u[3], kp[3], ki[3], kd[3];

    /* AIA PI, fixed eta = 1/2, reading SIGNAL (y_p = e, y_i = I):
     * K_{k+1} = K_k + dt eta e_k y
     *   k=0: u0 = 17/8.  g = 1/2*1 = 1/2
     *        kp1 = 2   + 1/4*1/2*1   = 17/8  = 2.125
     *        ki1 = 1/2 + 1/4*1/2*1/4 = 17/32 = 0.53125
     *   k=1: u1 = 17/8*1/2 + 17/32*3/8 = 17/16 + 51/256 = 323/256 = 1.26171875
     *        g = 1/2*1/2 = 1/4
     *        kp2 = 17/8  + 1/4*1/4*1/2 = 17/8 + 1/32   = 69/32  = 2.15625
     *        ki2 = 17/32 + 1/4*1/4*3/8 = 17/32 + 3/128 = 71/128 = 0.5546875
     *   k=2: u2 = 69/32*5/4 + 71/128*11/16 = 345/128 + 781/2048 = 6301/2048
     *        = 3.07666015625;  g = 1/2*5/4 = 5/8
     *        kp3 = 69/32 + 1/4*5/8*5/4 = 69/32 + 25/128 = 301/128 = 2.3515625
     *        ki3 = 71/128 + 1/4*5/8*11/16 = 71/128 + 55/512 = 339/512 = 0.662109375 */
    cfg.adapt = AIA_ADAPT_FIXED;
    cfg.eta = 0.5;
    cfg.reading = AIA_READING_SIGNAL;
    run3(&cfg, &c, u, kp, ki, kd);
    AIA_CHECK(u[0] == (aia_real)2.125 && u[1] == (aia_real)1.26171875 &&
              u[2] == (aia_real)3.07666015625);
    AIA_CHECK(kp[0] == (aia_real)2.125 && ki[0] == (aia_real)0.53125);
    AIA_CHECK(kp[1] == (aia_real)2.15625 && ki[1] == (aia_real)0.5546875);
    AIA_CHECK(kp[2] == (aia_real)2.3515625 && ki[2] == (aia_real)0.662109375);
    AIA_CHECK(c.eta == (aia_real)0.5);

    /* AIA PI, eta = 1/2, reading BRANCH (y_p = Kp e, y_i = Ki I):
     *   k=0: p = 2, i = 1/2*1/4 = 1/8, u0 = 17/8; g = 1/2
     *        kp1 = 2   + 1/4*1/2*2   = 9/4   = 2.25
     *        ki1 = 1/2 + 1/4*1/2*1/8 = 33/64 = 0.515625
     *   k=1: p = 9/4*1/2 = 9/8, i = 33/64*3/8 = 99/512, u1 = 675/512 = 1.318359375
     *        g = 1/4: kp2 = 9/4 + 1/16*9/8 = 297/128 = 2.3203125
     *                 ki2 = 33/64 + 1/16*99/512 = 4323/8192 = 0.5277099609375
     *   k=2: p = 297/128*5/4 = 1485/512, i = 4323/8192*11/16 = 47553/131072
     *        u2 = 380160/131072 + 47553/131072 = 427713/131072 = 3.263191223144531 */
    cfg.reading = AIA_READING_BRANCH;
    run3(&cfg, &c, u, kp, ki, kd);
    AIA_CHECK(u[0] == (aia_real)2.125 && u[1] == (aia_real)1.318359375);
    AIA_CHECK(u[2] == (aia_real)(427713.0 / 131072.0));
    AIA_CHECK(kp[0] == (aia_real)2.25 && ki[0] == (aia_real)0.515625);
    AIA_CHECK(kp[1] == (aia_real)2.3203125 && ki[1] == (aia_real)0.5277099609375);

    /* AIA PID on measurement, eta = 1/2, SIGNAL (y_d = d): d = (0, -2, -1)
     *   k=0: u0 = 17/8; kd1 = 1/4 + 1/4*1/2*0 = 1/4 (kp1, ki1 as AIA PI)
     *   k=1: u1 = 323/256 + 1/4*(-2) = 195/256 = 0.76171875
     *        kd2 = 1/4 + 1/4*1/4*(-2) = 1/8
     *   k=2: u2 = 6301/2048 + 1/8*(-1) = 6045/2048 = 2.95166015625
     *        kd3 = 1/8 + 1/4*5/8*(-1) = 1/8 - 5/32 = -1/32 */
    cfg.reading = AIA_READING_SIGNAL;
    cfg.deriv = AIA_DERIV_MEASUREMENT;
    run3(&cfg, &c, u, kp, ki, kd);
    AIA_CHECK(u[0] == (aia_real)2.125 && u[1] == (aia_real)0.76171875 &&
              u[2] == (aia_real)2.95166015625);
    AIA_CHECK(kd[0] == (aia_real)0.25 && kd[1] == (aia_real)0.125 &&
              kd[2] == (aia_real)-0.03125);
    AIA_CHECK(kp[2] == (aia_real)2.3515625 && ki[2] == (aia_real)0.662109375);
}

static void test_hand_nonlinear(void)
{
    aia_ctrl_config cfg = hand_cfg();
    aia_ctrl c;
    aia_real u[3];
    const double tol = AIA_TOL(1e-14, 2e-6);
    /* cosh(0.5) = 1.1276259652063807, cosh(0.5625) = 1.1624187408456108,
     * cosh(0.75) = 1.2946832846768448 */
    const double c050 = 1.1276259652063807, c05625 = 1.1624187408456108,
                 c075 = 1.2946832846768448;

    /* Nonlinear AIA PI, SIGNAL, k_n = 1, e_max = 9/16, clip AIA_CLIP_EMAX:
     *   k=0: e = 1 > 9/16 -> ebar = 0.5625, eta0 = cosh(0.5625) = 1.16241874
     *        kp1 = 2   + 1/4*eta0*1*1   = 2.29060468521140
     *        ki1 = 1/2 + 1/4*eta0*1*1/4 = 0.57265117130285
     *   k=1: e = 1/2 (inside), eta1 = cosh(0.5) = 1.12762597
     *        u1 = kp1*0.5 + ki1*0.375 = 1.14530234260570 + 0.21474418923857
     *           = 1.36004653184427
     *        kp2 = kp1 + 1/4*eta1*1/2*1/2 = 2.36108130803680
     *        ki2 = ki1 + 1/4*eta1*1/2*3/8 = 0.62550863842190
     *   k=2: e = 5/4 > 9/16 -> eta2 = cosh(0.5625)
     *        u2 = kp2*1.25 + ki2*0.6875 = 2.95135163504600 + 0.43003718891506
     *           = 3.38138882396106 */
    cfg.adapt = AIA_ADAPT_NONLINEAR;
    cfg.k_n = 1;
    cfg.e_max = 0.5625;
    cfg.clip_rule = AIA_CLIP_EMAX;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK_EQ_INT(aia_ctrl_step(&c, R3[0], Y3[0], &u[0]), AIA_OK);
    AIA_CHECK_NEAR(c.eta, c05625, tol);
    AIA_CHECK(c.flags & AIA_FLAG_ETA_CLIPPED);
    AIA_CHECK_NEAR(c.kp, 2.0 + 0.25 * c05625, tol);
    AIA_CHECK_NEAR(c.ki, 0.5 + 0.25 * c05625 * 0.25, tol);
    AIA_CHECK_EQ_INT(aia_ctrl_step(&c, R3[1], Y3[1], &u[1]), AIA_OK);
    AIA_CHECK_NEAR(c.eta, c050, tol);
    AIA_CHECK(!(c.flags & AIA_FLAG_ETA_CLIPPED));
    AIA_CHECK_EQ_INT(aia_ctrl_step(&c, R3[2], Y3[2], &u[2]), AIA_OK);
    AIA_CHECK(u[0] == (aia_real)2.125);
    AIA_CHECK_NEAR(u[1], 1.3600465318442705, tol);
    AIA_CHECK_NEAR(u[2], 3.3813888239610583, tol);

    /* Same with the paper's literal rule AIA_CLIP_SQRT_EMAX: outside the range
     * ebar = sqrt(9/16) = 3/4, so eta0 = eta2 = cosh(0.75) = 1.29468328
     *   kp1 = 2 + 1/4*eta0 = 2.32367082116921,  ki1 = 1/2 + eta0/16 = 0.58091770529230
     *   u1 = kp1/2 + ki1*3/8 = 1.16183541058461 + 0.21784413948461 = 1.37967955006922
     *   kp2 = kp1 + eta1/16 = 2.39414744399461, ki2 = ki1 + eta1*3/64 = 0.63377517241135
     *   u2 = kp2*5/4 + ki2*11/16 = 2.99268430499326 + 0.43572043103281 = 3.42840473602607 */
    cfg.clip_rule = AIA_CLIP_SQRT_EMAX;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK_EQ_INT(aia_ctrl_step(&c, R3[0], Y3[0], &u[0]), AIA_OK);
    AIA_CHECK_NEAR(c.eta, c075, tol);
    AIA_CHECK_NEAR(c.kp, 2.0 + 0.25 * c075, tol);
    AIA_CHECK_EQ_INT(aia_ctrl_step(&c, R3[1], Y3[1], &u[1]), AIA_OK);
    AIA_CHECK_EQ_INT(aia_ctrl_step(&c, R3[2], Y3[2], &u[2]), AIA_OK);
    AIA_CHECK_NEAR(c.eta, c075, tol);
    AIA_CHECK_NEAR(u[1], 1.3796795500692192, tol);
    AIA_CHECK_NEAR(u[2], 3.428404736026067, tol);
    AIA_CHECK_NEAR(c.kp, 2.39414744399461 + 0.25 * c075 * 1.25 * 1.25, tol);
}

/* ------------------------------------------------ bit-exact equivalences */

static void random_inputs(aia_rng *g, aia_real *r, aia_real *y, int n, int with_faults)
{
    int k;
    aia_real rr = 0;
    for (k = 0; k < n; k++) {
        if (aia_rng_unif(g) < 0.01) {
            rr = (aia_real)aia_rng_range(g, -10, 10);
        }
        r[k] = rr;
        y[k] = (aia_real)(rr * aia_rng_unif(g) + aia_rng_range(g, -0.5, 0.5));
        if (with_faults && aia_rng_unif(g) < 0.01) {
            y[k] = (aia_rng_unif(g) < 0.5) ? (aia_real)NAN : (aia_real)INFINITY;
        }
    }
}

static void run_seq(const aia_ctrl_config *cfg, const aia_real *r, const aia_real *y, int n,
                    aia_real *u)
{
    aia_ctrl c;
    int k;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, cfg), AIA_OK);
    for (k = 0; k < n; k++) {
        aia_status st = aia_ctrl_step(&c, r[k], y[k], &u[k]);
        if (st < 0) {
            AIA_CHECK_EQ_INT(st, AIA_OK);
            return;
        }
    }
}

#define NEQ 20000

static void test_equivalences(void)
{
    static aia_real r[NEQ], y[NEQ], ua[NEQ], ub[NEQ];
    aia_rng g;
    int trial;
    aia_rng_seed(&g, 7);
    for (trial = 0; trial < 24; trial++) {
        aia_ctrl_config a, b;
        aia_test_unit_pi(&a);
        a.dt = (aia_real)0.001;
        a.kp = (aia_real)aia_rng_range(&g, 0.1, 3);
        a.ki = (aia_real)aia_rng_range(&g, 0, 5);
        a.kd = (aia_real)aia_rng_range(&g, 0, 0.05);
        a.deriv = trial % 3;
        a.d_filter_tau = (trial & 1) ? (aia_real)0.01 : 0;
        a.reading = (trial / 3) % 2;
        if (trial >= 12) { /* safeguards on */
            a.u_min = -5;
            a.u_max = 5;
            a.antiwindup = trial % 3;
            a.slew_rate = 2000;
            a.i_term_max = 4;
            a.leakage = (aia_real)0.5;
            a.adapt_deadzone = (aia_real)0.05;
            a.kp_min = 0;
            a.kp_max = 10;
            a.fault_policy = trial % 2;
        }
        random_inputs(&g, r, y, NEQ, 1);

        /* AIA with eta = 0 is the PI/PID to the last bit */
        b = a;
        b.adapt = AIA_ADAPT_FIXED;
        b.eta = 0;
        run_seq(&a, r, y, NEQ, ua);
        run_seq(&b, r, y, NEQ, ub);
        AIA_CHECK_MSG(memcmp(ua, ub, sizeof ua) == 0, "eta = 0 vs fixed gains, trial %d", trial);

        /* nonlinear AIA with k_n = 0 is AIA with eta = 1 (cosh(0) == 1) */
        a.adapt = AIA_ADAPT_FIXED;
        a.eta = 1;
        b.adapt = AIA_ADAPT_NONLINEAR;
        b.k_n = 0;
        b.e_max = (aia_real)aia_rng_range(&g, 0.1, 3);
        b.clip_rule = trial % 2;
        run_seq(&a, r, y, NEQ, ua);
        run_seq(&b, r, y, NEQ, ub);
        AIA_CHECK_MSG(memcmp(ua, ub, sizeof ua) == 0, "k_n = 0 vs eta = 1, trial %d", trial);
    }
}

/* ----------------------------------------------------------------- cosh */

/* Distance in units in the last place between two finite aia_real. */
static double ulp_dist(aia_real a, aia_real b)
{
#if AIA_REAL_IS_FLOAT
    int32_t ia, ib;
    memcpy(&ia, &a, 4);
    memcpy(&ib, &b, 4);
    if (ia < 0) ia = INT32_MIN - ia;
    if (ib < 0) ib = INT32_MIN - ib;
    return fabs((double)ia - (double)ib);
#else
    int64_t ia, ib;
    memcpy(&ia, &a, 8);
    memcpy(&ib, &b, 8);
    if (ia < 0) ia = INT64_MIN - ia;
    if (ib < 0) ib = INT64_MIN - ib;
    return fabs((double)(ia - ib));
#endif
}

static aia_real libm_cosh(aia_real x)
{
#if AIA_REAL_IS_FLOAT
    return coshf(x);
#else
    return cosh(x);
#endif
}

static void test_cosh(void)
{
    const double xmax = AIA_REAL_IS_FLOAT ? 88.0 : 700.0;
    const long n = 2000000;
    double worst = 0, worst_x = 0;
    long i;
    aia_rng g;
    AIA_CHECK(aia_cosh(0) == 1);
    AIA_CHECK(aia_cosh(-(aia_real)0) == 1);
    AIA_CHECK(isnan(aia_cosh((aia_real)NAN)));
    AIA_CHECK(isfinite(aia_cosh((aia_real)INFINITY))); /* saturates, no overflow */
    /* dense uniform grid of [-xmax, xmax] */
    for (i = 0; i <= n; i++) {
        aia_real x = (aia_real)(-xmax + 2.0 * xmax * (double)i / (double)n);
        double d = ulp_dist(aia_cosh(x), libm_cosh(x));
        if (d > worst) {
            worst = d;
            worst_x = (double)x;
        }
    }
    /* and a log-spaced grid near 0 (where cosh - 1 ~ x^2/2) plus random points */
    for (i = 0; i < 200000; i++) {
        aia_real x = (aia_real)pow(10.0, -12.0 + 14.0 * (double)i / 200000.0);
        double d = ulp_dist(aia_cosh(x), libm_cosh(x));
        if (x > (aia_real)xmax) {
            break;
        }
        if (d > worst) {
            worst = d;
            worst_x = (double)x;
        }
        d = ulp_dist(aia_cosh(-x), libm_cosh(-x));
        if (d > worst) {
            worst = d;
            worst_x = -(double)x;
        }
    }
    aia_rng_seed(&g, 99);
    for (i = 0; i < 1000000; i++) {
        aia_real x = (aia_real)aia_rng_range(&g, -xmax, xmax);
        double d = ulp_dist(aia_cosh(x), libm_cosh(x));
        if (d > worst) {
            worst = d;
            worst_x = (double)x;
        }
    }
    printf("    aia_cosh: worst %.0f ulp vs libm at x = %.9g\n", worst, worst_x);
    AIA_CHECK_MSG(worst <= 2, "worst %.0f ulp at %.17g", worst, worst_x);
}

static void test_nonlinear_eta(void)
{
    const aia_real kn = (aia_real)0.7, em = (aia_real)2.5;
    aia_real below, above, jump_hi;
    /* eta(0) = cosh(0) = 1, even in e */
    AIA_CHECK(aia_nonlinear_eta(0, kn, em, AIA_CLIP_EMAX) == 1);
    AIA_CHECK(aia_nonlinear_eta(0, kn, em, AIA_CLIP_SQRT_EMAX) == 1);
    AIA_CHECK(aia_nonlinear_eta((aia_real)1.3, kn, em, AIA_CLIP_EMAX) ==
              aia_nonlinear_eta((aia_real)-1.3, kn, em, AIA_CLIP_EMAX));
    /* inside the range both rules are cosh(k_n e) */
    AIA_CHECK_NEAR(aia_nonlinear_eta(1, kn, em, AIA_CLIP_SQRT_EMAX), cosh(0.7), AIA_TOL(1e-15, 1e-6));
    /* AIA_CLIP_EMAX: continuous at e_max, constant cosh(k_n e_max) beyond */
    below = aia_nonlinear_eta(em, kn, em, AIA_CLIP_EMAX);
    above = aia_nonlinear_eta(em * (1 + 4 * (aia_real)(AIA_REAL_IS_FLOAT ? FLT_EPSILON : DBL_EPSILON)),
                              kn, em, AIA_CLIP_EMAX);
    AIA_CHECK(below == above);
    AIA_CHECK(aia_nonlinear_eta(100, kn, em, AIA_CLIP_EMAX) == below);
    AIA_CHECK(aia_nonlinear_eta(-100, kn, em, AIA_CLIP_EMAX) == below);
    AIA_CHECK_NEAR(below, cosh(0.7 * 2.5), AIA_TOL(1e-15, 1e-6));
    /* AIA_CLIP_SQRT_EMAX: jumps at e_max from cosh(k_n e_max) to cosh(k_n sqrt(e_max)) */
    jump_hi = aia_nonlinear_eta(em * (aia_real)1.0001, kn, em, AIA_CLIP_SQRT_EMAX);
    AIA_CHECK(aia_nonlinear_eta(em, kn, em, AIA_CLIP_SQRT_EMAX) == below);
    AIA_CHECK_NEAR(jump_hi, cosh(0.7 * sqrt(2.5)), AIA_TOL(1e-15, 1e-6));
    AIA_CHECK(below - jump_hi > (aia_real)0.5); /* 2.8964 -> 1.7553: a real jump */
    AIA_CHECK(aia_nonlinear_eta(-100, kn, em, AIA_CLIP_SQRT_EMAX) == jump_hi);
}

/* ----------------------------------------------------------- validation */

typedef void (*cfg_mut)(aia_ctrl_config *);
#define MUT(name, body) static void name(aia_ctrl_config *c) { body; }
MUT(m_dt0, c->dt = 0)
MUT(m_dtneg, c->dt = -1)
MUT(m_dtnan, c->dt = (aia_real)NAN)
MUT(m_dtinf, c->dt = (aia_real)INFINITY)
MUT(m_kpnan, c->kp = (aia_real)NAN)
MUT(m_kiinf, c->ki = (aia_real)INFINITY)
MUT(m_kdnan, c->kd = (aia_real)NAN)
MUT(m_deriv3, c->deriv = 3)
MUT(m_derivneg, c->deriv = -1)
MUT(m_taun, c->d_filter_tau = -1)
MUT(m_taunan, c->d_filter_tau = (aia_real)NAN)
MUT(m_nneg, c->d_filter_n = -1)
MUT(m_both, c->deriv = 1; c->d_filter_tau = (aia_real)0.1; c->d_filter_n = 10)
MUT(m_nkp0, c->deriv = 1; c->kd = 1; c->kp = 0; c->d_filter_n = 10)
MUT(m_nneg_tau, c->deriv = 2; c->kd = 1; c->kp = -1; c->kp_min = -2; c->d_filter_n = 10)
MUT(m_adapt, c->adapt = 3)
MUT(m_reading, c->reading = 2)
MUT(m_etaneg, c->eta = -1)
MUT(m_etanan, c->eta = (aia_real)NAN)
MUT(m_kninf, c->k_n = (aia_real)INFINITY)
MUT(m_emax0, c->e_max = 0)
MUT(m_emaxnan, c->e_max = (aia_real)NAN)
MUT(m_emaxinf, c->e_max = (aia_real)INFINITY)
MUT(m_clip, c->clip_rule = 2)
MUT(m_ueq, c->u_min = 1; c->u_max = 1)
MUT(m_urev, c->u_min = 2; c->u_max = 1)
MUT(m_unan, c->u_min = (aia_real)NAN)
MUT(m_uinf, c->u_min = (aia_real)INFINITY)
MUT(m_aw, c->antiwindup = 3)
MUT(m_awtt, c->aw_tt = -1)
MUT(m_awttinf, c->aw_tt = (aia_real)INFINITY)
MUT(m_slew0, c->slew_rate = 0)
MUT(m_slewnan, c->slew_rate = (aia_real)NAN)
MUT(m_itm0, c->i_term_max = 0)
MUT(m_itmneg, c->i_term_max = -1)
MUT(m_itmnan, c->i_term_max = (aia_real)NAN)
MUT(m_kpmin, c->kp_min = c->kp + 1)
MUT(m_kimax, c->ki = 1; c->ki_max = (aia_real)0.5)
MUT(m_kdnanb, c->kd_min = (aia_real)NAN)
MUT(m_kdrev, c->kd = 0; c->kd_min = 1; c->kd_max = -1)
MUT(m_leakneg, c->leakage = -1)
MUT(m_leakinf, c->leakage = (aia_real)INFINITY)
MUT(m_dzneg, c->adapt_deadzone = (aia_real)-0.1)
MUT(m_dznan, c->adapt_deadzone = (aia_real)NAN)
MUT(m_fp, c->fault_policy = 2)
MUT(m_usafe, c->u_safe = (aia_real)NAN)
MUT(m_uinit, c->u_initial = (aia_real)INFINITY)
MUT(m_usafe_out, c->fault_policy = AIA_FAULT_SAFE; c->u_min = 0; c->u_max = 1; c->u_safe = 2)

static void test_validation(void)
{
    static const struct {
        cfg_mut f;
        aia_status want;
        const char *name;
    } cases[] = {
        {m_dt0, AIA_ERR_DT, "dt 0"}, {m_dtneg, AIA_ERR_DT, "dt<0"},
        {m_dtnan, AIA_ERR_DT, "dt nan"}, {m_dtinf, AIA_ERR_DT, "dt inf"},
        {m_kpnan, AIA_ERR_GAIN, "kp"}, {m_kiinf, AIA_ERR_GAIN, "ki"},
        {m_kdnan, AIA_ERR_GAIN, "kd"}, {m_deriv3, AIA_ERR_STRUCTURE, "deriv 3"},
        {m_derivneg, AIA_ERR_STRUCTURE, "deriv -1"}, {m_taun, AIA_ERR_FILTER, "tau<0"},
        {m_taunan, AIA_ERR_FILTER, "tau nan"}, {m_nneg, AIA_ERR_FILTER, "N<0"},
        {m_both, AIA_ERR_FILTER, "tau and N"}, {m_nkp0, AIA_ERR_FILTER, "N with kp 0"},
        {m_nneg_tau, AIA_ERR_FILTER, "N gives tau<0"}, {m_adapt, AIA_ERR_ADAPT, "adapt"},
        {m_reading, AIA_ERR_ADAPT, "reading"}, {m_etaneg, AIA_ERR_ETA, "eta<0"},
        {m_etanan, AIA_ERR_ETA, "eta nan"}, {m_kninf, AIA_ERR_NONLINEAR, "k_n"},
        {m_emax0, AIA_ERR_NONLINEAR, "e_max 0"}, {m_emaxnan, AIA_ERR_NONLINEAR, "e_max nan"},
        {m_emaxinf, AIA_ERR_NONLINEAR, "e_max inf"}, {m_clip, AIA_ERR_NONLINEAR, "clip"},
        {m_ueq, AIA_ERR_OUTPUT_LIMITS, "u_min == u_max"},
        {m_urev, AIA_ERR_OUTPUT_LIMITS, "u_min > u_max"},
        {m_unan, AIA_ERR_OUTPUT_LIMITS, "u_min nan"}, {m_uinf, AIA_ERR_OUTPUT_LIMITS, "u_min +inf"},
        {m_aw, AIA_ERR_ANTIWINDUP, "aw"}, {m_awtt, AIA_ERR_ANTIWINDUP, "aw_tt<0"},
        {m_awttinf, AIA_ERR_ANTIWINDUP, "aw_tt inf"}, {m_slew0, AIA_ERR_SLEW, "slew 0"},
        {m_slewnan, AIA_ERR_SLEW, "slew nan"}, {m_itm0, AIA_ERR_INTEGRAL_LIMIT, "itm 0"},
        {m_itmneg, AIA_ERR_INTEGRAL_LIMIT, "itm<0"}, {m_itmnan, AIA_ERR_INTEGRAL_LIMIT, "itm nan"},
        {m_kpmin, AIA_ERR_GAIN_BOUNDS, "kp_min > kp"}, {m_kimax, AIA_ERR_GAIN_BOUNDS, "ki_max < ki"},
        {m_kdnanb, AIA_ERR_GAIN_BOUNDS, "kd_min nan"}, {m_kdrev, AIA_ERR_GAIN_BOUNDS, "kd bounds"},
        {m_leakneg, AIA_ERR_LEAKAGE, "leak<0"}, {m_leakinf, AIA_ERR_LEAKAGE, "leak inf"},
        {m_dzneg, AIA_ERR_DEADZONE, "dz<0"}, {m_dznan, AIA_ERR_DEADZONE, "dz nan"},
        {m_fp, AIA_ERR_FAULT_POLICY, "policy"}, {m_usafe, AIA_ERR_FAULT_POLICY, "u_safe nan"},
        {m_uinit, AIA_ERR_FAULT_POLICY, "u_initial inf"},
        {m_usafe_out, AIA_ERR_FAULT_POLICY, "u_safe outside limits"},
    };
    size_t i;
    aia_ctrl_config cfg;
    aia_ctrl c, before;
    aia_real u;
    int code;

    AIA_CHECK_EQ_INT(aia_ctrl_config_default(&cfg), AIA_OK);
    AIA_CHECK_EQ_INT(aia_ctrl_config_validate(&cfg), AIA_OK);
    AIA_CHECK_EQ_INT(aia_ctrl_config_default(NULL), AIA_ERR_NULL);
    AIA_CHECK_EQ_INT(aia_ctrl_config_validate(NULL), AIA_ERR_NULL);
    AIA_CHECK_EQ_INT(aia_ctrl_init(NULL, &cfg), AIA_ERR_NULL);
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, NULL), AIA_ERR_NULL);

    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        aia_test_unit_pi(&cfg);
        cases[i].f(&cfg);
        AIA_CHECK_MSG(aia_ctrl_config_validate(&cfg) == cases[i].want, "%s: got %d want %d",
                      cases[i].name, (int)aia_ctrl_config_validate(&cfg), (int)cases[i].want);
        /* init refuses with the same code and leaves c untouched */
        memset(&c, 0xA5, sizeof c);
        memcpy(&before, &c, sizeof c);
        AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), cases[i].want);
        AIA_CHECK(memcmp(&c, &before, sizeof c) == 0);
    }
    /* valid corner cases */
    aia_test_unit_pi(&cfg);
    cfg.u_min = 0; /* one-sided limit */
    AIA_CHECK_EQ_INT(aia_ctrl_config_validate(&cfg), AIA_OK);
    cfg.d_filter_n = 10; /* N ignored by a PI */
    cfg.kp = 0;
    AIA_CHECK_EQ_INT(aia_ctrl_config_validate(&cfg), AIA_OK);

    /* uninitialised / NULL objects */
    memset(&c, 0, sizeof c);
    AIA_CHECK_EQ_INT(aia_ctrl_step(&c, 0, 0, &u), AIA_ERR_STATE);
    AIA_CHECK_EQ_INT(aia_ctrl_reset(&c), AIA_ERR_STATE);
    AIA_CHECK_EQ_INT(aia_ctrl_set_gains(&c, 1, 0, 0), AIA_ERR_STATE);
    AIA_CHECK_EQ_INT(aia_ctrl_step(NULL, 0, 0, &u), AIA_ERR_NULL);
    aia_test_unit_pi(&cfg);
    aia_ctrl_init(&c, &cfg);
    AIA_CHECK_EQ_INT(aia_ctrl_step(&c, 0, 0, NULL), AIA_ERR_NULL);

    /* every code has a message, and the unknown ones too */
    for (code = -40; code <= 10; code++) {
        const char *m = aia_status_message((aia_status)code);
        AIA_CHECK(m != NULL && m[0] != '\0');
        if (code >= AIA_ERR_STATE && code <= AIA_WARN_DIVERGED) {
            AIA_CHECK_MSG(strcmp(m, "unknown status code") != 0, "code %d has no message", code);
        }
    }
    AIA_CHECK(strcmp(aia_version(), "0.1.0") == 0);
    AIA_CHECK(aia_real_size() == (int)sizeof(aia_real));
}

/* ----------------------------------------------------------- anti-windup */

/* PI kp = 1, ki = 10, dt = 1e-3, |u| <= 1.  Saturate with e = 5 for n_sat
 * samples, then e = -0.5; returns the number of samples of e = -0.5 until the
 * output leaves u_max (the "recovery" time). */
static long aw_recovery(int aw, aia_real tt, long n_sat, aia_ctrl *c_out)
{
    aia_ctrl_config cfg;
    aia_ctrl c;
    aia_real u;
    long k;
    aia_test_unit_pi(&cfg);
    cfg.kp = 1;
    cfg.ki = 10;
    cfg.u_min = -1;
    cfg.u_max = 1;
    cfg.antiwindup = aw;
    cfg.aw_tt = tt;
    aia_ctrl_init(&c, &cfg);
    for (k = 0; k < n_sat; k++) {
        aia_ctrl_step(&c, 5, 0, &u);
    }
    if (c_out) {
        *c_out = c;
    }
    for (k = 0; k < 100000; k++) {
        aia_ctrl_step(&c, 0, (aia_real)0.5, &u);
        if (u < 1) {
            return k;
        }
    }
    return k;
}

static void test_antiwindup(void)
{
    aia_ctrl_config cfg;
    aia_ctrl c;
    aia_real u;
    long k, rec_none, rec_cond, rec_bc1, rec_bc50;
    const double tol = AIA_TOL(1e-12, 2e-5);

    aia_test_unit_pi(&cfg);
    cfg.kp = 1;
    cfg.ki = 10;
    cfg.u_min = -1;
    cfg.u_max = 1;

    /* Conditional integration.  e = 5: I_0 = 0.005, u_unsat = 5 + 0.05 > 1 and
     * K_i e = 50 > 0 pushes further up -> I_0 = I_{-1} = 0, u_unsat = 5, u = 1.
     * The integral stays exactly 0 for as long as this lasts. */
    cfg.antiwindup = AIA_AW_CONDITIONAL;
    aia_ctrl_init(&c, &cfg);
    for (k = 0; k < 500; k++) {
        aia_ctrl_step(&c, 5, 0, &u);
        AIA_CHECK(u == 1 && c.integ == 0 && c.u_unsat == 5);
        AIA_CHECK(c.flags == (AIA_FLAG_SAT_HIGH | AIA_FLAG_INT_HELD));
    }
    /* e = -0.5: u_unsat = -0.5 + 10*(-0.0005) = -0.505, inside: integrates */
    aia_ctrl_step(&c, 0, (aia_real)0.5, &u);
    AIA_CHECK_NEAR(u, -0.505, tol);
    AIA_CHECK_NEAR(c.integ, -0.0005, tol);
    AIA_CHECK(c.flags == 0);
    /* saturated high but e < 0 pulls out of the limit: integration continues.
     * I = 0.5 (K_i I = 5) then e = -0.5: I = 0.4995, u_unsat = -0.5 + 4.995 */
    aia_ctrl_reset(&c);
    aia_ctrl_set_integral_term(&c, 5);
    aia_ctrl_step(&c, 0, (aia_real)0.5, &u);
    AIA_CHECK(u == 1 && (c.flags & AIA_FLAG_SAT_HIGH) && !(c.flags & AIA_FLAG_INT_HELD));
    AIA_CHECK_NEAR(c.integ, 0.4995, tol);
    AIA_CHECK_NEAR(c.u_unsat, 4.495, tol);

    /* conditional + integral limit: ki = 2, |K_i I| <= 1 (I <= 0.5), I = 0.5.
     * e = 1: I_k = 0.501 is clipped to 0.5 (INT_LIMIT), u_unsat = 1 + 1 = 2 >
     * u_max = 1.5 and pushing -> I_k = I_{k-1} = 0.5, which is not clipped:
     * the flags are SAT_HIGH | INT_HELD only. */
    cfg.ki = 2;
    cfg.i_term_max = 1;
    cfg.u_max = (aia_real)1.5;
    aia_ctrl_init(&c, &cfg);
    aia_ctrl_set_integral_term(&c, 1);
    aia_ctrl_step(&c, 1, 0, &u);
    AIA_CHECK(u == (aia_real)1.5 && c.integ == (aia_real)0.5);
    AIA_CHECK(c.flags == (AIA_FLAG_SAT_HIGH | AIA_FLAG_INT_HELD));
    cfg.ki = 10;
    cfg.i_term_max = (aia_real)INFINITY;
    cfg.u_max = 1;

    /* Back-calculation with T_t = dt (aw_tt = 0), e = 5:
     *   k=0: I = 0.005, u_unsat = 5 + 0.05 = 5.05, u = 1,
     *        I += dt (1 - 5.05)/(10 dt) = 0.005 - 0.405 = -0.4
     *   k=1: I = -0.4 + 0.005 = -0.395, u_unsat = 5 - 3.95 = 1.05, u = 1,
     *        I += (1 - 1.05)/10 = -0.395 - 0.005 = -0.4
     * and so on: I settles at -0.4 and u_unsat at 1.05 from k = 1 on. */
    cfg.antiwindup = AIA_AW_BACKCALC;
    aia_ctrl_init(&c, &cfg);
    aia_ctrl_step(&c, 5, 0, &u);
    AIA_CHECK(u == 1);
    AIA_CHECK_NEAR(c.u_unsat, 5.05, tol);
    AIA_CHECK_NEAR(c.integ, -0.4, tol);
    for (k = 1; k < 300; k++) {
        aia_ctrl_step(&c, 5, 0, &u);
        AIA_CHECK(u == 1);
        AIA_CHECK_NEAR(c.u_unsat, 1.05, tol);
        AIA_CHECK_NEAR(c.integ, -0.4, tol);
        AIA_CHECK_NEAR(c.i_term, -3.95, tol);
    }
    /* back-calculation with adaptation uses K_i of this sample and step 8 sees
     * the corrected I: AIA SIGNAL eta = 0.1, same first sample:
     *   I = 0.005 -> corrected -0.4;  g = 0.1*5 = 0.5
     *   kp1 = 1 + 1e-3*0.5*5 = 1.0025;  ki1 = 10 + 1e-3*0.5*(-0.4) = 9.9998 */
    cfg.adapt = AIA_ADAPT_FIXED;
    cfg.eta = (aia_real)0.1;
    aia_ctrl_init(&c, &cfg);
    aia_ctrl_step(&c, 5, 0, &u);
    AIA_CHECK_NEAR(c.integ, -0.4, tol);
    AIA_CHECK_NEAR(c.kp, 1.0025, tol);
    AIA_CHECK_NEAR(c.ki, 9.9998, tol);
    cfg.adapt = AIA_ADAPT_NONE;

    /* Recovery after 1000 saturated samples, then e = -0.5 (sample j = 0, 1, ...).
     * AW_NONE: I = 1000 * 5 * 1e-3 = 5, then I_j = 5 - 0.0005 (j + 1) and the
     * output leaves u_max when u_unsat = -0.5 + 10 I_j < 1, i.e. I_j < 0.15,
     * j + 1 > 4.85/0.0005 = 9700: j = 9700 (+-1 for the rounding of the sums). */
    rec_none = aw_recovery(AIA_AW_NONE, 0, 1000, &c);
    AIA_CHECK_NEAR(c.integ, 5.0, AIA_TOL(1e-12, 1e-4));
    rec_cond = aw_recovery(AIA_AW_CONDITIONAL, 0, 1000, NULL);
    rec_bc1 = aw_recovery(AIA_AW_BACKCALC, 0, 1000, NULL);
    rec_bc50 = aw_recovery(AIA_AW_BACKCALC, (aia_real)0.05, 1000, NULL);
    printf("    recovery samples: none %ld, conditional %ld, backcalc Tt=dt %ld, Tt=50dt %ld\n",
           rec_none, rec_cond, rec_bc1, rec_bc50);
    AIA_CHECK(rec_none >= 9699 && rec_none <= 9701);
    AIA_CHECK(rec_cond == 0); /* I = 0: u_unsat = -0.505 at once */
    AIA_CHECK(rec_bc1 == 0);  /* I = -0.4: u_unsat = -0.5 - 4.005 at once */
    AIA_CHECK(rec_bc50 < rec_none / 10);
}

/* --------------------------------------------------- leakage, dead-zone */

static void test_leakage_deadzone(void)
{
    aia_ctrl_config cfg;
    aia_ctrl c;
    aia_real u, kp_rec, ki_rec, q;
    const aia_real lam = 2, dt = (aia_real)0.01;
    int k, exact = 1;

    aia_test_unit_pi(&cfg);
    cfg.dt = dt;
    cfg.kp = 1;
    cfg.ki = (aia_real)0.5;
    cfg.adapt = AIA_ADAPT_FIXED;
    cfg.eta = (aia_real)0.3;
    cfg.leakage = lam;
    aia_ctrl_init(&c, &cfg);
    AIA_CHECK_EQ_INT(aia_ctrl_set_gains(&c, 3, 2, 0), AIA_OK);
    /* e = 0 (r = y = 3): K_{k+1} - K0 = (1 - dt lambda)(K_k - K0) = 0.98^k (K - K0) */
    kp_rec = 3;
    ki_rec = 2;
    q = 1 - dt * lam;
    for (k = 1; k <= 300; k++) {
        aia_ctrl_step(&c, 3, 3, &u);
        /* the recurrence as the code evaluates it: bit for bit */
        kp_rec = kp_rec + dt * ((aia_real)0 - lam * (kp_rec - 1));
        ki_rec = ki_rec + dt * ((aia_real)0 - lam * (ki_rec - (aia_real)0.5));
        exact = exact && c.kp == kp_rec && c.ki == ki_rec;
        AIA_CHECK_NEAR(c.kp - 1, 2.0 * pow((double)q, k), AIA_TOL(1e-13, 1e-5));
        AIA_CHECK_NEAR(c.ki - 0.5, 1.5 * pow((double)q, k), AIA_TOL(1e-13, 1e-5));
    }
    AIA_CHECK(exact);
    AIA_CHECK(u == 0);

    /* dead-zone 0.5: |e| = 0.3 <= 0.5 gives no gradient step */
    cfg.leakage = 0;
    cfg.adapt_deadzone = (aia_real)0.5;
    aia_ctrl_init(&c, &cfg);
    for (k = 0; k < 200; k++) {
        aia_ctrl_step(&c, 1, (aia_real)0.7, &u);
        AIA_CHECK(c.flags & AIA_FLAG_DEADZONE);
    }
    AIA_CHECK(c.kp == 1 && c.ki == (aia_real)0.5);
    /* |e| = 0.5 is still inside (<=), 0.6 is outside */
    aia_ctrl_step(&c, 1, (aia_real)0.5, &u);
    AIA_CHECK(c.kp == 1);
    aia_ctrl_step(&c, 1, (aia_real)0.4, &u);
    AIA_CHECK(!(c.flags & AIA_FLAG_DEADZONE));
    AIA_CHECK(c.kp > 1);

    /* gain bounds: kp_max = 1.001 is reached and held */
    cfg.adapt_deadzone = 0;
    cfg.kp_max = (aia_real)1.001;
    aia_ctrl_init(&c, &cfg);
    for (k = 0; k < 100; k++) {
        aia_ctrl_step(&c, 10, 0, &u);
    }
    AIA_CHECK(c.kp == (aia_real)1.001 && (c.flags & AIA_FLAG_GAIN_BOUND));
}

/* ------------------------------------------------------ slew, i_term_max */

static void test_slew_itm(void)
{
    aia_ctrl_config cfg;
    aia_ctrl c;
    aia_real u;
    int k;
    aia_test_unit_pi(&cfg);
    cfg.dt = (aia_real)0.001;
    cfg.kp = 1;
    cfg.slew_rate = 100; /* 0.1 a sample */
    cfg.u_initial = (aia_real)0.25;
    aia_ctrl_init(&c, &cfg);
    /* e = 5: u = 0.35, 0.45, ... then 5 after 48 samples (0.25 + 48*0.1 = 5.05) */
    for (k = 0; k < 47; k++) {
        aia_ctrl_step(&c, 5, 0, &u);
        AIA_CHECK_NEAR(u, 0.25 + 0.1 * (k + 1), AIA_TOL(1e-12, 1e-5));
        AIA_CHECK(c.flags & AIA_FLAG_SLEW);
    }
    aia_ctrl_step(&c, 5, 0, &u);
    AIA_CHECK(u == 5 && !(c.flags & AIA_FLAG_SLEW));

    /* |K_i I| <= i_term_max: ki = 2, limit 1 -> I clipped at 0.5 */
    aia_test_unit_pi(&cfg);
    cfg.ki = 2;
    cfg.i_term_max = 1;
    aia_ctrl_init(&c, &cfg);
    for (k = 0; k < 1000; k++) {
        aia_ctrl_step(&c, 1, 0, &u);
    }
    AIA_CHECK(c.integ == (aia_real)0.5 && c.i_term == 1 && (c.flags & AIA_FLAG_INT_LIMIT));
    AIA_CHECK(u == 2); /* kp e + 1 */
}

/* ------------------------------------------------------------ faults */

static void test_faults(void)
{
    aia_ctrl_config cfg;
    aia_ctrl a, b, ac, bc;
    aia_real ua, ub;
    int policy, k;
    for (policy = 0; policy < 2; policy++) {
        aia_test_unit_pi(&cfg);
        cfg.kp = (aia_real)0.8;
        cfg.ki = 3;
        cfg.kd = (aia_real)0.01;
        cfg.deriv = AIA_DERIV_MEASUREMENT;
        cfg.adapt = AIA_ADAPT_NONLINEAR;
        cfg.k_n = (aia_real)0.5;
        cfg.slew_rate = 500;
        cfg.u_min = -2;
        cfg.u_max = 2;
        cfg.fault_policy = policy;
        cfg.u_safe = (aia_real)-0.5;
        aia_ctrl_init(&a, &cfg);
        aia_ctrl_init(&b, &cfg);
        for (k = 0; k < 50; k++) {
            aia_real y = (aia_real)(0.02 * k);
            aia_ctrl_step(&a, 1, y, &ua);
            aia_ctrl_step(&b, 1, y, &ub);
        }
        /* a sees NaN, +Inf and -Inf in y, then in r */
        AIA_CHECK_EQ_INT(aia_ctrl_step(&a, 1, (aia_real)NAN, &ua), AIA_WARN_NONFINITE_INPUT);
        AIA_CHECK(ua == (policy == AIA_FAULT_SAFE ? cfg.u_safe : ub));
        AIA_CHECK(a.flags == AIA_FLAG_FAULT);
        AIA_CHECK_EQ_INT(aia_ctrl_step(&a, 1, (aia_real)INFINITY, &ua), AIA_WARN_NONFINITE_INPUT);
        AIA_CHECK_EQ_INT(aia_ctrl_step(&a, (aia_real)-INFINITY, 0, &ua), AIA_WARN_NONFINITE_INPUT);
        AIA_CHECK(ua == (policy == AIA_FAULT_SAFE ? cfg.u_safe : ub));
        AIA_CHECK(a.n_faults == 3 && a.n_steps == 50);
        /* the next finite samples continue as if nothing had happened */
        for (k = 50; k < 100; k++) {
            aia_real y = (aia_real)(0.02 * k);
            aia_ctrl_step(&a, 1, y, &ua);
            aia_ctrl_step(&b, 1, y, &ub);
            AIA_CHECK(aia_test_same_bits(ua, ub));
        }
        memcpy(&ac, &a, sizeof a);
        memcpy(&bc, &b, sizeof b);
        ac.n_faults = bc.n_faults = 0;
        AIA_CHECK(memcmp(&ac, &bc, sizeof ac) == 0);
    }
}

/* ------------------------------------------------------------ setters */

static void test_setters(void)
{
    aia_ctrl_config cfg;
    aia_ctrl c;
    aia_real u, u2;
    aia_test_unit_pi(&cfg);
    cfg.kp = 1;
    cfg.ki = 2;
    cfg.ki_max = 10;
    aia_ctrl_init(&c, &cfg);
    aia_ctrl_step(&c, 1, 0, &u);
    /* bumpless: K_i I is kept when ki changes */
    AIA_CHECK_EQ_INT(aia_ctrl_set_gains(&c, 1, 4, 0), AIA_OK);
    AIA_CHECK_NEAR(c.ki * c.integ, 2 * 0.001, AIA_TOL(1e-15, 1e-7));
    AIA_CHECK_EQ_INT(aia_ctrl_set_gains(&c, 1, 20, 0), AIA_ERR_GAIN_BOUNDS);
    AIA_CHECK_EQ_INT(aia_ctrl_set_gains(&c, (aia_real)NAN, 1, 0), AIA_ERR_GAIN);
    AIA_CHECK_EQ_INT(aia_ctrl_set_integral_term(&c, 3), AIA_OK);
    AIA_CHECK_NEAR(c.integ, 0.75, 1e-15);
    aia_ctrl_step(&c, 0, 0, &u); /* e = 0: u = K_i I = 3 */
    AIA_CHECK_NEAR(u, 3, 1e-15);
    AIA_CHECK_EQ_INT(aia_ctrl_set_last_output(&c, (aia_real)NAN), AIA_ERR_GAIN);
    AIA_CHECK_EQ_INT(aia_ctrl_set_last_output(&c, 7), AIA_OK);
    AIA_CHECK(c.u == 7);
    /* reset restores the initial gains and clears the history */
    aia_ctrl_reset(&c);
    AIA_CHECK(c.kp == 1 && c.ki == 2 && c.integ == 0 && c.n_steps == 0 && c.u == 0);
    aia_ctrl_step(&c, 1, 0, &u2);
    AIA_CHECK(u2 == (aia_real)(1 + 2 * (aia_real)0.001));
}

/* ------------------------------------------------- positioning features */

/* u of one sample */
static aia_real pos_step(aia_ctrl *c, aia_real r, aia_real y)
{
    aia_real u = 0;
    AIA_CHECK_EQ_INT(aia_ctrl_step(c, r, y, &u), AIA_OK);
    return u;
}

static void test_positioning_hand(void)
{
    aia_ctrl_config cfg;
    aia_ctrl c;
    aia_real u;
    int k;

    /* reference rate limit: dt = 0.01, r_rate = 10 -> 0.1 per sample from y_0 */
    aia_test_unit_pi(&cfg);
    cfg.dt = (aia_real)0.01;
    cfg.kp = 2;
    cfg.r_rate = 10;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    for (k = 1; k <= 12; k++) {
        const double rf = k <= 10 ? 0.1 * k : 1.0;
        u = pos_step(&c, 1, 0);
        AIA_CHECK_NEAR(c.r_f, rf, AIA_TOL(1e-14, 1e-6));
        AIA_CHECK_NEAR(u, 2 * rf, AIA_TOL(1e-14, 1e-6));
    }
    /* it starts from the first measurement, and limits downward too */
    AIA_CHECK_EQ_INT(aia_ctrl_reset(&c), AIA_OK);
    u = pos_step(&c, 0, 5);
    AIA_CHECK_NEAR(c.r_f, 4.9, AIA_TOL(1e-14, 1e-6));
    AIA_CHECK_NEAR(u, 2 * (4.9 - 5), AIA_TOL(1e-13, 1e-5));

    /* dead-band 0.5, exit 1.0: kp = 2, ki = 1, dt = 0.1 */
    aia_test_unit_pi(&cfg);
    cfg.dt = (aia_real)0.1;
    cfg.kp = 2;
    cfg.ki = 1;
    cfg.band = (aia_real)0.5;
    cfg.band_exit = 1;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    u = pos_step(&c, 2, 0); /* e = 2, outside: I = 0.2, u = 4 + 0.2 */
    AIA_CHECK_NEAR(u, 4.2, AIA_TOL(1e-14, 1e-6));
    AIA_CHECK(!(c.flags & AIA_FLAG_BAND) && c.in_band == 0);
    u = pos_step(&c, 2, (aia_real)1.6); /* e = 0.4 <= 0.5: enter, I held, no P: u = Ki I */
    AIA_CHECK_NEAR(u, 0.2, AIA_TOL(1e-14, 1e-6));
    AIA_CHECK((c.flags & AIA_FLAG_BAND) && c.in_band == 1);
    AIA_CHECK_NEAR(c.integ, 0.2, AIA_TOL(1e-15, 1e-7));
    u = pos_step(&c, 2, (aia_real)1.2); /* e = 0.8 <= exit 1.0: stays held */
    AIA_CHECK_NEAR(u, 0.2, AIA_TOL(1e-14, 1e-6));
    AIA_CHECK(c.in_band == 1);
    u = pos_step(&c, 2, (aia_real)0.8); /* e = 1.2 > 1.0: leaves; I = 0.32, u = 2.4 + 0.32 */
    AIA_CHECK_NEAR(u, 2.72, AIA_TOL(1e-14, 1e-6));
    AIA_CHECK(c.in_band == 0 && !(c.flags & AIA_FLAG_BAND));
    u = pos_step(&c, 2, (aia_real)1.2); /* e = 0.8 > band 0.5: not re-entered; I = 0.4, u = 1.6 + 0.4 */
    AIA_CHECK_NEAR(u, 2.0, AIA_TOL(1e-14, 1e-6));
    AIA_CHECK(c.in_band == 0);
    /* a fault does not change the hold state */
    u = pos_step(&c, 2, (aia_real)1.7);
    AIA_CHECK(c.in_band == 1);
    AIA_CHECK_EQ_INT(aia_ctrl_step(&c, 2, (aia_real)NAN, &u), AIA_WARN_NONFINITE_INPUT);
    AIA_CHECK(c.in_band == 1);

    /* the band is entered only once the rate-limited reference has arrived */
    cfg.dt = (aia_real)0.125;
    cfg.r_rate = 2; /* 0.25 per sample, exact in binary */
    cfg.ki = 0;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    u = pos_step(&c, 1, 0); /* r' = 0.25, e = 0.25 <= band but r' != r */
    AIA_CHECK(c.in_band == 0);
    AIA_CHECK(u == (aia_real)0.5);
    for (k = 2; k <= 5; k++) {
        u = pos_step(&c, 1, (aia_real)(0.25 * (k - 1)));
        AIA_CHECK(c.in_band == (k >= 4));
    }

    /* dead-zone compensation 20: u = kp e + sign(u) 20, 0 stays 0, limits after */
    aia_test_unit_pi(&cfg);
    cfg.dt = (aia_real)0.01;
    cfg.kp = 1;
    cfg.u_dz = 20;
    cfg.u_min = -100;
    cfg.u_max = 100;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK_NEAR(pos_step(&c, 3, 0), 23.0, 1e-12);
    AIA_CHECK_NEAR(pos_step(&c, -2, 0), -22.0, 1e-12);
    AIA_CHECK(pos_step(&c, 0, 0) == 0);
    AIA_CHECK(pos_step(&c, 90, 0) == 100 && (c.flags & AIA_FLAG_SAT_HIGH));
    /* not in the band: band 0.5, e = 0.3 gives exactly 0 (no P, no offset) */
    cfg.band = (aia_real)0.5;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK(pos_step(&c, (aia_real)0.3, 0) == 0);
    AIA_CHECK(pos_step(&c, 3, 0) == 23); /* left the band (exit = band) */
    /* conditional anti-windup recomputes the compensated output: kp = ki = dt = 1,
     * u_max = 50, e = 40: 40 + 40 + 20 = 100 clipped, so the integration is undone
     * and 40 + 0 + 20 = 60 is clipped to 50 with I = 0 */
    aia_test_unit_pi(&cfg);
    cfg.dt = 1;
    cfg.kp = 1;
    cfg.ki = 1;
    cfg.u_dz = 20;
    cfg.u_min = -50;
    cfg.u_max = 50;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    u = pos_step(&c, 40, 0);
    AIA_CHECK(u == 50 && c.integ == 0 && (c.flags & AIA_FLAG_INT_HELD));
    AIA_CHECK_NEAR(c.u_unsat, 60.0, 1e-12);

    /* no gradient step in the band */
    aia_test_unit_pi(&cfg);
    cfg.dt = (aia_real)0.01;
    cfg.kp = 1;
    cfg.ki = (aia_real)0.5;
    cfg.adapt = AIA_ADAPT_FIXED;
    cfg.eta = (aia_real)0.3;
    cfg.band = 1;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    for (k = 0; k < 50; k++) {
        pos_step(&c, 1, (aia_real)0.5);
    }
    AIA_CHECK(c.kp == 1 && c.ki == (aia_real)0.5 && c.in_band == 1);

    /* validation */
    aia_test_unit_pi(&cfg);
    cfg.r_rate = 0;
    AIA_CHECK_EQ_INT(aia_ctrl_config_validate(&cfg), AIA_ERR_POSITIONING);
    cfg.r_rate = (aia_real)NAN;
    AIA_CHECK_EQ_INT(aia_ctrl_config_validate(&cfg), AIA_ERR_POSITIONING);
    aia_test_unit_pi(&cfg);
    cfg.band = -1;
    AIA_CHECK_EQ_INT(aia_ctrl_config_validate(&cfg), AIA_ERR_POSITIONING);
    aia_test_unit_pi(&cfg);
    cfg.band_exit = (aia_real)NAN;
    AIA_CHECK_EQ_INT(aia_ctrl_config_validate(&cfg), AIA_ERR_POSITIONING);
    aia_test_unit_pi(&cfg);
    cfg.u_dz = (aia_real)INFINITY;
    AIA_CHECK_EQ_INT(aia_ctrl_config_validate(&cfg), AIA_ERR_POSITIONING);
    aia_test_unit_pi(&cfg);
    AIA_CHECK(cfg.r_rate == (aia_real)INFINITY && cfg.band == 0 && cfg.band_exit == 0 && cfg.u_dz == 0);
}

/* The whole-stroke features by hand: usable stroke, braking near the ends, hold retry. */
static void test_stroke_hand(void)
{
    aia_ctrl_config cfg;
    aia_ctrl c;
    aia_real u;
    int k;
    const char *bad = NULL;

    /* usable stroke [2, 198]: kp = 1, no integral; the reference is clipped */
    aia_test_unit_pi(&cfg);
    cfg.kp = 1;
    cfg.ki = 0;
    cfg.r_min = 2;
    cfg.r_max = 198;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK(pos_step(&c, 0, 10) == -8);     /* r = 0 -> 2 */
    AIA_CHECK(pos_step(&c, 250, 190) == 8);   /* r = 250 -> 198 */
    AIA_CHECK(pos_step(&c, 100, 90) == 10);   /* inside: unchanged */
    AIA_CHECK_EQ_INT(aia_ctrl_step(&c, (aia_real)NAN, 90, &u), AIA_WARN_NONFINITE_INPUT);
    /* an infinite reference is a fault (step 1 comes before the clip of 1a), not a drive to the
     * end of the stroke: the command held (found by fuzz_controller, 2026-12-25) */
    AIA_CHECK_EQ_INT(aia_ctrl_step(&c, (aia_real)INFINITY, 90, &u), AIA_WARN_NONFINITE_INPUT);
    AIA_CHECK(u == 10 && (c.flags & AIA_FLAG_FAULT));
    AIA_CHECK_EQ_INT(aia_ctrl_step(&c, (aia_real)-INFINITY, 90, &u), AIA_WARN_NONFINITE_INPUT);
    AIA_CHECK(u == 10);
    AIA_CHECK(pos_step(&c, 100, 90) == 10);   /* and the next finite sample as before */

    /* braking: zone 5 mm, |u| towards the near end <= 30, limits +-100 */
    cfg.kp = 10;
    cfg.u_min = -100;
    cfg.u_max = 100;
    cfg.cap_zone = 5;
    cfg.cap_u = 30;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK(pos_step(&c, 2, 20) == -100);   /* y = 20 >= 2 + 5: full command */
    AIA_CHECK(pos_step(&c, 2, 6) == -30 && (c.flags & AIA_FLAG_SAT_LOW)); /* y = 6 < 7: -40 -> -30 */
    AIA_CHECK(pos_step(&c, 20, 6) == 100);    /* away from the end: not limited */
    AIA_CHECK(pos_step(&c, 198, 195) == 30);  /* y = 195 > 193: 30 */
    AIA_CHECK(pos_step(&c, 150, 195) == -100);

    /* hold retry: band 0.5, exit 10, retry after 0.25 s at dt = 0.1 (2.5 samples -> the 3rd) */
    aia_test_unit_pi(&cfg);
    cfg.dt = (aia_real)0.1;
    cfg.kp = 2;
    cfg.ki = 0;
    cfg.band = (aia_real)0.5;
    cfg.band_exit = 10;
    cfg.band_retry = (aia_real)0.25;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK(pos_step(&c, 0, 0) == 0 && c.in_band == 1);
    for (k = 1; k <= 2; k++) {                /* a load step pushes the piston to 3 */
        AIA_CHECK(pos_step(&c, 0, 3) == 0 && c.in_band == 1);
        AIA_CHECK_NEAR(c.hold_t, 0.1 * k, AIA_TOL(1e-15, 1e-7));
    }
    u = pos_step(&c, 0, 3);                   /* 0.3 s > 0.25 s: the hold is left */
    AIA_CHECK(u == -6 && c.in_band == 0 && c.hold_t == 0);
    AIA_CHECK(pos_step(&c, 0, (aia_real)0.25) == 0 && c.in_band == 1); /* back in the band */
    AIA_CHECK(pos_step(&c, 0, 1) == 0 && c.in_band == 1);
    AIA_CHECK(pos_step(&c, 0, (aia_real)0.2) == 0 && c.hold_t == 0);   /* back within band: timer cleared */
    /* without the retry the same sequence stays held */
    cfg.band_retry = 0;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    pos_step(&c, 0, 0);
    for (k = 0; k < 20; k++) {
        AIA_CHECK(pos_step(&c, 0, 3) == 0 && c.in_band == 1);
    }

    /* near a cap (cap_band 1.5 in a 5 mm zone before r_max = 198): short of the target by <= 1.5 towards
     * the cap is held, not restarted; beyond the target (e < 0) or further short, the band rules */
    aia_test_unit_pi(&cfg);
    cfg.kp = 10;
    cfg.ki = 0;
    cfg.r_min = 2;
    cfg.r_max = 198;
    cfg.cap_zone = 5;
    cfg.cap_u = 100;
    cfg.band = (aia_real)0.25;
    cfg.cap_band = (aia_real)1.5;
    cfg.band_retry = (aia_real)0.002;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK(pos_step(&c, 197, 150) == 470 && c.in_band == 0); /* outside the zone */
    AIA_CHECK(pos_step(&c, 197, (aia_real)195.75) == 0 && c.in_band == 1); /* 1.25 short, in the zone: held */
    for (k = 0; k < 5; k++) { /* no retry towards the cap */
        AIA_CHECK(pos_step(&c, 197, (aia_real)195.75) == 0 && c.in_band == 1 && c.hold_t == 0);
    }
    AIA_CHECK(pos_step(&c, 197, (aia_real)197.5) == -5 && c.in_band == 0); /* 0.5 beyond: band 0.25 rules */
    AIA_CHECK(pos_step(&c, 197, 195) == 20 && c.in_band == 0);  /* 2 short: > cap_band */
    AIA_CHECK(pos_step(&c, 4, (aia_real)5.5) == 0 && c.in_band == 1); /* the low end: 1.5 short towards it */
    cfg.cap_band = 0;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK(pos_step(&c, 197, (aia_real)195.75) == (aia_real)12.5 && c.in_band == 0);
    aia_test_unit_pi(&cfg);
    cfg.cap_band = -1;
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "cap_band") == 0);

    /* validation names the field */
    aia_test_unit_pi(&cfg);
    cfg.r_min = 5;
    cfg.r_max = 4;
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "r_max") == 0);
    aia_test_unit_pi(&cfg);
    cfg.r_min = (aia_real)NAN;
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "r_min") == 0);
    aia_test_unit_pi(&cfg);
    cfg.cap_zone = -1;
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "cap_zone") == 0);
    aia_test_unit_pi(&cfg);
    cfg.cap_u = (aia_real)INFINITY;
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "cap_u") == 0);
    aia_test_unit_pi(&cfg);
    cfg.band_retry = -0.5;
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "band_retry") == 0);
}

/* Gains scheduled on the position (kp_far, kd_far) and the Coulomb feed-forward (u_ff), by hand. */
/* The landing law (step 5d), sample by sample by hand: dt 1 s, PWM period 2 samples,
 * speed filter v_k = (v_{k-1} + y_k - y_{k-1}) / 2 (land_tau_v 1 s). */
static void test_landing_hand(void)
{
    aia_ctrl_config cfg;
    aia_ctrl c;
    const char *bad = NULL;
    const aia_real tol = AIA_TOL(1e-12, 1e-5);
    int k;
    aia_test_unit_pi(&cfg);
    cfg.dt = cfg.land_pwm = cfg.land_tau_v = cfg.land_wait = 1; /* the PWM period is set below */
    cfg.kp = cfg.r_min = cfg.land_taux_pos = cfg.land_back = cfg.land_retry = cfg.land_stay = 0;
    cfg.r_max = cfg.u_max = 100;
    cfg.u_min = -100;
    cfg.band_exit = (aia_real)0.5;
    {   /* zone 5, slide 40 / 30, overrun 0.5 s (up) and 0.25 + 0.01 (y - r_min) s (down), pulse gains
         * 0.1 / 0.05 per command unit, PWM period 2 samples, at rest below 0.5 per s */
        aia_real *const f[] = {&cfg.land_zone, &cfg.land_u_pos, &cfg.land_u_neg, &cfg.land_tau_pos,
                               &cfg.land_tau_neg, &cfg.land_taux_neg, &cfg.land_pulse_pos,
                               &cfg.land_pulse_neg, &cfg.land_pwm, &cfg.land_still};
        static const double v[] = {5, 40, 30, 0.5, 0.25, 0.01, 0.1, 0.05, 2, 0.5};
        for (k = 0; k < (int)(sizeof v / sizeof v[0]); k++) {
            *f[k] = (aia_real)v[k];
        }
    }
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK(pos_step(&c, 20, 0) == 100);                   /* e 20 > land_zone: full command */
    AIA_CHECK(c.land.mode == AIA_LAND_MOVE && c.land.side == -1);
    AIA_CHECK(pos_step(&c, 20, 10) == 100);                  /* v 5, phase 1 */
    /* phase 0, e 4 inside the zone: o = 5.5 * 0.5 = 2.75, q = 1.25 <= 0.1 * 40: last pulse 12.5 */
    AIA_CHECK_NEAR(pos_step(&c, 20, 16), 12.5, tol);
    AIA_CHECK(c.land.mode == AIA_LAND_CUT);
    AIA_CHECK_NEAR(pos_step(&c, 20, 18), 12.5, tol);         /* phase 1: the pulse's period */
    AIA_CHECK(pos_step(&c, 20, 19) == 0);                    /* phase 0: settle */
    AIA_CHECK(c.land.mode == AIA_LAND_SETTLE);
    AIA_CHECK(pos_step(&c, 20, (aia_real)19.5) == 0);        /* v 1.4375: moving */
    AIA_CHECK(pos_step(&c, 20, (aia_real)19.6) == 0);        /* v 0.769 */
    AIA_CHECK(pos_step(&c, 20, (aia_real)19.6) == 0);        /* v 0.384: at rest, t 1 */
    AIA_CHECK(c.land.mode == AIA_LAND_SETTLE && c.land.t == 1);
    AIA_CHECK(pos_step(&c, 20, (aia_real)19.6) == 0);        /* t 2 > land_wait: held */
    AIA_CHECK(c.land.mode == AIA_LAND_HOLD);
    AIA_CHECK(pos_step(&c, 20, (aia_real)19.6) == 0);        /* |e| 0.4 <= band_exit: held, t 1 */
    /* a disturbance (|e| 2 > 0.5 after 2 s held): a direct approach at phase 0 with v < 0: o = 0,
     * q = 2: last pulse 20 */
    AIA_CHECK_NEAR(pos_step(&c, 20, 18), 20, tol);
    AIA_CHECK(c.land.mode == AIA_LAND_CUT && c.land.dist == 1);
    /* a first approach shorter than land_back backs off (on the side the step comes from) */
    cfg.land_back = 6;
    cfg.land_stay = 1;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK(pos_step(&c, 50, 48) == -100);                 /* |e| 2 < 6: back off to 44, full down */
    AIA_CHECK(c.land.aim == 44);
    AIA_CHECK(pos_step(&c, 50, 46) == -100);                 /* v -1, o = 1 * (0.25 + 0.46): 2 > 0.71 */
    AIA_CHECK(pos_step(&c, 50, (aia_real)44.5) == 0);        /* v -1.25, o = 1.25 * 0.695 >= 0.5: wait */
    AIA_CHECK(c.land.mode == AIA_LAND_WAIT);
    AIA_CHECK(pos_step(&c, 50, (aia_real)44.5) == 0);        /* v -0.625: moving */
    AIA_CHECK(pos_step(&c, 50, (aia_real)44.5) == 0);        /* at rest, t 1 */
    AIA_CHECK(pos_step(&c, 50, (aia_real)44.5) == 0);        /* t 2: towards the target */
    AIA_CHECK(c.land.mode == AIA_LAND_MOVE && c.land.aim == 50);
    AIA_CHECK(pos_step(&c, 50, (aia_real)44.5) == 100);      /* e 5.5 > land_zone: full up */
    /* no room to back off (within 2 land_stay of the target, r_max - land_stay = 99): an error
     * below land_stay is held, without a move */
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK(pos_step(&c, 99, (aia_real)99.5) == 0);
    AIA_CHECK(c.land.mode == AIA_LAND_HOLD);
    /* off (land_zone 0): the other land_* fields change nothing, bit for bit */
    {
        aia_ctrl a, b;
        aia_ctrl_config ca = cfg, cb = cfg;
        ca.land_zone = 0;
        cb.land_zone = 0;
        cb.land_u_pos = 1;
        cb.land_pwm = 7;
        cb.land_back = 0;
        ca.kp = cb.kp = 2;
        AIA_CHECK_EQ_INT(aia_ctrl_init(&a, &ca), AIA_OK);
        AIA_CHECK_EQ_INT(aia_ctrl_init(&b, &cb), AIA_OK);
        for (k = 0; k < 20; k++) {
            const aia_real y = (aia_real)(3 * k % 17);
            AIA_CHECK(pos_step(&a, 10, y) == pos_step(&b, 10, y));
        }
    }
    /* the PI part overflows where the landing law replaces it (the integral of a huge error): a
     * fault, the state kept, not an infinite integral under a finite command (found by
     * fuzz_controller, 2026-12-25) */
    {
        aia_ctrl_config co = cfg;
        const aia_real big = sizeof(aia_real) == sizeof(float) ? (aia_real)FLT_MAX : (aia_real)DBL_MAX;
        aia_real u = 0;
        co.ki = 1;
        co.dt = co.land_pwm = co.land_tau_v = co.land_wait = 1000;
        AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &co), AIA_OK);
        (void)pos_step(&c, 50, 40);
        {
            const aia_ctrl before = c;
            AIA_CHECK_EQ_INT(aia_ctrl_step(&c, 50, -big, &u), AIA_WARN_NONFINITE_INPUT);
            AIA_CHECK(u == before.u && c.integ == before.integ && c.land.v == before.land.v);
            AIA_CHECK(isfinite(c.integ) && isfinite(c.e) && (c.flags & AIA_FLAG_FAULT));
        }
    }
    /* validation: a finite stroke and finite output limits when on, > 0 pulse gains and period */
    {
        aia_ctrl_config bad_cfg[4];
        static const char *const names[4] = {"land_zone", "land_zone", "land_pulse_neg", "land_pwm"};
        for (k = 0; k < 4; k++) {
            bad_cfg[k] = cfg;
        }
        bad_cfg[0].u_max = (aia_real)INFINITY;
        bad_cfg[1].r_min = -(aia_real)INFINITY;
        bad_cfg[2].land_pulse_neg = 0;
        bad_cfg[3].land_pwm = 0;
        AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_OK);
        for (k = 0; k < 4; k++) {
            AIA_CHECK_EQ_INT(aia_ctrl_config_check(&bad_cfg[k], &bad), AIA_ERR_POSITIONING);
            AIA_CHECK_MSG(bad != NULL && strcmp(bad, names[k]) == 0, "%s", names[k]);
        }
    }
}

static void test_schedule_hand(void)
{
    aia_ctrl_config cfg;
    aia_ctrl c;
    const char *bad = NULL;
    aia_real u;
    /* P only, kp 2, stroke [0, 100], kp_far 3: factor 1 at y <= 0, 2 at y = 50, 3 at y >= 100 */
    aia_test_unit_pi(&cfg);
    cfg.kp = 2;
    cfg.ki = 0;
    cfg.r_min = 0;
    cfg.r_max = 100;
    cfg.kp_far = 3;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK(pos_step(&c, 1, 0) == 2);                 /* e 1, factor 1 */
    AIA_CHECK(pos_step(&c, 51, 50) == 4);               /* e 1, factor 2 */
    AIA_CHECK_NEAR(pos_step(&c, 100, 99), 5.96, AIA_TOL(1e-14, 1e-6)); /* e 1, factor 1 + 2 * 0.99 */
    AIA_CHECK_NEAR(c.p_term, 5.96, AIA_TOL(1e-14, 1e-6));
    AIA_CHECK(pos_step(&c, 100, 150) == -300);          /* beyond r_max: factor 3 (r clipped to 100: e -50) */
    AIA_CHECK(pos_step(&c, 1, -20) == 42);              /* below r_min: factor 1 */
    /* kd_far: PID with only the derivative (kd 1 s, dt 1 s, no filter): d = -(y_k - y_{k-1}) */
    aia_test_unit_pi(&cfg);
    cfg.dt = 1;
    cfg.kp = 0;
    cfg.ki = 0;
    cfg.kd = 1;
    cfg.deriv = AIA_DERIV_MEASUREMENT;
    cfg.r_min = 0;
    cfg.r_max = 100;
    cfg.kd_far = (aia_real)0.5;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK(pos_step(&c, 0, 10) == 0);                /* first sample: no derivative */
    u = pos_step(&c, 0, 20);                            /* d = -10, factor 1 - 0.5 * 0.2 = 0.9 */
    AIA_CHECK_NEAR(u, -9, AIA_TOL(1e-14, 1e-6));
    AIA_CHECK_NEAR(c.d_term, -9, AIA_TOL(1e-14, 1e-6));
    /* off (1) is the unscheduled controller, bit for bit, and needs no stroke */
    cfg.kd_far = 1;
    cfg.r_min = -INFINITY;
    cfg.r_max = INFINITY;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    pos_step(&c, 0, 10);
    AIA_CHECK(pos_step(&c, 0, 20) == -10);
    /* validation: > 0, finite, and a finite stroke when on */
    cfg.kp_far = 2;
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "kp_far") == 0);
    cfg.kp_far = 1;
    cfg.kd_far = 2;
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "kd_far") == 0);
    cfg.r_min = 0;
    cfg.r_max = 1;
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_OK);
    cfg.kd_far = 0;
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "kd_far") == 0);
    cfg.kd_far = 1;
    cfg.kp_far = (aia_real)INFINITY;
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "kp_far") == 0);

    /* u_ff: sign(e) u_ff outside the band, after the dead-zone compensation; not while held */
    aia_test_unit_pi(&cfg);
    cfg.kp = 2;
    cfg.ki = 0;
    cfg.u_ff = 15;
    cfg.band = (aia_real)0.5;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK(pos_step(&c, 3, 0) == 21);                /* 2 * 3 + 15 */
    AIA_CHECK(pos_step(&c, 0, 2) == -19);               /* -4 - 15 */
    AIA_CHECK(pos_step(&c, 0, (aia_real)0.25) == 0 && c.in_band == 1); /* held: nothing added */
    cfg.band = 0;
    cfg.u_dz = 5;
    cfg.kd = 1;
    cfg.deriv = AIA_DERIV_MEASUREMENT;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
    AIA_CHECK(pos_step(&c, 0, 0) == 0);                 /* e = 0 and u = 0: nothing added */
    u = pos_step(&c, 1, -1);   /* e 2, d = 1000 (dt 1 ms): 4 + 1000 = 1004, + u_dz 5, + u_ff 15 */
    AIA_CHECK_NEAR(u, 1024, AIA_TOL(1e-9, 1e-2));
    u = pos_step(&c, 1, 3);    /* e -2, d -4000: -4 - 4000 - 5 - 15 */
    AIA_CHECK_NEAR(u, -4024, AIA_TOL(1e-9, 1e-2));
    /* the feed-forward follows e, the dead-zone compensation the sign of 2 e + d */
    u = pos_step(&c, 10, (aia_real)2.99);  /* e 7.01, d = 10: 14.02 + 10 + 5 + 15 */
    AIA_CHECK_NEAR(u, 44.02, AIA_TOL(1e-9, 1e-3));
    u = pos_step(&c, (aia_real)2.98, (aia_real)2.97); /* e 0.01 > 0, d = 20: 0.02 + 20 + 5 + 15 */
    AIA_CHECK_NEAR(u, 40.02, AIA_TOL(1e-9, 1e-3));
    u = pos_step(&c, (aia_real)3.01, (aia_real)3.02); /* e -0.01, d = -50: -0.02 - 50 - 5 - 15 */
    AIA_CHECK_NEAR(u, -70.02, AIA_TOL(1e-9, 1e-3));
    aia_test_unit_pi(&cfg);
    cfg.u_ff = -1;
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_ERR_POSITIONING);
    AIA_CHECK(bad != NULL && strcmp(bad, "u_ff") == 0);
}

/* A feature that never acts is an exact no-op: outputs and gains bit-identical to the
 * configuration without it, for every controller family (random r, y sequences). */
static void test_positioning_noop(void)
{
    aia_rng g;
    int trial, k;
    aia_rng_seed(&g, 77);
    for (trial = 0; trial < 24; trial++) {
        aia_ctrl_config a, b;
        aia_ctrl ca, cb;
        aia_real ua[300], ub[300], ka[300], kb[300];
        aia_test_unit_pi(&a);
        a.dt = (aia_real)0.01;
        a.kp = (aia_real)(1 + 3 * aia_rng_unif(&g));
        a.ki = (aia_real)(2 * aia_rng_unif(&g));
        a.kd = (aia_real)(0.1 * aia_rng_unif(&g));
        a.deriv = trial % 3;
        a.adapt = (trial / 3) % 3;
        a.eta = (aia_real)0.05;
        a.k_n = (aia_real)0.2;
        a.e_max = 3;
        if (trial % 2) {
            a.u_min = -5;
            a.u_max = 5;
        }
        b = a;
        switch (trial % 4) {
        case 0: b.r_rate = (aia_real)1e30; break;   /* never limits */
        case 1: b.band = (aia_real)1e-30; break;    /* |e| never that small */
        case 2: b.band = (aia_real)1e-30; b.band_exit = (aia_real)1e-29; break;
        default: b.r_rate = (aia_real)1e30; b.band = (aia_real)1e-30; break;
        }
        AIA_CHECK_EQ_INT(aia_ctrl_init(&ca, &a), AIA_OK);
        AIA_CHECK_EQ_INT(aia_ctrl_init(&cb, &b), AIA_OK);
        for (k = 0; k < 300; k++) {
            const aia_real r = (aia_real)(k < 100 ? 1.0 : -0.5);
            const aia_real y = (aia_real)(0.3 + 2 * aia_rng_unif(&g));
            aia_ctrl_step(&ca, r, y, &ua[k]);
            aia_ctrl_step(&cb, r, y, &ub[k]);
            ka[k] = ca.kp;
            kb[k] = cb.kp;
        }
        AIA_CHECK_MSG(memcmp(ua, ub, sizeof ua) == 0 && memcmp(ka, kb, sizeof ka) == 0,
                      "inactive positioning feature changed the law, trial %d", trial);
    }
}

/* aia_sim_run (controller state in locals) equals aia_ctrl_step + the plant, bit for bit,
 * with every positioning feature on. */
static void test_positioning_sim(void)
{
    static const aia_real A[4] = {1.0, 0.01, 0.0, 0.95};
    static const aia_real B[2] = {0.0, 0.01};
    static const aia_real C[2] = {1.0, 0.0};
    static const aia_real x0[2] = {0, 0};
    enum { NS = 1500 };
    static aia_real r[NS], ys[NS], us[NS], um[NS];
    aia_ctrl_config cfg;
    aia_ctrl c1, c2;
    aia_lss l1, l2;
    aia_plant p1, p2;
    aia_sim_opts o;
    aia_trace tr;
    aia_summary sum;
    int k, same = 1, held = 0;
    aia_test_unit_pi(&cfg);
    cfg.dt = (aia_real)0.01;
    cfg.kp = 3;
    cfg.ki = (aia_real)0.5;
    cfg.kd = (aia_real)0.2;
    cfg.deriv = AIA_DERIV_MEASUREMENT;
    cfg.d_filter_tau = (aia_real)0.02;
    cfg.u_min = -4;
    cfg.u_max = 4;
    cfg.r_rate = 2;
    cfg.band = (aia_real)0.01;
    cfg.band_exit = (aia_real)0.05;
    cfg.u_dz = (aia_real)0.3;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c1, &cfg), AIA_OK);
    c2 = c1;
    AIA_CHECK_EQ_INT(aia_lss_init(&l1, 2, A, B, C, 0, x0, 1), AIA_OK);
    l2 = l1;
    AIA_CHECK_EQ_INT(aia_plant_from_lss(&p1, &l1), AIA_OK);
    AIA_CHECK_EQ_INT(aia_plant_from_lss(&p2, &l2), AIA_OK);
    for (k = 0; k < NS; k++) {
        r[k] = (aia_real)(k < NS / 2 ? 1.0 : 0.25);
    }
    aia_sim_opts_default(&o, NS, cfg.dt);
    memset(&tr, 0, sizeof tr);
    tr.y = ys;
    tr.u = us;
    AIA_CHECK_EQ_INT(aia_sim_run(&c1, &p1, &o, r, &tr, &sum), AIA_OK);
    for (k = 0; k < NS; k++) {
        aia_real y;
        AIA_CHECK_EQ_INT(aia_plant_output(&p2, c2.u, &y), AIA_OK);
        aia_ctrl_step(&c2, r[k], y, &um[k]);
        same = same && aia_test_same_bits(y, ys[k]);
        held += (c2.flags & AIA_FLAG_BAND) != 0;
        AIA_CHECK_EQ_INT(aia_plant_advance(&p2, um[k], cfg.dt), AIA_OK);
    }
    AIA_CHECK(same && memcmp(us, um, sizeof us) == 0);
    AIA_CHECK(c1.r_f == c2.r_f && c1.in_band == c2.in_band && c1.integ == c2.integ);
    AIA_CHECK(held > 0); /* the band acted */
}

/* ------------------------------------------- schema: field table, names, presets */

static int field_index(const char *name)
{
    int i;
    const char *n, *e;
    for (i = 0; i < AIA_CTRL_N_FIELDS; i++) {
        if (aia_ctrl_config_field(i, &n, &e) == AIA_OK && strcmp(n, name) == 0) {
            return i;
        }
    }
    return -1;
}

static void test_schema(void)
{
    static const struct {
        cfg_mut f;
        const char *field;
    } named[] = {
        {m_dt0, "dt"}, {m_kiinf, "ki"}, {m_kdnan, "kd"}, {m_deriv3, "deriv"}, {m_taun, "d_filter_tau"},
        {m_both, "d_filter_n"}, {m_nkp0, "d_filter_n"}, {m_reading, "reading"}, {m_etaneg, "eta"},
        {m_emax0, "e_max"}, {m_clip, "clip_rule"}, {m_ueq, "u_max"}, {m_unan, "u_min"},
        {m_aw, "antiwindup"}, {m_awtt, "aw_tt"}, {m_slew0, "slew_rate"}, {m_itm0, "i_term_max"},
        {m_kpmin, "kp_min"}, {m_kimax, "ki_max"}, {m_kdnanb, "kd_min"}, {m_leakneg, "leakage"},
        {m_dzneg, "adapt_deadzone"}, {m_fp, "fault_policy"}, {m_uinit, "u_initial"},
        {m_usafe_out, "u_safe"},
    };
    aia_ctrl_config cfg, def;
    const char *bad = "x", *name, *etype;
    size_t i;
    int j, n_enum = 0;

    /* the check names the field, with the status of aia_ctrl_config_validate */
    for (i = 0; i < sizeof named / sizeof named[0]; i++) {
        aia_ctrl_config_default(&cfg);
        named[i].f(&cfg);
        AIA_CHECK(aia_ctrl_config_check(&cfg, &bad) == aia_ctrl_config_validate(&cfg));
        AIA_CHECK(aia_ctrl_config_explain(&cfg, &name, &etype) == aia_ctrl_config_validate(&cfg));
        AIA_CHECK(name == bad && etype != NULL && etype[0] != '\0'); /* etype: the reason here */
        AIA_CHECK_MSG(bad != NULL && strcmp(bad, named[i].field) == 0, "got %s want %s",
                      bad ? bad : "NULL", named[i].field);
        AIA_CHECK(field_index(bad) >= 0 || strcmp(bad, "dt") == 0);
    }
    aia_ctrl_config_default(&cfg);
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(&cfg, &bad), AIA_OK);
    AIA_CHECK(bad == NULL);
    AIA_CHECK_EQ_INT(aia_ctrl_config_check(NULL, &bad), AIA_ERR_NULL);

    /* field table: every name once, enum types known, the index range enforced */
    for (j = 0; j < AIA_CTRL_N_FIELDS; j++) {
        AIA_CHECK_EQ_INT(aia_ctrl_config_field(j, &name, &etype), AIA_OK);
        AIA_CHECK(field_index(name) == j);
        n_enum += etype != NULL;
    }
    AIA_CHECK_EQ_INT(n_enum, 6);
    AIA_CHECK_EQ_INT(aia_ctrl_config_field(AIA_CTRL_N_FIELDS, &name, &etype), AIA_ERR_FIELD_INDEX);
    AIA_CHECK(name == NULL && etype == NULL);
    AIA_CHECK_EQ_INT(aia_ctrl_config_field(-1, &name, &etype), AIA_ERR_FIELD_INDEX);
    AIA_CHECK_EQ_INT(aia_ctrl_config_field(0, NULL, &etype), AIA_ERR_NULL);
    /* every field has its documentation (D("...") of the X-macro), a sentence */
    for (j = 0; j < AIA_CTRL_N_FIELDS; j++) {
        const char *doc = NULL;
        AIA_CHECK_EQ_INT(aia_ctrl_config_field_doc(j, &doc), AIA_OK);
        AIA_CHECK(doc != NULL && strlen(doc) > 10 && doc[strlen(doc) - 1] == '.');
    }
    {
        const char *doc = "x";
        AIA_CHECK_EQ_INT(aia_ctrl_config_field_doc(AIA_CTRL_N_FIELDS, &doc), AIA_ERR_FIELD_INDEX);
        AIA_CHECK(doc == NULL);
        AIA_CHECK_EQ_INT(aia_ctrl_config_field_doc(0, NULL), AIA_ERR_NULL);
    }

    /* defaults: the paper's PI; the presets are valid and differ from it only where stated */
    aia_ctrl_config_default(&def);
    AIA_CHECK(def.kp == 27 && def.ki == (aia_real)3.5 && def.dt == (aia_real)0.001);
    AIA_CHECK(def.deriv == AIA_DERIV_NONE && def.adapt == AIA_ADAPT_NONE && isinf(def.u_max));
    AIA_CHECK_EQ_INT(aia_ctrl_config_preset(&cfg, AIA_CTRL_PRESET_PI), AIA_OK);
    AIA_CHECK(memcmp(&cfg, &def, sizeof cfg) == 0);
    for (j = AIA_CTRL_PRESET_PI; j <= AIA_CTRL_PRESET_NONLINEAR_AIA; j++) {
        AIA_CHECK_EQ_INT(aia_ctrl_config_preset(&cfg, j), AIA_OK);
        AIA_CHECK_EQ_INT(aia_ctrl_config_validate(&cfg), AIA_OK);
        AIA_CHECK(cfg.kp == def.kp && cfg.ki == def.ki && cfg.u_min == def.u_min);
    }
    aia_ctrl_config_preset(&cfg, AIA_CTRL_PRESET_PID);
    AIA_CHECK(cfg.deriv == AIA_DERIV_MEASUREMENT && cfg.adapt == AIA_ADAPT_NONE);
    aia_ctrl_config_preset(&cfg, AIA_CTRL_PRESET_AIA);
    AIA_CHECK(cfg.adapt == AIA_ADAPT_FIXED && cfg.eta == (aia_real)0.01 && cfg.reading == AIA_READING_BRANCH);
    aia_ctrl_config_preset(&cfg, AIA_CTRL_PRESET_NONLINEAR_AIA);
    AIA_CHECK(cfg.adapt == AIA_ADAPT_NONLINEAR && cfg.k_n == (aia_real)0.02 && cfg.e_max == 50);
    AIA_CHECK_EQ_INT(aia_ctrl_config_preset(&cfg, 4), AIA_ERR_ADAPT);
    AIA_CHECK_EQ_INT(aia_ctrl_config_preset(&cfg, -1), AIA_ERR_ADAPT);
    AIA_CHECK_EQ_INT(aia_ctrl_config_preset(NULL, 0), AIA_ERR_NULL);
}

int main(void)
{
    AIA_RUN(test_hand_pi_pid);
    AIA_RUN(test_hand_aia);
    AIA_RUN(test_hand_nonlinear);
    AIA_RUN(test_equivalences);
    AIA_RUN(test_cosh);
    AIA_RUN(test_nonlinear_eta);
    AIA_RUN(test_validation);
    AIA_RUN(test_schema);
    AIA_RUN(test_antiwindup);
    AIA_RUN(test_leakage_deadzone);
    AIA_RUN(test_slew_itm);
    AIA_RUN(test_faults);
    AIA_RUN(test_setters);
    AIA_RUN(test_positioning_hand);
    AIA_RUN(test_stroke_hand);
    AIA_RUN(test_schedule_hand);
    AIA_RUN(test_landing_hand);
    AIA_RUN(test_positioning_noop);
    AIA_RUN(test_positioning_sim);
    return AIA_TEST_END();
}
