/*
 * Where the pneumatic plant's work goes per 1 ms control sample, counted (not timed) on the two
 * cases of bench_pneu (pneu_cases.h), one run at a time (aia_sim_run; a batch gives the same bits):
 * each call of aia_pneu_advance (one control sample) is classed by what the plant did in it,
 *  - sliding: the piston slides over some part of the sample (it may stick or break away in it);
 *  - stuck, valves closed: stuck all the sample, both valves physically closed (P2 under the leak);
 *  - stuck, a valve open: stuck all the sample, a valve open over some part of it;
 * and for each class: the share of the samples, the passes per sample (the event loop's segments:
 * more than one when a PWM command edge, a valve's completion or the period's end falls inside the
 * sample), the Dormand-Prince trial steps per sample (six evaluations of the derivative each, one
 * more where a segment starts), the rejected and the event-locating retries, and the segments taken
 * by the one-step leak update (leak_step).  This file includes core/src/aia_pneumatic.c to count
 * inside it; aia_pneu_advance is replaced by the same loop with counters (the library's own object
 * is not linked: this unit defines every symbol of it).
 *
 *   pneu_phases [--runs N] [--tol T]       (default 16 runs per case, rk_tol 1e-6)
 */
#define aia_pneu_advance aia_pneu_advance_uncounted
#include "../../core/src/aia_pneumatic.c"
#undef aia_pneu_advance

#include "pneu_cases.h"

aia_status aia_pneu_advance(aia_pneu *s, aia_real u, aia_real dt);

enum { PH_SLIDE, PH_CLOSED, PH_OPEN, PH_N };

typedef struct {
    long samples, passes, trials, rejected, retries, leak;
} phase_count;

static phase_count counts[PH_N];

/* aia_pneu_advance (the same calls in the same order: the same bits) with the counters */
aia_status aia_pneu_advance(aia_pneu *s, aia_real u, aia_real dt)
{
    pneu_lane L, *w = &L;
    long trials = 0, rejected = 0, retries = 0, leak = 0;
    int slid, open;
    phase_count *c;
    memset(&L, 0, sizeof L); /* L.pass from 0, also where lane_begin refuses the call */
    lane_begin(&L, s, u, dt);
    slid = !s->stuck;
    open = s->open_in || s->open_out;
    for (;;) {
        if (!lane_run(&L)) {
            break;
        }
        {
            const aia_real before = L.h_seg;
            trials++;
            slid |= !L.stuck;
            open |= L.in || L.out;
            dp_trials(&w, 1);
            ie_after(&L);
            if (L.h_seg == before) {
                if (L.err > 1) {
                    rejected++;
                } else {
                    retries++;
                }
            }
            slid |= !s->stuck;
        }
    }
    slid |= !s->stuck;
    open |= s->open_in || s->open_out;
    if (!slid && !open && s->p.rk_tol > 0) {
        leak = L.pass; /* every segment of a held sample: one leak step (or nothing, no leak) */
    }
    c = &counts[slid ? PH_SLIDE : (open ? PH_OPEN : PH_CLOSED)];
    c->samples++;
    c->passes += L.pass;
    c->trials += trials;
    c->rejected += rejected;
    c->retries += retries;
    c->leak += leak;
    return L.ret;
}

int main(int argc, char **argv)
{
    static const char *const names[PH_N] = {"sliding", "stuck, valves closed", "stuck, a valve open"};
    int runs = 16, i, c, q;
    double tol = 1e-6;
    for (i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--runs") && i + 1 < argc) {
            runs = atoi(argv[++i]);
        } else if (!strcmp(argv[i], "--tol") && i + 1 < argc) {
            tol = atof(argv[++i]);
        }
    }
    printf("rk_tol %g, %d runs of 10 s at 1 ms per case, one run at a time\n", tol, runs);
    printf("%-12s %-22s %9s %12s %12s %10s %10s %12s\n", "case", "phase", "samples", "passes/smp",
           "trials/smp", "rejected", "retries", "leak steps");
    for (c = 0; c < 2; c++) {
        aia_real *ref = malloc(sizeof *ref * (size_t)NS);
        phase_count all;
        memset(counts, 0, sizeof counts);
        memset(&all, 0, sizeof all);
        rng_s = 12345;
        for (i = 0; i < runs; i++) {
            run_t r;
            setup(&r, c, tol, (uint64_t)i + 1, ref);
            aia_sim_run(&r.c, &r.p, &r.o, ref, NULL, &r.s);
        }
        for (q = 0; q < PH_N; q++) {
            all.samples += counts[q].samples;
        }
        for (q = 0; q <= PH_N; q++) {
            const phase_count *k = q < PH_N ? &counts[q] : &all;
            const double n = k->samples > 0 ? (double)k->samples : 1.0;
            if (q == PH_N) {
                int j;
                for (j = 0; j < PH_N; j++) {
                    all.passes += counts[j].passes;
                    all.trials += counts[j].trials;
                    all.rejected += counts[j].rejected;
                    all.retries += counts[j].retries;
                    all.leak += counts[j].leak;
                }
            }
            printf("%-12s %-22s %8.1f%% %12.3f %12.3f %10.4f %10.4f %12.3f\n", c ? "sweep" : "chattering",
                   q < PH_N ? names[q] : "all", 100.0 * (double)k->samples / (double)all.samples,
                   (double)k->passes / n, (double)k->trials / n, (double)k->rejected / n,
                   (double)k->retries / n, (double)k->leak / n);
        }
        free(ref);
    }
    return 0;
}
