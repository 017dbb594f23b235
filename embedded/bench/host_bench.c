/*
 * host_bench.c - instructions per controller step on the host, counted by
 * valgrind's callgrind: run under
 *   valgrind --tool=callgrind --collect-atstart=no \
 *            --toggle-collect=aia_ctrl_step --toggle-collect=aia_fx_step ./host_bench
 * Each case is followed by CALLGRIND_DUMP_STATS_AT("<case>") (fixed-point
 * runs by "fx:<case>"), so every dump holds the instructions executed inside
 * the step function (and its callees) for that case's n steps.
 * Built from the same golden vectors as the target benchmark, in the double
 * and the float build (GV_ALLOW_DOUBLE lets the float vectors drive the
 * double build).
 */
#include <stdio.h>
#include <string.h>

#include <valgrind/callgrind.h>

#include "aiactl/aia_controller.h"
#include "aiactl/aia_fixed.h"
#include "golden_vectors.h"

static aia_ctrl ctl;
static aia_fx_ctrl fx;
static aia_q16 rq[4096], yq[4096];
volatile double sink;

int main(void)
{
    unsigned int i, k;
    char label[96];
    CALLGRIND_ZERO_STATS;
    for (i = 0; i < GV_N_CASES; i++) {
        const gv_case *g = &gv_cases[i];
        aia_ctrl_config cfg = g->cfg;
        if (aia_ctrl_init(&ctl, &cfg) != AIA_OK) {
            fprintf(stderr, "init failed: %s\n", g->name);
            return 1;
        }
        CALLGRIND_ZERO_STATS;
        for (k = 0; k < g->n; k++) {
            aia_real u;
            aia_ctrl_step(&ctl, g->r[k], g->y[k], &u);
            sink = u;
        }
        snprintf(label, sizeof label, "%s n=%u", g->name, g->n);
        CALLGRIND_DUMP_STATS_AT(label);
        if ((g->opts & GV_FIXED) && g->n <= 4096u) {
            aia_fx_config fcfg;
            if (aia_fx_config_from_real(&fcfg, &cfg) != AIA_OK || aia_fx_init(&fx, &fcfg) != AIA_OK) {
                fprintf(stderr, "fixed init failed: %s\n", g->name);
                return 1;
            }
            for (k = 0; k < g->n; k++) {
                rq[k] = aia_fx_from_real(g->r[k]);
                yq[k] = aia_fx_from_real(g->y[k]);
            }
            CALLGRIND_ZERO_STATS;
            for (k = 0; k < g->n; k++) {
                aia_q16 u;
                aia_fx_step(&fx, rq[k], yq[k], &u);
                sink = u;
            }
            snprintf(label, sizeof label, "fx:%s n=%u", g->name, g->n);
            CALLGRIND_DUMP_STATS_AT(label);
        }
    }
    printf("host_bench: %u cases\n", GV_N_CASES);
    return 0;
}
