/*
 * bench_core: timing of the aiactl C core (not a test).
 *
 *   build/double/bench_core [--json FILE] [--quick] [--cpu]
 *
 * Prints a table of medians over repeated runs (clock_gettime(CLOCK_MONOTONIC),
 * or with --cpu CLOCK_THREAD_CPUTIME_ID, which ignores time the thread spends
 * descheduled and so gives stable figures on a shared machine):
 *  - ns per aia_ctrl_step for each controller type;
 *  - ns per closed-loop step of one aia_sim_run (nonlinear AIA PI on the
 *    paper's third-order plant, 10,000 steps of 1 ms), summary only and with
 *    full traces;
 *  - ns per run-step of aia_sim_batch with 30 and 3,000 runs (summary only),
 *    and with 1 run (what the Python simulate() does);
 *  - the fixed cost of a call of aia_sim_batch (runs of one sample): per call
 *    for 30 runs, per run for 3,000 runs;
 *  - for scale, the same closed loop as a plain inline C loop.
 *
 * The plant is the zero-order-hold discretisation at dt = 1 ms of
 *   G(s) = (0.3149 s^2 + 3.325 s + 0.6925) / (s^3 + 5.793 s^2 + 2.241 s + 0.2154)
 * in controllable canonical form, computed with the project venv's scipy:
 *   A, B, C, D = scipy.signal.tf2ss(num, den)
 *   Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((A, B, C, D), 1e-3, method="zoh")
 * and printed with repr() (17 significant digits).
 */
#define _POSIX_C_SOURCE 200112L

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "aiactl/aiactl.h"

static const aia_real PA[9] = {
    0.994222630852699,      -0.002234628117297218, -0.00021477721669870586,
    0.0009971087126216616,  0.9999988816249162,    -1.0749231207522588e-07,
    4.990358035061555e-07,  0.0009999996270313727, 0.9999999999641519};
static const aia_real PB[3] = {0.0009971087126216611, 4.990358035061554e-07,
                               1.664255524146841e-10};
static const aia_real PC[3] = {0.3149, 3.325, 0.6925};

#define DT ((aia_real)0.001)
#define N_CL 10000

static int use_cpu_clock = 0;

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(use_cpu_clock ? CLOCK_THREAD_CPUTIME_ID : CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof v[0], cmp_double);
    return (n % 2) ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* ------------------------------------------------------------- results */

#define MAX_RESULTS 32
static struct {
    char name[64];
    double ns;     /* median ns per step (or per run-step) */
    double min_ns; /* fastest repeat */
    int reps;
    long steps;    /* steps timed per repeat */
} results[MAX_RESULTS];
static int n_results = 0;

static void add_result(const char *name, double *t, int reps, long steps)
{
    double mn;
    int i;
    mn = t[0];
    for (i = 1; i < reps; i++) {
        if (t[i] < mn) mn = t[i];
    }
    if (n_results >= MAX_RESULTS) return;
    strncpy(results[n_results].name, name, sizeof results[0].name - 1);
    results[n_results].ns = median(t, reps) / (double)steps;
    results[n_results].min_ns = mn / (double)steps;
    results[n_results].reps = reps;
    results[n_results].steps = steps;
    printf("%-46s %9.2f %9.2f %6d %10ld\n", name, results[n_results].ns,
           results[n_results].min_ns, reps, steps);
    fflush(stdout);
    n_results++;
}

/* ----------------------------------------------------------- configs */

static aia_ctrl_config nl_aia_pi(void)
{
    aia_ctrl_config c;
    aia_ctrl_config_default(&c);
    c.dt = DT;
    c.kp = 1;
    c.ki = (aia_real)0.5;
    c.adapt = AIA_ADAPT_NONLINEAR;
    c.k_n = (aia_real)0.5;
    c.e_max = 2;
    c.clip_rule = AIA_CLIP_EMAX;
    return c;
}

static aia_ctrl_config ctrl_type(int t, const char **name)
{
    aia_ctrl_config c = nl_aia_pi();
    c.kd = (aia_real)0.02;
    c.eta = (aia_real)0.5;
    switch (t) {
    case 0: *name = "PI"; c.adapt = AIA_ADAPT_NONE; break;
    case 1: *name = "PID (on measurement, tau = 5 ms)"; c.adapt = AIA_ADAPT_NONE;
            c.deriv = AIA_DERIV_MEASUREMENT; c.d_filter_tau = (aia_real)0.005; break;
    case 2: *name = "AIA PI (fixed eta)"; c.adapt = AIA_ADAPT_FIXED; break;
    case 3: *name = "AIA PID (fixed eta)"; c.adapt = AIA_ADAPT_FIXED;
            c.deriv = AIA_DERIV_MEASUREMENT; c.d_filter_tau = (aia_real)0.005; break;
    case 4: *name = "nonlinear AIA PI"; break;
    case 5: *name = "nonlinear AIA PID"; c.deriv = AIA_DERIV_MEASUREMENT;
            c.d_filter_tau = (aia_real)0.005; break;
    default:
        *name = "nonlinear AIA PI, all safeguards on";
        c.u_min = -10; c.u_max = 10; c.antiwindup = AIA_AW_BACKCALC; c.slew_rate = 1000;
        c.i_term_max = 8; c.kp_min = 0; c.kp_max = 10; c.ki_min = 0; c.ki_max = 10;
        c.leakage = (aia_real)0.1; c.adapt_deadzone = (aia_real)0.001;
        c.fault_policy = AIA_FAULT_SAFE;
        break;
    }
    return c;
}

#define N_TYPES 7
#define N_Y 4096

static volatile double sink;

static void bench_controllers(int quick)
{
    static aia_real ys[N_Y];
    static double t[N_TYPES][64];
    const long steps = quick ? 20000 : 200000;
    const int reps = quick ? 5 : 21;
    aia_ctrl_config cfg[N_TYPES];
    const char *name[N_TYPES];
    int i, rep;
    /* measurement sequence: a damped step response with a little ripple */
    for (i = 0; i < N_Y; i++) {
        ys[i] = (aia_real)(1.0 - exp(-i / 600.0) + 0.01 * sin(0.37 * i));
    }
    for (i = 0; i < N_TYPES; i++) {
        cfg[i] = ctrl_type(i, &name[i]);
    }
    /* repeats round-robin over the types, so background load hits all alike */
    for (rep = 0; rep < reps; rep++) {
        for (i = 0; i < N_TYPES; i++) {
            aia_ctrl c;
            aia_real u = 0, acc = 0;
            long k;
            double t0;
            aia_ctrl_init(&c, &cfg[i]);
            t0 = now_ns();
            for (k = 0; k < steps; k++) {
                aia_ctrl_step(&c, 1, ys[k & (N_Y - 1)], &u);
                acc += u;
            }
            t[i][rep] = now_ns() - t0;
            sink = (double)acc;
        }
    }
    for (i = 0; i < N_TYPES; i++) {
        char label[64];
        snprintf(label, sizeof label, "ctrl step: %s", name[i]);
        add_result(label, t[i], reps, steps);
    }
}

/* ------------------------------------------------------------ closed loop */

static void make_plant(aia_plant *p)
{
    aia_lss l;
    aia_lss_init(&l, 3, PA, PB, PC, 0, NULL, 1);
    aia_plant_from_lss(p, &l);
}

static aia_real R[N_CL];
static aia_real TR_Y[N_CL], TR_YM[N_CL], TR_U[N_CL], TR_KP[N_CL], TR_KI[N_CL], TR_KD[N_CL],
    TR_ETA[N_CL], TR_IT[N_CL];
static unsigned int TR_FL[N_CL];

/* ns of one aia_sim_run of the benchmark's closed loop (a fresh controller and plant) */
static double time_one_run(const aia_ctrl_config *cfg, const aia_sim_opts *o, aia_trace *tr,
                           aia_summary *s)
{
    aia_ctrl c;
    aia_plant p;
    double t0;
    aia_ctrl_init(&c, cfg);
    make_plant(&p);
    t0 = now_ns();
    aia_sim_run(&c, &p, o, R, tr, s);
    return now_ns() - t0;
}

static aia_summary bench_closed_loop(int quick)
{
    const int reps = quick ? 7 : 51;
    double t[64];
    aia_ctrl_config cfg = nl_aia_pi();
    aia_sim_opts o;
    aia_summary s;
    aia_trace tr;
    int rep, withtr;
    aia_sim_opts_default(&o, N_CL, DT);
    tr.y = TR_Y; tr.ym = TR_YM; tr.u = TR_U; tr.kp = TR_KP; tr.ki = TR_KI; tr.kd = TR_KD;
    tr.eta = TR_ETA; tr.i_term = TR_IT; tr.flags = TR_FL;
    for (withtr = 0; withtr < 2; withtr++) {
        for (rep = 0; rep < reps; rep++) {
            t[rep] = time_one_run(&cfg, &o, withtr ? &tr : NULL, &s);
        }
        add_result(withtr ? "closed loop (aia_sim_run), full traces"
                          : "closed loop (aia_sim_run), summary only",
                   t, reps, N_CL);
    }
    return s;
}

/* n_runs runs of n_steps samples; the time of a call is divided by divisor
 * (0: n_runs * n_steps, i.e. ns per run-step) */
static void bench_batch_n(size_t n_runs, long n_steps, int reps, const char *label_fmt,
                          long divisor)
{
    aia_ctrl *c0 = malloc(n_runs * sizeof *c0), *c = malloc(n_runs * sizeof *c);
    aia_plant *p0 = malloc(n_runs * sizeof *p0), *p = malloc(n_runs * sizeof *p);
    aia_summary *s = malloc(n_runs * sizeof *s);
    aia_sim_opts o;
    double t[64];
    char label[64];
    size_t i;
    int rep;
    long diverged = 0;
    if (!c0 || !c || !p0 || !p || !s) {
        fprintf(stderr, "out of memory\n");
        exit(1);
    }
    aia_sim_opts_default(&o, n_steps, DT);
    for (i = 0; i < n_runs; i++) { /* a PSO-like population around the nominal gains */
        aia_ctrl_config cfg = nl_aia_pi();
        double f = (double)i / (double)n_runs;
        cfg.kp = (aia_real)(0.5 + 1.5 * f);
        cfg.ki = (aia_real)(0.2 + 0.8 * fmod(7.0 * f, 1.0));
        cfg.k_n = (aia_real)(0.1 + 0.8 * fmod(13.0 * f, 1.0));
        aia_ctrl_init(&c0[i], &cfg);
        make_plant(&p0[i]);
    }
    for (rep = 0; rep < reps; rep++) {
        double t0;
        memcpy(c, c0, n_runs * sizeof *c);
        memcpy(p, p0, n_runs * sizeof *p);
        t0 = now_ns();
        aia_sim_batch(n_runs, c, p, &o, 0, R, 0, NULL, s);
        t[rep] = now_ns() - t0;
    }
    for (i = 0; i < n_runs; i++) {
        diverged += s[i].diverged_at >= 0;
    }
    snprintf(label, sizeof label, label_fmt, n_runs);
    add_result(label, t, reps, divisor > 0 ? divisor : (long)n_runs * n_steps);
    if (diverged) {
        printf("  (%ld of %zu runs diverged)\n", diverged, n_runs);
    }
    free(c0); free(c); free(p0); free(p); free(s);
}

static void bench_batch(size_t n_runs, int reps)
{
    bench_batch_n(n_runs, N_CL, reps,
                  n_runs == 1 ? "aia_sim_batch, %zu run, per step" : "aia_sim_batch, %zu runs, per run-step",
                  0);
}

/* The same closed loop written inline in plain C (libm cosh, no safeguards,
 * no sensor, IAE only), for scale. */
static double plain_loop(double *y_final)
{
    aia_real x0 = 0, x1 = 0, x2 = 0, I = 0, kp = 1, ki = (aia_real)0.5;
    aia_real u = 0, iae = 0, prev_ae = 0, y = 0;
    const aia_real kn = (aia_real)0.5, emax = 2;
    long k;
    for (k = 0; k < N_CL; k++) {
        aia_real e, eb, eta, g, ae, n0, n1, n2;
        y = PC[0] * x0 + PC[1] * x1 + PC[2] * x2;
        e = R[k] - y;
        I = I + DT * e;
        u = kp * e + ki * I;
        eb = e > emax ? emax : (e < -emax ? -emax : e);
#if AIA_REAL_IS_FLOAT
        eta = coshf(kn * eb);
#else
        eta = cosh(kn * eb);
#endif
        g = eta * e;
        kp = kp + DT * (g * e);
        ki = ki + DT * (g * I);
        ae = e >= 0 ? e : -e;
        if (k > 0) {
            iae += (aia_real)0.5 * DT * (prev_ae + ae);
        }
        prev_ae = ae;
        n0 = PA[0] * x0 + PA[1] * x1 + PA[2] * x2 + PB[0] * u;
        n1 = PA[3] * x0 + PA[4] * x1 + PA[5] * x2 + PB[1] * u;
        n2 = PA[6] * x0 + PA[7] * x1 + PA[8] * x2 + PB[2] * u;
        x0 = n0;
        x1 = n1;
        x2 = n2;
    }
    *y_final = (double)y;
    return (double)iae;
}

static void bench_plain(int quick, const aia_summary *ref)
{
    const int reps = quick ? 7 : 51;
    double t[64], iae = 0, yf = 0;
    int rep;
    for (rep = 0; rep < reps; rep++) {
        double t0 = now_ns();
        iae = plain_loop(&yf);
        t[rep] = now_ns() - t0;
        sink = iae;
    }
    add_result("plain inline C loop, same arithmetic", t, reps, N_CL);
    printf("  (plain loop IAE %.9g vs aia_sim_run %.9g: same trajectory)\n", iae,
           (double)ref->iae);
}

/* aia_sim_run against the plain loop, timed alternately (one of each per
 * repeat), so that both see the same load on a shared machine: the ratio of
 * the fastest repeats, and of the medians. */
static void bench_ratio(int quick)
{
    const int reps = quick ? 7 : 51;
    double tr_[64], tp[64], yf = 0, mr, mp;
    aia_ctrl_config cfg = nl_aia_pi();
    aia_sim_opts o;
    aia_summary s;
    int rep;
    aia_sim_opts_default(&o, N_CL, DT);
    for (rep = 0; rep < reps; rep++) {
        double t0;
        tr_[rep] = time_one_run(&cfg, &o, NULL, &s);
        t0 = now_ns();
        sink = plain_loop(&yf);
        tp[rep] = now_ns() - t0;
    }
    mr = tr_[0];
    mp = tp[0];
    for (rep = 1; rep < reps; rep++) {
        if (tr_[rep] < mr) mr = tr_[rep];
        if (tp[rep] < mp) mp = tp[rep];
    }
    printf("  (aia_sim_run / plain loop, alternating: %.2fx fastest, %.2fx median)\n", mr / mp,
           median(tr_, reps) / median(tp, reps));
}

static void write_json(const char *path)
{
    FILE *f = fopen(path, "w");
    int i;
    if (f == NULL) {
        perror(path);
        exit(1);
    }
    fprintf(f, "{\n  \"aia_real\": \"%s\",\n  \"version\": \"%s\",\n",
            AIA_REAL_IS_FLOAT ? "float" : "double", aia_version());
#ifdef __VERSION__
    fprintf(f, "  \"compiler\": \"%s\",\n", __VERSION__);
#endif
    fprintf(f, "  \"clock\": \"%s\",\n  \"results\": [\n",
            use_cpu_clock ? "CLOCK_THREAD_CPUTIME_ID" : "CLOCK_MONOTONIC");
    for (i = 0; i < n_results; i++) {
        fprintf(f,
                "    {\"name\": \"%s\", \"ns_per_step\": %.4f, \"min_ns_per_step\": %.4f, "
                "\"reps\": %d, \"steps_per_rep\": %ld}%s\n",
                results[i].name, results[i].ns, results[i].min_ns, results[i].reps,
                results[i].steps, i + 1 < n_results ? "," : "");
    }
    fprintf(f, "  ]\n}\n");
    fclose(f);
}

int main(int argc, char **argv)
{
    const char *json = NULL;
    int quick = 0, i;
    aia_summary s;
    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--json") == 0 && i + 1 < argc) {
            json = argv[++i];
        } else if (strcmp(argv[i], "--quick") == 0) {
            quick = 1;
        } else if (strcmp(argv[i], "--cpu") == 0) {
            use_cpu_clock = 1;
        } else {
            fprintf(stderr, "usage: %s [--json FILE] [--quick] [--cpu]\n", argv[0]);
            return 2;
        }
    }
    for (i = 0; i < N_CL; i++) {
        R[i] = 1; /* unit step */
    }
    printf("aiactl %s bench, aia_real = %s, clock %s\n", aia_version(),
           AIA_REAL_IS_FLOAT ? "float" : "double",
           use_cpu_clock ? "CLOCK_THREAD_CPUTIME_ID" : "CLOCK_MONOTONIC");
    printf("%-46s %9s %9s %6s %10s\n", "case", "median ns", "min ns", "reps", "steps/rep");
    bench_controllers(quick);
    s = bench_closed_loop(quick);
    if (s.diverged_at >= 0) {
        printf("  (closed loop diverged at %ld)\n", s.diverged_at);
    }
    bench_batch(30, quick ? 3 : 21);
    bench_batch(3000, quick ? 1 : 5);
    bench_batch(1, quick ? 3 : 21);
    bench_batch_n(30, 1, quick ? 11 : 51, "aia_sim_batch call, %zu runs x 1 sample, per call", 1);
    bench_batch_n(3000, 1, quick ? 3 : 21, "aia_sim_batch call, %zu runs x 1 sample, per run", 3000);
    bench_plain(quick, &s);
    bench_ratio(quick);
    if (json) {
        write_json(json);
        printf("wrote %s\n", json);
    }
    return 0;
}
