/*
 * The pneumatic plant in closed loop, timed in C (docs/performance.md, "The physics plant"):
 *  - chattering: the default plant, the paper's PI (27, 3.5) with valve limits +-100 %, encoder
 *    0.01 mm and noise 0.005 mm, 10 s at 1 ms, step 0 -> 100 mm;
 *  - sweep: the same controller and sensor, mass +-30 %, supply +-10 %, friction +-30 %, steps of
 *    10-150 mm anywhere in the stroke (bench/bench_sweep.py's physics sweep).
 * Each case is timed one run at a time (aia_sim_run) and as one aia_sim_batch call, with the
 * plant's integrator as given (--tol T sets rk_tol on every plant).  CPU time of the thread.
 *
 *   bench_pneu [--runs N] [--tol T] [--rounds R]
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "aiactl/aiactl.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#include "pneu_cases.h"

int main(int argc, char **argv)
{
    int runs = 32, rounds = 3, i, c, q;
    double tol = 0;
    for (i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--runs") && i + 1 < argc) {
            runs = atoi(argv[++i]);
        } else if (!strcmp(argv[i], "--tol") && i + 1 < argc) {
            tol = atof(argv[++i]);
        } else if (!strcmp(argv[i], "--rounds") && i + 1 < argc) {
            rounds = atoi(argv[++i]);
        }
    }
    printf("%-12s %-8s %10s %12s\n", "case", "path", "ms/run", "RTF per core");
    for (c = 0; c < 2; c++) {
        run_t *r = malloc(sizeof *r * (size_t)runs), *b = malloc(sizeof *b * (size_t)runs);
        aia_real *ref = malloc(sizeof *ref * (size_t)NS * (size_t)runs);
        aia_ctrl *cs = malloc(sizeof *cs * (size_t)runs);
        aia_plant *ps = malloc(sizeof *ps * (size_t)runs);
        aia_sim_opts *os = malloc(sizeof *os * (size_t)runs);
        aia_summary *ss = malloc(sizeof *ss * (size_t)runs);
        double best_s = 1e30, best_b = 1e30;
        rng_s = 12345;
        for (i = 0; i < runs; i++) {
            setup(&r[i], c, tol, (uint64_t)i + 1, ref + (size_t)i * NS);
        }
        for (q = 0; q < rounds; q++) {
            double t0, t1;
            memcpy(b, r, sizeof *b * (size_t)runs);
            t0 = now();
            for (i = 0; i < runs; i++) {
                aia_sim_run(&b[i].c, &b[i].p, &b[i].o, ref + (size_t)i * NS, NULL, &b[i].s);
            }
            t1 = now();
            if (t1 - t0 < best_s) best_s = t1 - t0;
            for (i = 0; i < runs; i++) {
                cs[i] = r[i].c;
                ps[i] = r[i].p;
                os[i] = r[i].o;
            }
            t0 = now();
            aia_sim_batch((size_t)runs, cs, ps, os, 1, ref, NS, NULL, ss);
            t1 = now();
            if (t1 - t0 < best_b) best_b = t1 - t0;
            for (i = 0; i < runs; i++) {
                if (memcmp(&ss[i], &b[i].s, sizeof ss[i]) != 0) {
                    fprintf(stderr, "batch != single at run %d\n", i);
                    return 1;
                }
            }
        }
        printf("%-12s %-8s %10.3f %12.0f\n", c ? "sweep" : "chattering", "single", 1e3 * best_s / runs,
               T_END * runs / best_s);
        printf("%-12s %-8s %10.3f %12.0f\n", c ? "sweep" : "chattering", "batch", 1e3 * best_b / runs,
               T_END * runs / best_b);
        {
            double iae = 0;
            for (i = 0; i < runs; i++) iae += b[i].s.iae;
            printf("  mean IAE %.9g  final |e| run0 %.6g\n", iae / runs, b[0].s.final_error);
        }
        free(r); free(b); free(ref); free(cs); free(ps); free(os); free(ss);
    }
    return 0;
}
