/*
 * golden_main.c - replay the golden vectors (aiactl.embedded.golden) on the target and
 * compare with the host: float bit for bit (ulp distance, flags, status), and
 * the double build (max |difference| and max |value| per channel, judged by
 * the host against the stated bound).  With GV_WITH_FIXED the fixed-point
 * controller runs the cases marked GV_FIXED and its deviation from double is
 * reported too.
 *
 * Output, one line per case (numbers in decimal, real values as the bits of a
 * float in hex):
 *   GV <name> n=<n> init=<status> ulp_u=.. ulp_kp=.. ulp_ki=.. ulp_kd=.. ulp_eta=..
 *      bad_flags=.. bad_status=.. d_u=.. s_u=.. d_kp=.. s_kp=.. d_ki=.. s_ki=.. d_kd=.. s_kd=..
 *      [fx=<status> fx_bad=.. fx_u=.. fx_kp=.. fx_ki=..]
 * (fx_bad: steps where the fixed-point u, kp, ki or flags differ from the
 * host's, bit for bit; fx_u, fx_kp, fx_ki: max |difference| from double)
 * then "GV_END cases=<n> exact=<m>"; the exit status is the number of cases
 * that are not bit-exact (float, and fixed point where the case has it).
 */
#include <math.h>
#include <string.h>

#include "fw.h"
#include "aiactl/aia_controller.h"
#ifdef GV_WITH_FIXED
#include "aiactl/aia_fixed.h"
#endif
#include "golden_vectors.h"

static uint32_t gv_key(float f)
{
    uint32_t b;
    memcpy(&b, &f, sizeof b);
    return (b & 0x80000000u) ? ~b : (b | 0x80000000u);
}

/* distance in units in the last place; 0 for equal values (also +0/-0) and two NaNs */
static uint32_t gv_ulp(float a, float b)
{
    uint32_t ka, kb;
    if (a == b || (a != a && b != b)) {
        return 0;
    }
    if (a != a || b != b) {
        return 0xFFFFFFFFu;
    }
    ka = gv_key(a);
    kb = gv_key(b);
    return ka > kb ? ka - kb : kb - ka;
}

typedef struct {
    double dmax, scale;
} gv_dev;

static void gv_dev_add(gv_dev *d, double got, double want)
{
    double diff;
    if (!isfinite(got) || !isfinite(want)) {
        return;
    }
    diff = fabs(got - want);
    if (diff > d->dmax) {
        d->dmax = diff;
    }
    if (fabs(want) > d->scale) {
        d->scale = fabs(want);
    }
}

static void gv_put_kv_u(const char *key, uint32_t v)
{
    fw_puts(" ");
    fw_puts(key);
    fw_puts("=");
    fw_put_u32(v);
}

static void gv_put_kv_f(const char *key, double v)
{
    fw_puts(" ");
    fw_puts(key);
    fw_puts("=");
    fw_put_f32bits((float)v);
}

static float gv_at(const float *a, unsigned int k)
{
    return a ? a[k] : 0.0f;
}

static double gv_atd(const double *a, unsigned int k)
{
    return a ? a[k] : 0.0;
}

static aia_ctrl ctl;

int main(void)
{
    unsigned int i, k, exact = 0;
    fw_puts("GV_BEGIN\n");
    for (i = 0; i < GV_N_CASES; i++) {
        const gv_case *g = &gv_cases[i];
        uint32_t ulp[5] = {0, 0, 0, 0, 0};
        uint32_t bad_flags = 0, bad_status = 0;
        gv_dev dev[4];
        aia_status init;
        int is_exact;
        memset(dev, 0, sizeof dev);
        init = aia_ctrl_init(&ctl, &g->cfg);
        if (init == AIA_OK) {
            for (k = 0; k < g->n; k++) {
                aia_real u = 0;
                aia_status st = aia_ctrl_step(&ctl, g->r[k], g->y[k], &u);
                uint32_t d;
                d = gv_ulp(u, g->u[k]);
                ulp[0] = d > ulp[0] ? d : ulp[0];
                d = gv_ulp(ctl.kp, g->kp[k]);
                ulp[1] = d > ulp[1] ? d : ulp[1];
                d = gv_ulp(ctl.ki, g->ki[k]);
                ulp[2] = d > ulp[2] ? d : ulp[2];
                d = gv_ulp(ctl.kd, gv_at(g->kd, k));
                ulp[3] = d > ulp[3] ? d : ulp[3];
                d = gv_ulp(ctl.eta, gv_at(g->eta, k));
                ulp[4] = d > ulp[4] ? d : ulp[4];
                bad_flags += ctl.flags != g->flags[k];
                bad_status += (int)st != g->status[k];
                gv_dev_add(&dev[0], u, g->u_d[k]);
                gv_dev_add(&dev[1], ctl.kp, g->kp_d[k]);
                gv_dev_add(&dev[2], ctl.ki, g->ki_d[k]);
                gv_dev_add(&dev[3], ctl.kd, gv_atd(g->kd_d, k));
            }
        }
        is_exact = init == AIA_OK && (ulp[0] | ulp[1] | ulp[2] | ulp[3] | ulp[4] | bad_flags | bad_status) == 0;
        fw_puts("GV ");
        fw_puts(g->name);
        gv_put_kv_u("n", g->n);
        fw_puts(" init=");
        fw_put_i32(init);
        gv_put_kv_u("ulp_u", ulp[0]);
        gv_put_kv_u("ulp_kp", ulp[1]);
        gv_put_kv_u("ulp_ki", ulp[2]);
        gv_put_kv_u("ulp_kd", ulp[3]);
        gv_put_kv_u("ulp_eta", ulp[4]);
        gv_put_kv_u("bad_flags", bad_flags);
        gv_put_kv_u("bad_status", bad_status);
        gv_put_kv_f("d_u", dev[0].dmax);
        gv_put_kv_f("s_u", dev[0].scale);
        gv_put_kv_f("d_kp", dev[1].dmax);
        gv_put_kv_f("s_kp", dev[1].scale);
        gv_put_kv_f("d_ki", dev[2].dmax);
        gv_put_kv_f("s_ki", dev[2].scale);
        gv_put_kv_f("d_kd", dev[3].dmax);
        gv_put_kv_f("s_kd", dev[3].scale);
#ifdef GV_WITH_FIXED
        if (g->opts & GV_FIXED) {
            static aia_fx_ctrl fx;
            aia_fx_config fcfg;
            gv_dev fdev[3];
            uint32_t fx_bad = 0;
            aia_status fst = aia_fx_config_from_real(&fcfg, &g->cfg);
            memset(fdev, 0, sizeof fdev);
            if (fst == AIA_OK) {
                fst = aia_fx_init(&fx, &fcfg);
            }
            if (fst == AIA_OK) {
                for (k = 0; k < g->n; k++) {
                    aia_q16 u;
                    aia_fx_step(&fx, aia_fx_from_real(g->r[k]), aia_fx_from_real(g->y[k]), &u);
                    gv_dev_add(&fdev[0], (double)u / 65536.0, g->u_d[k]);
                    gv_dev_add(&fdev[1], (double)fx.kp / 4294967296.0, g->kp_d[k]);
                    gv_dev_add(&fdev[2], (double)fx.ki / 4294967296.0, g->ki_d[k]);
                    fx_bad += g->fx_u == NULL || u != g->fx_u[k] || fx.kp != g->fx_kp[k] ||
                              fx.ki != g->fx_ki[k] || fx.flags != g->fx_flags[k];
                }
            }
            fw_puts(" fx=");
            fw_put_i32(fst);
            gv_put_kv_u("fx_bad", fx_bad);
            is_exact = is_exact && fst == AIA_OK && fx_bad == 0;
            gv_put_kv_f("fx_u", fdev[0].dmax);
            gv_put_kv_f("fx_kp", fdev[1].dmax);
            gv_put_kv_f("fx_ki", fdev[2].dmax);
        }
#endif
        fw_puts("\n");
        exact += is_exact;
    }
    fw_puts("GV_END cases=");
    fw_put_u32(GV_N_CASES);
    fw_puts(" exact=");
    fw_put_u32(exact);
    fw_puts("\n");
    return (int)(GV_N_CASES - exact);
}
