/*
 * Simulator tests: a linear closed loop against the exact discrete closed-loop
 * response computed independently (augmented state-space matrix iterated in
 * long double), the summary figures against sums computed here from the trace,
 * aia_sim_batch against aia_sim_run (bit for bit, with shared and per-run
 * options and references), the sensor (quantisation, delay, seeded noise),
 * divergence detection, faults in the reference and the plant/sim validation.
 */
#include <float.h>
#include <stddef.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "aia_test.h"

#define N 3000

/* Second-order discrete plant (forward-Euler image of 1/(s^2 + 1.4 s + 1) at
 * h = 0.01 s; any stable 2x2 system would do).  D != 0 in the second case
 * makes the plant biproper: y_k = C x_k + D u_{k-1}. */
static const aia_real A2[4] = {1.0, 0.01, -0.01, 0.986};
static const aia_real B2[2] = {0.00005, 0.01};
static const aia_real C2a[2] = {1.0, 0.0};
static const aia_real C2b[2] = {1.0, 0.5};

static void make_lss_plant(aia_plant *p, const aia_real *C, aia_real D, const aia_real *x0)
{
    aia_lss l;
    AIA_CHECK_EQ_INT(aia_lss_init(&l, 2, A2, B2, C, D, x0, 1), AIA_OK);
    AIA_CHECK_EQ_INT(aia_plant_from_lss(p, &l), AIA_OK);
}

typedef struct {
    aia_real y[N], ym[N], u[N], kp[N], ki[N], kd[N], eta[N], it[N];
    unsigned int flags[N];
} trace_buf;

static void trace_bind(aia_trace *t, trace_buf *b)
{
    t->y = b->y;
    t->ym = b->ym;
    t->u = b->u;
    t->kp = b->kp;
    t->ki = b->ki;
    t->kd = b->kd;
    t->eta = b->eta;
    t->i_term = b->it;
    t->flags = b->flags;
}

static void pi_config(aia_ctrl_config *cfg, aia_real dt, aia_real kp, aia_real ki)
{
    aia_test_unit_pi(cfg);
    cfg->dt = dt;
    cfg->kp = kp;
    cfg->ki = ki;
}

/* cfg on the plant above with output C, D and x0 over r (N samples, step from
 * y_initial = 0); every signal into tb */
static void run_traced(const aia_ctrl_config *cfg, const aia_real *C, aia_real D, const aia_real *x0,
                       const aia_real *r, trace_buf *tb, aia_summary *s)
{
    aia_ctrl c;
    aia_plant p;
    aia_sim_opts o;
    aia_trace tr;
    AIA_CHECK_EQ_INT(aia_ctrl_init(&c, cfg), AIA_OK);
    make_lss_plant(&p, C, D, x0);
    aia_sim_opts_default(&o, N, cfg->dt);
    o.y_initial = 0;
    trace_bind(&tr, tb);
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, &tr, s), AIA_OK);
}

/* The exact closed loop of a PI (no safeguards) on the plant above.
 * Augmented state z_k = [x_k (2); I_{k-1}; u_{k-1}], a = kp + ki dt:
 *   y_k = C x_k + D u_{k-1},  e_k = r_k - y_k,
 *   I_k = I_{k-1} + dt e_k,   u_k = kp e_k + ki I_k = a e_k + ki I_{k-1},
 *   x_{k+1} = A x_k + B u_k
 * =>  z_{k+1} = M z_k + Nv r_k with
 *   M = [ A - a B C   ki B   -a D B ]      Nv = [ a B ]
 *       [ -dt C       1      -dt D  ]           [ dt  ]
 *       [ -a C        ki     -a D   ]           [ a   ]
 * and y_k = [C 0 D] z_k, u_k = z_{k+1}[3]. */
static void exact_closed_loop(const aia_real *Cp, double D, double kp, double ki, double dt,
                              const double *x0, double u_init, const aia_real *r, long double *y,
                              long double *u)
{
    long double M[4][4], Nv[4], z[4], zn[4];
    long double a = (long double)kp + (long double)ki * (long double)dt;
    long double A[2][2], B[2], C[2];
    int i, j, k;
    for (i = 0; i < 2; i++) {
        for (j = 0; j < 2; j++) {
            A[i][j] = (long double)A2[i * 2 + j];
        }
        B[i] = (long double)B2[i];
        C[i] = (long double)Cp[i];
    }
    for (i = 0; i < 2; i++) {
        for (j = 0; j < 2; j++) {
            M[i][j] = A[i][j] - a * B[i] * C[j];
        }
        M[i][2] = (long double)ki * B[i];
        M[i][3] = -a * (long double)D * B[i];
        Nv[i] = a * B[i];
    }
    M[2][0] = -(long double)dt * C[0];
    M[2][1] = -(long double)dt * C[1];
    M[2][2] = 1;
    M[2][3] = -(long double)dt * (long double)D;
    Nv[2] = (long double)dt;
    M[3][0] = -a * C[0];
    M[3][1] = -a * C[1];
    M[3][2] = (long double)ki;
    M[3][3] = -a * (long double)D;
    Nv[3] = a;
    z[0] = (long double)x0[0];
    z[1] = (long double)x0[1];
    z[2] = 0;
    z[3] = (long double)u_init;
    for (k = 0; k < N; k++) {
        y[k] = C[0] * z[0] + C[1] * z[1] + (long double)D * z[3];
        for (i = 0; i < 4; i++) {
            long double acc = Nv[i] * (long double)r[k];
            for (j = 0; j < 4; j++) {
                acc += M[i][j] * z[j];
            }
            zn[i] = acc;
        }
        memcpy(z, zn, sizeof z);
        u[k] = z[3];
    }
}

static void test_closed_loop_exact(void)
{
    static aia_real r[N];
    static trace_buf tb;
    static long double ye[N], ue[N];
    int variant;
    for (variant = 0; variant < 2; variant++) {
        aia_ctrl_config cfg;
        aia_summary s;
        const aia_real *Cp = variant ? C2b : C2a;
        const aia_real D = variant ? (aia_real)0.1 : 0;
        const aia_real x0r[2] = {(aia_real)0.2, (aia_real)-0.1};
        const double x0[2] = {(double)x0r[0], (double)x0r[1]};
        double maxy = 0, maxu = 0, erry = 0, erru = 0;
        int k;
        for (k = 0; k < N; k++) {
            r[k] = (k < N / 2) ? 1 : (aia_real)-0.5; /* a step and a step back */
        }
        pi_config(&cfg, (aia_real)0.01, 2, 1);
        cfg.u_initial = variant ? (aia_real)0.3 : 0;
        run_traced(&cfg, Cp, D, x0r, r, &tb, &s);
        exact_closed_loop(Cp, (double)D, (double)cfg.kp, (double)cfg.ki, (double)cfg.dt, x0,
                          (double)cfg.u_initial, r, ye, ue);
        for (k = 0; k < N; k++) {
            if (fabs((double)ye[k]) > maxy) maxy = fabs((double)ye[k]);
            if (fabs((double)ue[k]) > maxu) maxu = fabs((double)ue[k]);
        }
        for (k = 0; k < N; k++) {
            double dy = fabs((double)tb.y[k] - (double)ye[k]) / maxy;
            double du = fabs((double)tb.u[k] - (double)ue[k]) / maxu;
            if (dy > erry) erry = dy;
            if (du > erru) erru = du;
        }
        printf("    variant %d: max relative error y %.2e, u %.2e (max|y| %.3f)\n", variant, erry,
               erru, maxy);
        AIA_CHECK(erry <= AIA_TOL(1e-12, 1e-4));
        AIA_CHECK(erru <= AIA_TOL(1e-12, 1e-4));
        /* the loop really moved: tracking of r = 1 then -0.5 */
        AIA_CHECK(fabs((double)tb.y[N / 2 - 1] - 1.0) < 0.05);
        AIA_CHECK(fabs((double)tb.y[N - 1] + 0.5) < 0.05);
        /* ym == y without sensor effects; gains constant; eta 0 */
        AIA_CHECK(memcmp(tb.y, tb.ym, sizeof tb.y) == 0);
        AIA_CHECK(tb.kp[N - 1] == cfg.kp && tb.eta[N - 1] == 0);
    }
}

/* ---------------------------------------------------------------- summary */

static void test_summary(void)
{
    static aia_real r[N];
    static trace_buf tb;
    int variant;
    for (variant = 0; variant < 2; variant++) {
        aia_ctrl_config cfg;
        aia_summary s;
        double dt, y0 = 0, rf, delta, sg, band;
        double iae = 0, ise = 0, itae = 0, itse = 0, os = 0, maxu = 0;
        double t10 = NAN, t90 = NAN, settle;
        long last_out = -1, nsat = 0;
        int k;
        const double tol = AIA_TOL(1e-12, 2e-4);

        pi_config(&cfg, (aia_real)0.01, 3, 2);
        if (variant == 1) { /* AIA with saturation, a negative step */
            cfg.adapt = AIA_ADAPT_FIXED;
            cfg.eta = (aia_real)0.2;
            cfg.u_min = -3;
            cfg.u_max = 3;
            cfg.antiwindup = AIA_AW_CONDITIONAL;
        }
        for (k = 0; k < N; k++) {
            r[k] = variant ? (aia_real)-2 : 1;
        }
        run_traced(&cfg, C2a, 0, NULL, r, &tb, &s);

        /* the figures from the trace, in double, following the definitions
         * of aia_sim.h (trapezoidal rule, t_k = k dt) */
        dt = (double)cfg.dt;
        rf = (double)r[N - 1];
        delta = rf - y0;
        sg = delta >= 0 ? 1 : -1;
        band = 0.02 * fabs(delta);
        for (k = 0; k < N; k++) {
            double y = (double)tb.y[k], e = (double)r[k] - y, t = k * dt;
            if (k > 0) {
                double ep = (double)r[k - 1] - (double)tb.y[k - 1], tp = (k - 1) * dt;
                iae += 0.5 * dt * (fabs(ep) + fabs(e));
                ise += 0.5 * dt * (ep * ep + e * e);
                itae += 0.5 * dt * (tp * fabs(ep) + t * fabs(e));
                itse += 0.5 * dt * (tp * ep * ep + t * e * e);
            }
            if (sg * (y - rf) > os) os = sg * (y - rf);
            if (fabs(y - rf) > band) last_out = k;
            if (isnan(t10) && sg * (y - (y0 + 0.1 * delta)) >= 0) {
                double yp = (double)tb.y[k - 1];
                t10 = (k - 1) * dt + dt * ((y0 + 0.1 * delta) - yp) / (y - yp);
            }
            if (isnan(t90) && sg * (y - (y0 + 0.9 * delta)) >= 0) {
                double yp = (double)tb.y[k - 1];
                t90 = (k - 1) * dt + dt * ((y0 + 0.9 * delta) - yp) / (y - yp);
            }
            if (fabs((double)tb.u[k]) > maxu) maxu = fabs((double)tb.u[k]);
            if (tb.flags[k] & (AIA_FLAG_SAT_HIGH | AIA_FLAG_SAT_LOW)) nsat++;
        }
        settle = (last_out == N - 1) ? NAN : (last_out + 1) * dt;
        printf("    variant %d: iae %.6f ise %.6f itae %.6f itse %.6f os %.3f%% rise %.4f "
               "settle %.3f sat %.2f s\n",
               variant, iae, ise, itae, itse, 100 * os / fabs(delta), t90 - t10, settle,
               nsat * dt);
        AIA_CHECK(os > 0 && last_out > 10); /* there is an overshoot and a transient */
        AIA_CHECK_NEAR(s.iae, iae, tol);
        AIA_CHECK_NEAR(s.ise, ise, tol);
        AIA_CHECK_NEAR(s.itae, itae, tol);
        AIA_CHECK_NEAR(s.itse, itse, tol);
        AIA_CHECK_NEAR(s.overshoot, 100 * os / fabs(delta), tol * 100);
        AIA_CHECK_NEAR(s.rise_time, t90 - t10, AIA_TOL(1e-10, 1e-3));
        AIA_CHECK_NEAR(s.settling_time, settle, AIA_TOL(1e-12, 1e-6));
        AIA_CHECK_NEAR(s.final_error, fabs(rf - (double)tb.y[N - 1]), tol);
        AIA_CHECK_NEAR(s.max_abs_u, maxu, 0);
        AIA_CHECK_NEAR(s.time_saturated, nsat * dt, AIA_TOL(1e-12, 1e-5));
        AIA_CHECK(variant == 0 ? nsat == 0 : nsat > 10);
        AIA_CHECK(s.final_kp == tb.kp[N - 1] && s.final_ki == tb.ki[N - 1]);
        AIA_CHECK(s.n_faults == 0 && s.diverged_at == -1);
    }
}

/* ------------------------------------------------------------------ batch */

#define NB 6
#define NBS 800

static void setup_batch(aia_ctrl *c, aia_plant *p, aia_sim_opts *o, aia_real *r)
{
    int i, k;
    for (i = 0; i < NB; i++) {
        aia_ctrl_config cfg;
        aia_real x0[2];
        aia_test_unit_pi(&cfg);
        cfg.dt = (aia_real)0.01;
        cfg.kp = (aia_real)(1 + 0.5 * i);
        cfg.ki = (aia_real)(0.5 + 0.3 * i);
        cfg.kd = (aia_real)0.05;
        cfg.deriv = i % 3;
        cfg.adapt = i % 3;
        cfg.eta = (aia_real)0.4;
        cfg.k_n = (aia_real)0.3;
        cfg.e_max = 2;
        if (i >= 3) {
            cfg.u_min = -3;
            cfg.u_max = 3;
            cfg.slew_rate = 50;
            cfg.antiwindup = i % 3;
        }
        if (i == 5) {
            cfg.kp = -20; /* positive feedback: diverges */
            cfg.kp_min = -30;
            cfg.adapt = AIA_ADAPT_NONE;
            cfg.u_min = -INFINITY;
            cfg.u_max = INFINITY;
        }
        AIA_CHECK_EQ_INT(aia_ctrl_init(&c[i], &cfg), AIA_OK);
        x0[0] = (aia_real)(0.1 * i);
        x0[1] = 0;
        make_lss_plant(&p[i], i % 2 ? C2b : C2a, i % 2 ? (aia_real)0.05 : 0, x0);
        aia_sim_opts_default(&o[i], NBS, cfg.dt);
        o[i].diverge_limit = 50;
        if (i == 2 || i == 4) {
            o[i].noise_std = (aia_real)0.01;
            o[i].noise_seed = (uint64_t)(100 + i);
            o[i].delay_samples = i;
            o[i].y_quantum = (aia_real)0.005;
        }
        for (k = 0; k < NBS; k++) {
            r[i * NBS + k] = (aia_real)((k < NBS / 3) ? 1 + 0.2 * i : -0.5);
        }
    }
}

/* aia_sim_batch of n runs against aia_sim_run of each (cs, ps: copies of cb, pb): the status,
 * the summaries, controllers and plants the same bytes (the traces are the caller's to compare) */
static void batch_vs_runs(size_t n, aia_ctrl *cb, aia_plant *pb, aia_ctrl *cs, aia_plant *ps,
                          const aia_sim_opts *o, size_t ostride, const aia_real *r, size_t rstride,
                          aia_trace *tb, aia_trace *ts, aia_summary *sb, aia_summary *ss)
{
    size_t i;
    AIA_CHECK_EQ_INT(aia_sim_batch(n, cb, pb, o, ostride, r, rstride, tb, sb), AIA_OK);
    for (i = 0; i < n; i++) {
        aia_status st = aia_sim_run(&cs[i], &ps[i], o + i * ostride, r + i * rstride, &ts[i], &ss[i]);
        AIA_CHECK(st == AIA_OK || st == AIA_WARN_DIVERGED);
    }
    AIA_CHECK(memcmp(sb, ss, n * sizeof *sb) == 0);
    AIA_CHECK(memcmp(cb, cs, n * sizeof *cb) == 0);
    AIA_CHECK(memcmp(pb, ps, n * sizeof *pb) == 0);
}

static void test_batch(void)
{
    static aia_ctrl cb[NB], cs[NB];
    static aia_plant pb[NB], ps[NB];
    static aia_sim_opts o[NB];
    static aia_real r[NB * NBS];
    static aia_real yb[NB][NBS], ub[NB][NBS], ys[NB][NBS], us[NB][NBS], kb[NB][NBS],
        ks[NB][NBS];
    static unsigned int fb[NB][NBS], fs[NB][NBS];
    aia_trace tb[NB], ts[NB];
    aia_summary sb[NB], ss[NB];
    int variant, i;
    for (variant = 0; variant < 4; variant++) {
        size_t ostride = (variant & 1) ? 1 : 0, rstride = (variant & 2) ? NBS : 0;
        setup_batch(cb, pb, o, r);
        memcpy(cs, cb, sizeof cb);
        memcpy(ps, pb, sizeof pb);
        memset(sb, 0, sizeof sb);
        memset(ss, 0, sizeof ss);
        memset(tb, 0, sizeof tb);
        memset(ts, 0, sizeof ts);
        for (i = 0; i < NB; i++) {
            tb[i].y = yb[i];
            tb[i].u = ub[i];
            tb[i].ki = kb[i];
            tb[i].flags = fb[i];
            ts[i].y = ys[i];
            ts[i].u = us[i];
            ts[i].ki = ks[i];
            ts[i].flags = fs[i];
        }
        batch_vs_runs(NB, cb, pb, cs, ps, o, ostride, r, rstride, tb, ts, sb, ss);
        AIA_CHECK(memcmp(yb, ys, sizeof yb) == 0);
        AIA_CHECK(memcmp(ub, us, sizeof ub) == 0);
        AIA_CHECK(memcmp(kb, ks, sizeof kb) == 0);
        AIA_CHECK(memcmp(fb, fs, sizeof fb) == 0);
        /* the runs differ from each other, and run 5 diverged */
        AIA_CHECK(memcmp(yb[0], yb[1], sizeof yb[0]) != 0);
        AIA_CHECK(sb[5].diverged_at > 0 && isnan(sb[5].iae));
        AIA_CHECK(sb[0].diverged_at == -1 && isfinite(sb[0].iae));

        /* summaries only (no traces): same figures */
        setup_batch(cb, pb, o, r);
        memset(sb, 0, sizeof sb);
        AIA_CHECK_EQ_INT(aia_sim_batch(NB, cb, pb, o, ostride, r, rstride, NULL, sb), AIA_OK);
        AIA_CHECK(memcmp(sb, ss, sizeof sb) == 0);
    }
    /* errors: NULL, and the first bad run stops the batch */
    setup_batch(cb, pb, o, r);
    AIA_CHECK_EQ_INT(aia_sim_batch(0, NULL, NULL, NULL, 0, NULL, 0, NULL, NULL), AIA_OK);
    AIA_CHECK_EQ_INT(aia_sim_batch(NB, cb, pb, o, 1, NULL, 0, NULL, NULL), AIA_ERR_NULL);
    o[3].n_steps = 0;
    AIA_CHECK_EQ_INT(aia_sim_batch(NB, cb, pb, o, 1, r, NBS, NULL, sb), AIA_ERR_SIM_OPTIONS);
}

/* The kernels without the nonlinear adaptation (aia_blk_dispatch picks the smallest feature set
 * of a block): blocks of PIs (no adaptation), PIDs (no adaptation) and fixed-eta AIA PIs, and a
 * block of them mixed, each run bit for bit aia_sim_run's (traces, summary, end state). */
#define NV 20
static void test_kernel_variants(void)
{
    static aia_ctrl cb[NV], cs[NV];
    static aia_plant pb[NV], ps[NV];
    static aia_real r[NBS];
    static aia_real yb[NV][NBS], ys[NV][NBS], kb[NV][NBS], ks[NV][NBS];
    aia_trace tb[NV], ts[NV];
    aia_summary sb[NV], ss[NV];
    aia_sim_opts o;
    int kind, i, k;
    for (k = 0; k < NBS; k++) {
        r[k] = k < 10 ? 0 : 1;
    }
    for (kind = 0; kind < 4; kind++) { /* PI, PID, fixed-eta AIA, the three mixed */
        for (i = 0; i < NV; i++) {
            aia_ctrl_config cfg;
            const int kd = kind == 3 ? i % 3 : kind;
            aia_real x0[2];
            pi_config(&cfg, (aia_real)0.01, (aia_real)(1 + 0.2 * i), (aia_real)(0.5 + 0.1 * i));
            if (kd == 1) {
                cfg.kd = (aia_real)0.05;
                cfg.deriv = AIA_DERIV_MEASUREMENT;
                cfg.d_filter_tau = (aia_real)0.02;
            } else if (kd == 2) {
                cfg.adapt = AIA_ADAPT_FIXED;
                cfg.eta = (aia_real)(0.05 * i);
            }
            AIA_CHECK_EQ_INT(aia_ctrl_init(&cb[i], &cfg), AIA_OK);
            x0[0] = (aia_real)(0.01 * i);
            x0[1] = 0;
            make_lss_plant(&pb[i], i % 2 ? C2b : C2a, 0, x0);
        }
        memset(tb, 0, sizeof tb); /* y and ki recorded, in the batch and one by one */
        memset(ts, 0, sizeof ts);
        for (i = 0; i < NV; i++) {
            tb[i].y = yb[i], tb[i].ki = kb[i], ts[i].y = ys[i], ts[i].ki = ks[i];
        }
        memcpy(cs, cb, sizeof cb);
        memcpy(ps, pb, sizeof pb);
        memset(sb, 0, sizeof sb); /* the padding of the structs too */
        memset(ss, 0, sizeof ss);
        aia_sim_opts_default(&o, NBS, (aia_real)0.01);
        o.diverge_limit = 50;
        batch_vs_runs(NV, cb, pb, cs, ps, &o, 0, r, 0, tb, ts, sb, ss);
        AIA_CHECK(memcmp(yb, ys, sizeof yb) == 0);
        AIA_CHECK(memcmp(kb, ks, sizeof kb) == 0);
        AIA_CHECK(isfinite(sb[3].itae) && sb[3].itae != sb[4].itae);
        if (kind == 2) {
            AIA_CHECK(kb[7][NBS - 1] != kb[7][0]); /* the gains adapted */
        }
    }
}

/* ----------------------------------------------------------------- sensor */

static void sensor_run(const aia_sim_opts *o, aia_real *y, aia_real *ym, aia_real *u)
{
    static aia_real r[N];
    aia_ctrl_config cfg;
    aia_ctrl c;
    aia_plant p;
    aia_trace tr;
    int k;
    for (k = 0; k < o->n_steps; k++) {
        r[k] = 1;
    }
    pi_config(&cfg, o->dt, 2, 1);
    aia_ctrl_init(&c, &cfg);
    make_lss_plant(&p, C2a, 0, NULL);
    memset(&tr, 0, sizeof tr);
    tr.y = y;
    tr.ym = ym;
    tr.u = u;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, o, r, &tr, NULL), AIA_OK);
}

static void test_sensor(void)
{
    static aia_real y[N], ym[N], u[N], y2[N], ym2[N], u2[N];
    aia_sim_opts o;
    int k, d, ok;
    double m = 0, v = 0;
    const aia_real q = (aia_real)0.01;

    /* quantisation: ym = q round(y/q), |ym - y| <= q/2 */
    aia_sim_opts_default(&o, N, (aia_real)0.01);
    o.y_quantum = q;
    sensor_run(&o, y, ym, u);
    ok = 1;
    for (k = 0; k < N; k++) {
        aia_real want = q * (aia_real)round((double)(y[k] / q));
        ok = ok && aia_test_same_bits(ym[k], want) &&
             fabs((double)(ym[k] - y[k])) <= 0.5 * (double)q * (1 + 1e-5);
        ok = ok && fabs((double)ym[k] / (double)q - round((double)ym[k] / (double)q)) < 1e-4;
    }
    AIA_CHECK(ok);

    /* delay: ym_k = y_{k-d} (the first d samples see y_0) */
    for (d = 1; d <= AIA_MAX_DELAY; d += 21) {
        aia_sim_opts_default(&o, N, (aia_real)0.01);
        o.delay_samples = d;
        sensor_run(&o, y, ym, u);
        ok = 1;
        for (k = 0; k < N; k++) {
            ok = ok && aia_test_same_bits(ym[k], k >= d ? y[k - d] : y[0]);
        }
        AIA_CHECK_MSG(ok, "delay %d", d);
    }

    /* seeded noise: same seed same trace, another seed another trace,
     * N(0, sigma^2) statistics */
    aia_sim_opts_default(&o, N, (aia_real)0.01);
    o.noise_std = (aia_real)0.05;
    o.noise_seed = 12345;
    sensor_run(&o, y, ym, u);
    sensor_run(&o, y2, ym2, u2);
    AIA_CHECK(memcmp(ym, ym2, sizeof ym) == 0 && memcmp(u, u2, sizeof u) == 0);
    o.noise_seed = 12346;
    sensor_run(&o, y2, ym2, u2);
    AIA_CHECK(memcmp(ym, ym2, sizeof ym) != 0);
    for (k = 0; k < N; k++) {
        double n = (double)ym[k] - (double)y[k];
        m += n;
        v += n * n;
    }
    m /= N;
    v = sqrt(v / N - m * m);
    printf("    noise: mean %.4f std %.4f (want 0, 0.05)\n", m, v);
    AIA_CHECK(fabs(m) < 4 * 0.05 / sqrt((double)N));
    AIA_CHECK(fabs(v - 0.05) < 0.004);

    /* delay + noise + quantum together: reproducible */
    o.delay_samples = 5;
    o.y_quantum = q;
    sensor_run(&o, y, ym, u);
    sensor_run(&o, y2, ym2, u2);
    AIA_CHECK(memcmp(ym, ym2, sizeof ym) == 0 && memcmp(y, y2, sizeof y) == 0);
}

/* ------------------------------------------------------------- divergence */

static void test_divergence(void)
{
    static aia_real r[200], y[200], u[200], kp[200];
    static unsigned int fl[200];
    aia_ctrl_config cfg;
    aia_ctrl c;
    aia_lss l;
    aia_plant p;
    aia_sim_opts o;
    aia_trace tr;
    aia_summary s;
    const aia_real a1 = (aia_real)1.1, b1 = 1, c1 = 1, one = 1;
    const aia_real ahuge = (aia_real)1e30;
    int k, ok;
    long want;

    for (k = 0; k < 200; k++) {
        r[k] = 0;
    }
    aia_test_unit_pi(&cfg);
    cfg.kp = 0; /* open loop: u = 0 */
    aia_ctrl_init(&c, &cfg);
    /* x_{k+1} = 1.1 x_k, x_0 = 1: |r - y| = 1.1^k > 100 first at k = 49
     * (1.1^48 = 97.0, 1.1^49 = 106.7) */
    aia_lss_init(&l, 1, &a1, &b1, &c1, 0, &one, 1);
    aia_plant_from_lss(&p, &l);
    aia_sim_opts_default(&o, 200, cfg.dt);
    o.diverge_limit = 100;
    memset(&tr, 0, sizeof tr);
    tr.y = y;
    tr.u = u;
    tr.kp = kp;
    tr.flags = fl;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, &tr, &s), AIA_WARN_DIVERGED);
    AIA_CHECK_EQ_INT(s.diverged_at, 49);
    ok = 1;
    for (k = 0; k < 200; k++) {
        if (k < 49) {
            ok = ok && isfinite(y[k]) && u[k] == 0 && fl[k] == 0;
        } else {
            ok = ok && isnan(y[k]) && isnan(u[k]) && isnan(kp[k]) && fl[k] == 0;
        }
    }
    AIA_CHECK(ok);
    AIA_CHECK(isnan(s.iae) && isnan(s.ise) && isnan(s.itae) && isnan(s.itse));
    AIA_CHECK(isnan(s.overshoot) && isnan(s.rise_time) && isnan(s.settling_time));
    AIA_CHECK(isnan(s.final_error) && isnan(s.max_abs_u) && isnan(s.time_saturated));

    /* a non-finite output stops the run even without a limit: x grows by
     * 1e30 a sample, overflowing at k = 11 (double) or k = 2 (float) */
    aia_ctrl_init(&c, &cfg);
    aia_lss_init(&l, 1, &ahuge, &b1, &c1, 0, &one, 1);
    aia_plant_from_lss(&p, &l);
    aia_sim_opts_default(&o, 200, cfg.dt);
    want = AIA_REAL_IS_FLOAT ? 2 : 11;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, &tr, &s), AIA_WARN_DIVERGED);
    AIA_CHECK_EQ_INT(s.diverged_at, want);
    AIA_CHECK(isfinite(y[want - 1]) && isnan(y[want]));
}

/* A NaN in the reference is a controller fault, not a divergence. */
static void test_reference_fault(void)
{
    static aia_real r[500], u[500];
    aia_ctrl_config cfg;
    aia_ctrl c;
    aia_plant p;
    aia_sim_opts o;
    aia_trace tr;
    aia_summary s;
    int k;
    for (k = 0; k < 500; k++) {
        r[k] = 1;
    }
    r[100] = (aia_real)NAN;
    r[101] = (aia_real)INFINITY;
    pi_config(&cfg, (aia_real)0.01, 2, 1);
    aia_ctrl_init(&c, &cfg);
    make_lss_plant(&p, C2a, 0, NULL);
    aia_sim_opts_default(&o, 500, cfg.dt);
    memset(&tr, 0, sizeof tr);
    tr.u = u;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, &tr, &s), AIA_OK);
    AIA_CHECK_EQ_INT(s.n_faults, 2);
    AIA_CHECK_EQ_INT(s.diverged_at, -1);
    AIA_CHECK(u[100] == u[99] && u[101] == u[99]); /* held */
    AIA_CHECK(isfinite(u[499]));
}

/* ------------------------------------------------------------- validation */

static void test_sim_validation(void)
{
    static aia_real r[10];
    aia_ctrl_config cfg;
    aia_ctrl c;
    aia_lss l;
    aia_plant p;
    aia_sim_opts o, bad;
    aia_real Abad[4] = {1, 0, 0, 1}, Bv[2] = {0, 1}, Cv[2] = {1, 0};
    aia_real y;
    memset(r, 0, sizeof r);
    aia_test_unit_pi(&cfg);
    aia_ctrl_init(&c, &cfg);
    AIA_CHECK_EQ_INT(aia_lss_init(&l, 0, Abad, Bv, Cv, 0, NULL, 1), AIA_ERR_PLANT_ORDER);
    AIA_CHECK_EQ_INT(aia_lss_init(&l, AIA_MAX_ORDER + 1, Abad, Bv, Cv, 0, NULL, 1),
                     AIA_ERR_PLANT_ORDER);
    AIA_CHECK_EQ_INT(aia_lss_init(&l, 2, Abad, Bv, Cv, 0, NULL, 0), AIA_ERR_SUBSTEPS);
    AIA_CHECK_EQ_INT(aia_lss_init(&l, 2, NULL, Bv, Cv, 0, NULL, 1), AIA_ERR_NULL);
    AIA_CHECK_EQ_INT(aia_lss_init(&l, 2, Abad, Bv, Cv, (aia_real)NAN, NULL, 1),
                     AIA_ERR_PLANT_VALUE);
    Abad[3] = (aia_real)INFINITY;
    AIA_CHECK_EQ_INT(aia_lss_init(&l, 2, Abad, Bv, Cv, 0, NULL, 1), AIA_ERR_PLANT_VALUE);
    Abad[3] = 1;
    AIA_CHECK_EQ_INT(aia_lss_init(&l, 2, Abad, Bv, Cv, 0, NULL, 1), AIA_OK);
    AIA_CHECK_EQ_INT(aia_plant_from_lss(&p, &l), AIA_OK);
    aia_sim_opts_default(&o, 10, cfg.dt);
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, NULL, NULL), AIA_OK);
    AIA_CHECK_EQ_INT(aia_sim_run(NULL, &p, &o, r, NULL, NULL), AIA_ERR_NULL);
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, NULL, NULL, NULL), AIA_ERR_NULL);
    bad = o; bad.n_steps = 0;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &bad, r, NULL, NULL), AIA_ERR_SIM_OPTIONS);
    bad = o; bad.y_quantum = -1;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &bad, r, NULL, NULL), AIA_ERR_SIM_OPTIONS);
    bad = o; bad.noise_std = (aia_real)NAN;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &bad, r, NULL, NULL), AIA_ERR_SIM_OPTIONS);
    bad = o; bad.delay_samples = AIA_MAX_DELAY + 1;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &bad, r, NULL, NULL), AIA_ERR_SIM_OPTIONS);
    bad = o; bad.delay_samples = -1;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &bad, r, NULL, NULL), AIA_ERR_SIM_OPTIONS);
    bad = o; bad.diverge_limit = 0;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &bad, r, NULL, NULL), AIA_ERR_SIM_OPTIONS);
    bad = o; bad.settle_band = 0;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &bad, r, NULL, NULL), AIA_ERR_SIM_OPTIONS);
    bad = o; bad.dt = 0;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &bad, r, NULL, NULL), AIA_ERR_DT);
    bad = o; bad.dt = (aia_real)0.002;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &bad, r, NULL, NULL), AIA_ERR_DT_MISMATCH);
    p.kind = 7;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, NULL, NULL), AIA_ERR_PLANT_KIND);
    AIA_CHECK_EQ_INT(aia_plant_output(&p, 0, &y), AIA_ERR_PLANT_KIND);
    AIA_CHECK_EQ_INT(aia_plant_advance(&p, 0, cfg.dt), AIA_ERR_PLANT_KIND);
    /* an uninitialised controller is refused */
    aia_plant_from_lss(&p, &l);
    memset(&c, 0, sizeof c);
    c.cfg.dt = cfg.dt;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, NULL, NULL), AIA_ERR_STATE);
}

/* Sub-steps: a plant sampled at h = dt/2 with two sub-steps equals the plant
 * with the squared matrices (A^2, (A + I) B) at dt. */
static void test_substeps_reset(void)
{
    const aia_real A[1] = {(aia_real)0.9}, B[1] = {(aia_real)0.1}, C[1] = {1};
    const aia_real A2s[1] = {(aia_real)0.81}, B2s[1] = {(aia_real)0.19};
    aia_lss l1, l2;
    aia_plant p1, p2;
    aia_real y1, y2;
    int k, ok = 1;
    aia_lss_init(&l1, 1, A, B, C, 0, NULL, 2);
    aia_lss_init(&l2, 1, A2s, B2s, C, 0, NULL, 1);
    aia_plant_from_lss(&p1, &l1);
    aia_plant_from_lss(&p2, &l2);
    for (k = 0; k < 50; k++) {
        aia_plant_advance(&p1, 1, 0);
        aia_plant_advance(&p2, 1, 0);
        aia_plant_output(&p1, 0, &y1);
        aia_plant_output(&p2, 0, &y2);
        ok = ok && aia_test_near((double)y1, (double)y2, AIA_TOL(1e-14, 1e-6));
    }
    AIA_CHECK(ok);
    AIA_CHECK_EQ_INT(aia_plant_reset(&p1), AIA_OK);
    aia_plant_output(&p1, 0, &y1);
    AIA_CHECK(y1 == 0);
}

/* ---------------------------------------------------------------- hunting */

/* Hand-checked hunting figures: a plant whose output stays 0 (B = 0), so
 * e_k = r_k, and a P controller (kp = 1, ki = 0): u_k = r_k.
 *   r = 0 1 3 2 2 5 1 1 4, win_start = 5: window e = 5 1 1 4
 *   hunt_pp = 5 - 1 = 4, hunt_mean_abs_e = 11 / 4 = 2.75
 *   du (u_{-1} = 0) = 0 +1 +2 -1 0 +3 -4 0 +3: reversals at -1, +3, -4, +3 = 4
 * and an empty window (win_start = n) gives NaN. */
static void test_hunting_hand(void)
{
    static const aia_real A1[1] = {0.5}, B1[1] = {0}, C1[1] = {1};
    static const aia_real r[9] = {0, 1, 3, 2, 2, 5, 1, 1, 4};
    aia_ctrl_config cfg;
    aia_ctrl c;
    aia_lss l;
    aia_plant p;
    aia_sim_opts o;
    aia_summary s;
    int w;
    for (w = 0; w < 3; w++) {
        pi_config(&cfg, (aia_real)0.1, 1, 0);
        AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
        AIA_CHECK_EQ_INT(aia_lss_init(&l, 1, A1, B1, C1, 0, NULL, 1), AIA_OK);
        AIA_CHECK_EQ_INT(aia_plant_from_lss(&p, &l), AIA_OK);
        aia_sim_opts_default(&o, 9, cfg.dt);
        AIA_CHECK_EQ_INT(o.win_start, 0);
        AIA_CHECK_EQ_INT(o.hunt, 0);
        o.win_start = w == 0 ? 5 : (w == 1 ? 0 : 9);
        o.hunt = 1;
        AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, NULL, &s), AIA_OK);
        AIA_CHECK_EQ_INT(s.n_reversals, 4);
        AIA_CHECK_NEAR(s.max_kp, 1, 0);
        AIA_CHECK_NEAR(s.max_ki, 0, 0);
        if (w == 0) {
            AIA_CHECK_NEAR(s.hunt_pp, 4, 0);
            AIA_CHECK_NEAR(s.hunt_mean_abs_e, 2.75, 0);
        } else if (w == 1) { /* whole run: e = 0..5, sum 19 over 9 */
            AIA_CHECK_NEAR(s.hunt_pp, 5, 0);
            AIA_CHECK_NEAR(s.hunt_mean_abs_e, 19.0 / 9.0, AIA_TOL(1e-15, 1e-6));
        } else {
            AIA_CHECK(isnan(s.hunt_pp) && isnan(s.hunt_mean_abs_e));
        }
    }
    /* hunt = 0 (the default): none of it, the other figures unchanged */
    {
        aia_summary s0;
        pi_config(&cfg, (aia_real)0.1, 1, 0);
        AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
        AIA_CHECK_EQ_INT(aia_plant_from_lss(&p, &l), AIA_OK);
        memset(&s, 0, sizeof s); /* the padding of the float build too */
        memset(&s0, 0, sizeof s0);
        AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, NULL, &s), AIA_OK);
        AIA_CHECK_EQ_INT(aia_ctrl_init(&c, &cfg), AIA_OK);
        AIA_CHECK_EQ_INT(aia_plant_from_lss(&p, &l), AIA_OK);
        o.hunt = 0;
        AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, NULL, &s0), AIA_OK);
        AIA_CHECK(isnan(s0.hunt_pp) && isnan(s0.hunt_mean_abs_e) && isnan(s0.max_kp) && isnan(s0.max_ki));
        AIA_CHECK_EQ_INT(s0.n_reversals, -1);
        AIA_CHECK(memcmp(&s0, &s, offsetof(aia_summary, hunt_pp)) == 0);
    }
    o.win_start = -1;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, NULL, &s), AIA_ERR_SIM_OPTIONS);
    o.win_start = 0;
    o.hunt = 2;
    AIA_CHECK_EQ_INT(aia_sim_run(&c, &p, &o, r, NULL, &s), AIA_ERR_SIM_OPTIONS);
}

/* The positioning figures (opts.pos) by hand: the plant's output stays 0
 * (B = 0), so e_k = r_k and u_k = r_k (P, kp = 1), and every figure follows
 * from r and y_initial alone. */
static aia_status run_zero_output(const aia_sim_opts *o, const aia_real *r, aia_summary *s)
{
    static const aia_real a0[1] = {0.5}, b0[1] = {0}, c0[1] = {1};
    aia_ctrl_config g;
    aia_ctrl ctl;
    aia_lss lss;
    aia_plant pl;
    pi_config(&g, o->dt, 1, 0);
    if (aia_ctrl_init(&ctl, &g) != AIA_OK || aia_lss_init(&lss, 1, a0, b0, c0, 0, NULL, 1) != AIA_OK ||
        aia_plant_from_lss(&pl, &lss) != AIA_OK) {
        return AIA_ERR_STATE;
    }
    return aia_sim_run(&ctl, &pl, o, r, NULL, s);
}

static void test_positioning_hand(void)
{
    static const aia_real r[9] = {0, 1, 3, -2, 2, 5, -1, 1, 4};
    aia_sim_opts o;
    aia_summary s;
    aia_sim_opts_default(&o, 9, (aia_real)0.1);
    AIA_CHECK_EQ_INT(o.pos, 0);
    AIA_CHECK_EQ_INT(o.load_at, -1);
    /* pos = 0: NaN and -1 */
    AIA_CHECK_EQ_INT(run_zero_output(&o, r, &s), AIA_OK);
    AIA_CHECK(isnan(s.overshoot_abs) && isnan(s.settling_time_w) && isnan(s.load_err));
    AIA_CHECK_EQ_INT(s.n_stop, -1);
    AIA_CHECK_EQ_INT(s.n_valve_reversals, -1);
    /* r_final 4 from y_initial 2: y = 0 never arrives, 4 below the target */
    o.pos = 1;
    o.y_initial = 2;
    o.load_at = 5;
    o.win_start = 2;
    o.settle_floor = 5;
    o.u_open = 2;
    o.load_tol = 4;
    o.load_settle = 2;
    o.stop_hi = 0;
    AIA_CHECK_EQ_INT(run_zero_output(&o, r, &s), AIA_OK);
    AIA_CHECK_NEAR(s.hunt_pp, 5, 0);                 /* e = 3, -2, 2 at k = 2..4 */
    AIA_CHECK_NEAR(s.hunt_mean_abs_e, 7.0 / 3.0, AIA_TOL(1e-15, 1e-6));
    AIA_CHECK_NEAR(s.overshoot_abs, 0, 0);
    AIA_CHECK_NEAR(s.overshoot_excess, 0, 0);
    AIA_CHECK_NEAR(s.settling_time_w, 0, 0);         /* |y - 4| = 4 < max(0.04, 5) */
    AIA_CHECK(isnan(s.t_arrive));
    AIA_CHECK_NEAR(s.load_err, 4, 0);                /* max |e| at k = 7, 8 */
    AIA_CHECK_NEAR(s.load_recovery, 0.1, AIA_TOL(1e-15, 1e-7)); /* out of 4 at k = 5 only */
    AIA_CHECK_EQ_INT(s.n_valve_reversals, 2);        /* 3 (+), -2 (-), 2 (+), 5, 4 */
    AIA_CHECK_EQ_INT(s.n_stop, 9);                   /* y = 0 >= stop_hi = 0 */
    /* from y_initial 10 down to 4: y = 0 is 4 beyond; allowance max(0.06, 1) */
    o.y_initial = 10;
    o.settle_floor = 0;
    o.os_floor = 1;
    o.load_tol = 3;
    o.stop_hi = INFINITY;
    o.stop_lo = -1;
    AIA_CHECK_EQ_INT(run_zero_output(&o, r, &s), AIA_OK);
    AIA_CHECK_NEAR(s.overshoot_abs, 4, 0);
    AIA_CHECK_NEAR(s.overshoot_excess, 3, 0);
    AIA_CHECK(isnan(s.settling_time_w));              /* out of the band at k = L - 1 */
    AIA_CHECK_NEAR(s.t_arrive, 0, 0);
    AIA_CHECK(isinf(s.load_recovery) && s.load_recovery > 0); /* |e| = 4 > 3 at the last sample */
    AIA_CHECK_EQ_INT(s.n_stop, 0);
    /* no load step (load_at beyond the run): the window runs to the end, no load figures */
    o.load_at = 9;
    AIA_CHECK_EQ_INT(run_zero_output(&o, r, &s), AIA_OK);
    AIA_CHECK_NEAR(s.hunt_pp, 7, 0);                 /* e = 3, -2, 2, 5, -1, 1, 4 */
    AIA_CHECK(isnan(s.load_err) && isnan(s.load_recovery));
    /* bad options are refused */
    o.load_at = -2;
    AIA_CHECK_EQ_INT(run_zero_output(&o, r, &s), AIA_ERR_SIM_OPTIONS);
    o.load_at = -1;
    o.u_open = (aia_real)NAN;
    AIA_CHECK_EQ_INT(run_zero_output(&o, r, &s), AIA_ERR_SIM_OPTIONS);
    o.u_open = 0;
    o.pos = 2;
    AIA_CHECK_EQ_INT(run_zero_output(&o, r, &s), AIA_ERR_SIM_OPTIONS);
}

/* The hunting figures of the batch kernel equal aia_sim_run's bit for bit
 * (enough lanes and samples for the kernel: AIA_BLK_MIN, AIA_BLK_MIN_STEPS),
 * and equal the figures computed here from the traces. */
#define NH 21
static void test_hunting_batch(void)
{
    static aia_ctrl cb[NH], cs[NH];
    static aia_plant pb[NH], ps[NH];
    static aia_sim_opts o[NH];
    static aia_real r[NBS];
    static aia_real ys[NH][NBS], us[NH][NBS], ks[NH][NBS];
    aia_trace ts[NH];
    aia_summary sb[NH], ss[NH];
    int i, k;
    for (k = 0; k < NBS; k++) {
        r[k] = (aia_real)((k < NBS / 2) ? 1 : 0.25);
    }
    memset(ts, 0, sizeof ts);
    for (i = 0; i < NH; i++) {
        aia_ctrl_config cfg;
        aia_real x0[2] = {0, 0};
        aia_test_unit_pi(&cfg);
        cfg.dt = (aia_real)0.01;
        cfg.kp = (aia_real)(2 + 0.5 * i);
        cfg.ki = (aia_real)(1 + 0.2 * i);
        cfg.adapt = i % 3;
        cfg.eta = (aia_real)0.5;
        cfg.k_n = (aia_real)0.3;
        cfg.e_max = 2;
        cfg.u_min = -2;
        cfg.u_max = 2;
        AIA_CHECK_EQ_INT(aia_ctrl_init(&cb[i], &cfg), AIA_OK);
        make_lss_plant(&pb[i], C2a, 0, x0);
        aia_sim_opts_default(&o[i], NBS, cfg.dt);
        o[i].win_start = (i % 4 == 3) ? NBS + 1 : 100 * (i % 4);
        o[i].hunt = 1;
        o[i].y_quantum = (i % 2) ? (aia_real)0.01 : 0;
        ts[i].y = ys[i];
        ts[i].u = us[i];
        ts[i].kp = ks[i];
    }
    memcpy(cs, cb, sizeof cb);
    memcpy(ps, pb, sizeof pb);
    memset(sb, 0, sizeof sb);
    memset(ss, 0, sizeof ss);
    AIA_CHECK_EQ_INT(aia_sim_batch(NH, cb, pb, o, 1, r, 0, NULL, sb), AIA_OK);
    for (i = 0; i < NH; i++) {
        AIA_CHECK_EQ_INT(aia_sim_run(&cs[i], &ps[i], &o[i], r, &ts[i], &ss[i]), AIA_OK);
    }
    AIA_CHECK(memcmp(sb, ss, sizeof sb) == 0);
    for (i = 0; i < NH; i++) {
        double wmax = -INFINITY, wmin = INFINITY, sae = 0, mkp = 0, pdu = 0, up = 0;
        long nrev = 0;
        const long w0 = o[i].win_start;
        for (k = 0; k < NBS; k++) {
            const double e = (double)r[k] - (double)ys[i][k], du = (double)us[i][k] - up;
            if (k >= w0) {
                wmax = e > wmax ? e : wmax;
                wmin = e < wmin ? e : wmin;
                sae += fabs(e);
            }
            if ((du > 0 && pdu < 0) || (du < 0 && pdu > 0)) nrev++;
            if (du != 0) pdu = du;
            up = (double)us[i][k];
            if (fabs((double)ks[i][k]) > mkp) mkp = fabs((double)ks[i][k]);
        }
        AIA_CHECK_EQ_INT(ss[i].n_reversals, nrev);
        AIA_CHECK_NEAR(ss[i].max_kp, mkp, 0);
        if (w0 >= NBS) {
            AIA_CHECK(isnan(ss[i].hunt_pp) && isnan(ss[i].hunt_mean_abs_e));
        } else {
            AIA_CHECK_NEAR(ss[i].hunt_pp, wmax - wmin, AIA_TOL(1e-14, 1e-6));
            AIA_CHECK_NEAR(ss[i].hunt_mean_abs_e, sae / (double)(NBS - w0), AIA_TOL(1e-12, 1e-5));
        }
    }
    /* the step back down gives at least one reversal, and the adaptive runs
     * raise their Kp */
    AIA_CHECK(ss[0].n_reversals >= 1);
    AIA_CHECK(ss[1].max_kp > (double)cb[1].cfg.kp);
}

/* Every field of aia_ctrl_config (AIA_CTRL_CONFIG_FIELDS, a field added
 * later included) set to another valid value, one run per field beside the
 * base in one batch: each run of aia_sim_batch equals aia_sim_run bit for
 * bit (the kernel takes the runs whose fields it implements, aia_sim_run the
 * others), and every field changes the response of some base, so neither
 * path can ignore a field.  The reference steps up beyond e_max, down, and
 * is NaN for one sample (the fault policy acts). */
#define NF (AIA_CTRL_N_FIELDS + 1)
#define NFS 600
#define NF_BASES 6

static void every_field_base(aia_ctrl_config *c, int base)
{
    aia_test_unit_pi(c);
    c->dt = (aia_real)0.01;
    c->kp = 2;
    c->ki = 1;
    c->kd = (aia_real)0.05;
    c->eta = (aia_real)0.4;
    c->k_n = (aia_real)0.3;
    c->e_max = 2;
    if (base == 0) { /* PID, nonlinear AIA, signal reading, no limit */
        c->deriv = AIA_DERIV_MEASUREMENT;
        c->adapt = AIA_ADAPT_NONLINEAR;
    } else if (base < 3) {
        /* PI, fixed AIA, output limits; 1: back-calculation, safe output on
         * a fault; 2: a slew limit (from u_initial on the first sample) */
        c->adapt = AIA_ADAPT_FIXED;
        c->reading = base == 1 ? AIA_READING_BRANCH : AIA_READING_SIGNAL;
        c->u_min = -3;
        c->u_max = 3;
        c->antiwindup = base == 1 ? AIA_AW_BACKCALC : AIA_AW_CONDITIONAL;
        c->fault_policy = base == 1 ? AIA_FAULT_SAFE : AIA_FAULT_HOLD;
        c->slew_rate = base == 2 ? 20 : INFINITY;
    } else if (base == 3) { /* PI with an error dead-band (the scalar path only) */
        c->band = (aia_real)0.02;
    } else { /* PID with the whole-stroke features: usable stroke [-1, 2.5] (the
              * reference leaves it both ways), braking, a hold that retries,
              * gains scheduled on the position (kp_far, kd_far at their defaults) */
        c->deriv = AIA_DERIV_MEASUREMENT;
        c->r_min = -1;
        c->r_max = (aia_real)2.5;
        c->cap_zone = (aia_real)0.5;
        c->cap_u = 1;
        c->band = (aia_real)0.02;
        c->band_exit = (aia_real)0.5;
        c->band_retry = (aia_real)0.1;
        c->cap_band = (aia_real)0.3;
        if (base == 5) { /* the landing law (the scalar path only): a first target 0.4 above the
                          * start (a short back-off, then the slide up), then -1 (a direct approach) */
            c->deriv = AIA_DERIV_NONE;
            c->r_max = (aia_real)0.4;
            c->u_min = -3;
            c->u_max = 3;
            c->cap_zone = 0;
            c->band = 0;
            c->band_exit = (aia_real)0.05;
            c->land_zone = (aia_real)0.5;
            c->land_u_pos = (aia_real)2.6;
            c->land_u_neg = (aia_real)1.2;
            c->land_tau_pos = (aia_real)0.05;
            c->land_tau_neg = (aia_real)0.04;
            c->land_taux_pos = (aia_real)0.01;
            c->land_taux_neg = (aia_real)0.02;
            c->land_pulse_pos = (aia_real)0.1;
            c->land_pulse_neg = (aia_real)0.08;
            c->land_pwm = (aia_real)0.04;
            c->land_tau_v = (aia_real)0.02;
            c->land_back = (aia_real)0.6;
            c->land_retry = (aia_real)0.3;
            c->land_stay = (aia_real)0.2;
            c->land_still = 1;
            c->land_wait = (aia_real)0.2;
        }
    }
}

/* 1 for the fields no base can show: K_p only grows under the AIA laws
 * (dK_p/dt = eta e y_p with y_p = e, or y_p = K_p e and K_p > 0), so its
 * lower bound never acts */
static int every_field_inert(const char *name)
{
    return strcmp(name, "kp_min") == 0;
}

static void test_every_field_batch(void)
{
    static aia_ctrl cb[NF], cs[NF];
    static aia_plant pb[NF], ps[NF];
    static aia_sim_opts o[NF];
    static aia_real r[NFS];
    static aia_real yb[NF][NFS], ub[NF][NFS], ys[NF][NFS], us[NF][NFS];
    static aia_trace tb[NF], ts[NF];
    static aia_summary sb[NF], ss[NF];
    int field_of[NF], effect[AIA_CTRL_N_FIELDS];
    int base, i, j, k, n;
    for (k = 0; k < NFS; k++) {
        r[k] = (aia_real)(k < NFS / 3 ? 3 : -1.5);
    }
    r[NFS / 2] = (aia_real)NAN;
    memset(effect, 0, sizeof effect);
    for (base = 0; base < NF_BASES; base++) {
        aia_ctrl_config bc;
        every_field_base(&bc, base);
        for (n = 0, i = -1; i < AIA_CTRL_N_FIELDS; i++) {
            aia_ctrl_config cfg = bc;
            const aia_real x0[2] = {0, 0};
            int found = i < 0;
            for (k = 0; !found && aia_test_field_alt(&cfg, aia_test_field_at(i), k); k++) {
                found = aia_ctrl_config_validate(&cfg) == AIA_OK;
                if (!found) {
                    cfg = bc;
                }
            }
            if (!found) {
                continue;
            }
            AIA_CHECK_EQ_INT(aia_ctrl_init(&cb[n], &cfg), AIA_OK);
            make_lss_plant(&pb[n], C2a, 0, x0);
            aia_sim_opts_default(&o[n], NFS, cfg.dt);
            o[n].diverge_limit = 1e3;
            memset(&tb[n], 0, sizeof tb[n]);
            memset(&ts[n], 0, sizeof ts[n]);
            tb[n].y = yb[n];
            tb[n].u = ub[n];
            ts[n].y = ys[n];
            ts[n].u = us[n];
            field_of[n++] = i;
        }
        AIA_CHECK(n > AIA_CTRL_N_FIELDS / 2);
        memcpy(cs, cb, sizeof cb);
        memcpy(ps, pb, sizeof pb);
        memset(sb, 0, sizeof sb);
        memset(ss, 0, sizeof ss);
        AIA_CHECK_EQ_INT(aia_sim_batch((size_t)n, cb, pb, o, 1, r, 0, tb, sb), AIA_OK);
        for (j = 0; j < n; j++) {
            const char *name = field_of[j] < 0 ? "(base)" : aia_test_field_at(field_of[j])->name;
            aia_status st = aia_sim_run(&cs[j], &ps[j], &o[j], r, &ts[j], &ss[j]);
            AIA_CHECK(st == AIA_OK || st == AIA_WARN_DIVERGED);
            AIA_CHECK_MSG(memcmp(yb[j], ys[j], sizeof yb[j]) == 0 &&
                              memcmp(ub[j], us[j], sizeof ub[j]) == 0 &&
                              memcmp(&sb[j], &ss[j], sizeof sb[j]) == 0,
                          "base %d, %s: aia_sim_batch differs from aia_sim_run", base, name);
            if (j > 0 && (memcmp(ys[j], ys[0], sizeof ys[j]) != 0 ||
                          memcmp(us[j], us[0], sizeof us[j]) != 0)) {
                effect[field_of[j]] = 1;
            }
        }
    }
    for (i = 0; i < AIA_CTRL_N_FIELDS; i++) {
        const char *name = aia_test_field_at(i)->name;
        AIA_CHECK_MSG(effect[i] != every_field_inert(name), "%s changes %s response of the bases",
                      name, effect[i] ? "a" : "no");
    }
}

int main(void)
{
    AIA_RUN(test_closed_loop_exact);
    AIA_RUN(test_summary);
    AIA_RUN(test_batch);
    AIA_RUN(test_kernel_variants);
    AIA_RUN(test_hunting_hand);
    AIA_RUN(test_hunting_batch);
    AIA_RUN(test_positioning_hand);
    AIA_RUN(test_every_field_batch);
    AIA_RUN(test_sensor);
    AIA_RUN(test_divergence);
    AIA_RUN(test_reference_fault);
    AIA_RUN(test_sim_validation);
    AIA_RUN(test_substeps_reset);
    return AIA_TEST_END();
}
