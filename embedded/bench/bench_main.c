/*
 * bench_main.c - instructions per controller step on the target, counted by
 * QEMU: run with -icount shift=10 (one instruction = 1024 ns of virtual time)
 * and SysTick on the 25 MHz processor clock, so one instruction is 25.6
 * SysTick counts and a step's instruction count is (counts / 25.6) to
 * +-0.04.  Each step is timed alone; the cost of reading the counter with
 * nothing in between is subtracted, so the figure is one call of
 * aia_ctrl_step() (or aia_fx_step()) including argument passing and every
 * soft-float or libm routine it calls.
 *
 * Inputs: the golden vectors (the paper's closed loop and the edge cases).
 * Output, per case: "BENCH <name> n=<n> ticks=<sum> min=<ticks> max=<ticks>"
 * and for fixed-point cases a second line "BENCHFX <name> ...".  The counts
 * are SysTick ticks; the host divides by 25.6.
 */
#include <string.h>

#include "fw.h"
#include "aiactl/aia_controller.h"
#include "aiactl/aia_fixed.h"
#include "golden_vectors.h"

static aia_ctrl ctl;
static aia_fx_ctrl fx;
static aia_q16 rq[1024], yq[1024];

static uint32_t systick_delta(uint32_t a, uint32_t b)
{
    return (a - b) & 0x00FFFFFFu; /* down-counter */
}

static uint32_t overhead(void)
{
    uint32_t best = 0xFFFFFFFFu, i;
    for (i = 0; i < 16; i++) {
        uint32_t a = FW_SYST_CVR;
        uint32_t b = FW_SYST_CVR;
        uint32_t d = systick_delta(a, b);
        best = d < best ? d : best;
    }
    return best;
}

static void report(const char *tag, const char *name, uint32_t n, uint32_t sum_hi, uint32_t sum_lo,
                   uint32_t mn, uint32_t mx, uint32_t ovh)
{
    fw_puts(tag);
    fw_puts(" ");
    fw_puts(name);
    fw_puts(" n=");
    fw_put_u32(n);
    fw_puts(" sum_hi=");
    fw_put_u32(sum_hi);
    fw_puts(" sum_lo=");
    fw_put_u32(sum_lo);
    fw_puts(" min=");
    fw_put_u32(mn);
    fw_puts(" max=");
    fw_put_u32(mx);
    fw_puts(" overhead=");
    fw_put_u32(ovh);
    fw_puts("\n");
}

/* Times `call` on each of the case's g->n steps (u of type U; r, y of type R
 * from the arrays rs, ys) into sum, mn and mx.  A macro, not a function: the
 * compiler schedules the loop, and so what falls between the two counter
 * reads, as in a loop written out. */
#define TIME_STEPS(U, R, rs, ys, call)          \
    do {                                        \
        sum = 0;                                \
        mn = 0xFFFFFFFFu;                       \
        mx = 0;                                 \
        for (k = 0; k < g->n; k++) {            \
            U u;                                \
            R r = (rs)[k], y = (ys)[k];         \
            uint32_t a, b, d;                   \
            a = FW_SYST_CVR;                    \
            call;                               \
            b = FW_SYST_CVR;                    \
            d = systick_delta(a, b) - ovh;      \
            sum += d;                           \
            mn = d < mn ? d : mn;               \
            mx = d > mx ? d : mx;               \
        }                                       \
    } while (0)

int main(void)
{
    unsigned int i, k;
    uint32_t ovh;
    FW_SYST_RVR = 0x00FFFFFFu;
    FW_SYST_CVR = 0;
    FW_SYST_CSR = 5u; /* enable, processor clock, no interrupt */
    ovh = overhead();
    fw_puts("BENCH_BEGIN\n");
    {
        /* calibration: fw_calib_100() is 102 instructions with its BL */
        uint32_t a = FW_SYST_CVR, b;
        fw_calib_100();
        b = FW_SYST_CVR;
        fw_puts("CALIB ticks=");
        fw_put_u32(systick_delta(a, b) - ovh);
        fw_puts(" expected_insns=102\n");
    }
    for (i = 0; i < GV_N_CASES; i++) {
        const gv_case *g = &gv_cases[i];
        uint64_t sum;
        uint32_t mn, mx;
        if (aia_ctrl_init(&ctl, &g->cfg) != AIA_OK) {
            fw_puts("BENCH_INIT_FAILED\n");
            return 1;
        }
        TIME_STEPS(aia_real, float, g->r, g->y, aia_ctrl_step(&ctl, r, y, &u));
        report("BENCH", g->name, g->n, (uint32_t)(sum >> 32), (uint32_t)sum, mn, mx, ovh);
        if ((g->opts & GV_FIXED) && g->n <= 1024u) {
            aia_fx_config fcfg;
            if (aia_fx_config_from_real(&fcfg, &g->cfg) != AIA_OK || aia_fx_init(&fx, &fcfg) != AIA_OK) {
                fw_puts("BENCH_FX_INIT_FAILED\n");
                return 1;
            }
            for (k = 0; k < g->n; k++) {
                rq[k] = aia_fx_from_real(g->r[k]);
                yq[k] = aia_fx_from_real(g->y[k]);
            }
            TIME_STEPS(aia_q16, aia_q16, rq, yq, aia_fx_step(&fx, r, y, &u));
            report("BENCHFX", g->name, g->n, (uint32_t)(sum >> 32), (uint32_t)sum, mn, mx, ovh);
        }
    }
    fw_puts("BENCH_END\n");
    return 0;
}
