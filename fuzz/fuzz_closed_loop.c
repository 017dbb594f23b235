/*
 * libFuzzer target: the linear plant and the closed loop.  A plant from the
 * input (order, matrices, sub-steps: any values), sometimes with its struct
 * corrupted after aia_lss_init (defect 6); a controller, simulation options
 * and a reference from the input.  Promises checked:
 *  - aia_lss_init returns the documented status for each bad argument, and
 *    every entry point refuses a struct aia_lss_init did not build (or whose
 *    order / sub-steps were changed) without reading past its arrays (ASan);
 *  - aia_sim_run equals aia_ctrl_step + aia_plant_output / aia_plant_advance,
 *    bit for bit (sensor off), and reports divergence as documented: the
 *    traces are finite before diverged_at and NaN from it, n_faults counts
 *    the faulted samples;
 *  - every run of aia_sim_batch (a mix of 5 controllers, kernel and scalar
 *    paths) equals aia_sim_run of the same run, bit for bit.
 */
#include "fuzz_common.h"

#define NMAX 32
#define NRUN 5

typedef struct {
    aia_real y[NMAX], ym[NMAX], u[NMAX], kp[NMAX], ki[NMAX];
    unsigned int flags[NMAX];
} traces;

static void trace_bind(aia_trace *t, traces *b)
{
    memset(t, 0, sizeof *t);
    t->y = b->y;
    t->ym = b->ym;
    t->u = b->u;
    t->kp = b->kp;
    t->ki = b->ki;
    t->flags = b->flags;
}

static int same_summary(const aia_summary *a, const aia_summary *b)
{
    return fz_same(a->iae, b->iae) && fz_same(a->ise, b->ise) && fz_same(a->itae, b->itae) &&
           fz_same(a->itse, b->itse) && fz_same(a->overshoot, b->overshoot) &&
           fz_same(a->rise_time, b->rise_time) && fz_same(a->settling_time, b->settling_time) &&
           fz_same(a->final_error, b->final_error) && fz_same(a->max_abs_u, b->max_abs_u) &&
           fz_same(a->time_saturated, b->time_saturated) && fz_same(a->final_kp, b->final_kp) &&
           fz_same(a->final_ki, b->final_ki) && a->n_faults == b->n_faults &&
           a->diverged_at == b->diverged_at;
}

static int same_traces(const traces *a, const traces *b, long n)
{
    long k;
    for (k = 0; k < n; k++) {
        if (!fz_same(a->y[k], b->y[k]) || !fz_same(a->ym[k], b->ym[k]) || !fz_same(a->u[k], b->u[k]) ||
            !fz_same(a->kp[k], b->kp[k]) || !fz_same(a->ki[k], b->ki[k]) || a->flags[k] != b->flags[k]) {
            return 0;
        }
    }
    return 1;
}

/* the status aia_lss_init documents for these arguments */
static aia_status lss_expected(int n, const aia_real *A, const aia_real *B, const aia_real *C,
                               aia_real D, const aia_real *x0, int substeps)
{
    int i;
    if (n < 1 || n > AIA_MAX_ORDER) return AIA_ERR_PLANT_ORDER;
    if (substeps < 1 || substeps > AIA_MAX_SUBSTEPS) return AIA_ERR_SUBSTEPS;
    for (i = 0; i < n * n; i++) {
        if (!isfinite(A[i])) return AIA_ERR_PLANT_VALUE;
    }
    for (i = 0; i < n; i++) {
        if (!isfinite(B[i]) || !isfinite(C[i]) || (x0 && !isfinite(x0[i]))) return AIA_ERR_PLANT_VALUE;
    }
    return isfinite(D) ? AIA_OK : AIA_ERR_PLANT_VALUE;
}

/* a struct with a changed order, sub-step count, marker or kind is refused
 * by every entry point, or (if the change left it valid) accepted */
static void corrupted(fz_in *in, const aia_plant *good, const aia_ctrl *c0, const aia_sim_opts *o,
                      const aia_real *r)
{
    aia_plant p = *good;
    aia_ctrl c = *c0;
    aia_real y;
    aia_status st, st2;
    const unsigned what = fz_u8(in);
    const int v = (int)(int32_t)fz_bytes(in, 4);
    switch (what & 3u) {
    case 0: p.m.lss.n = v; break;
    case 1: p.m.lss.substeps = v; break;
    case 2: p.m.lss.magic = (unsigned int)v; break;
    default: p.kind = v; break;
    }
    st = aia_plant_check(&p, o->dt);
    FZ_PROMISE(aia_plant_output(&p, 0, &y) == st);
    FZ_PROMISE(aia_plant_reset(&p) == st);
    if (st != AIA_OK) {
        FZ_PROMISE(st < 0);
        FZ_PROMISE(aia_plant_advance(&p, 1, o->dt) == st);
        /* the options are checked first: their error may come instead */
        st2 = aia_sim_run(&c, &p, o, r, NULL, NULL);
        FZ_PROMISE(st2 == st || st2 == AIA_ERR_SIM_OPTIONS || st2 == AIA_ERR_DT);
        FZ_PROMISE(aia_sim_batch(1, &c, &p, o, 0, r, 0, NULL, NULL) == st2);
    } else {
        FZ_PROMISE(p.m.lss.n >= 1 && p.m.lss.n <= AIA_MAX_ORDER && p.m.lss.substeps >= 1 &&
                   p.m.lss.substeps <= AIA_MAX_SUBSTEPS);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_in in = {data, size};
    aia_real A[AIA_MAX_ORDER * AIA_MAX_ORDER], B[AIA_MAX_ORDER], C[AIA_MAX_ORDER], x0[AIA_MAX_ORDER];
    aia_real D, r[NMAX];
    aia_lss l;
    aia_plant plant, p1, p2, pb[NRUN];
    aia_ctrl_config cfg;
    aia_ctrl c0, c1, c2, cb[NRUN];
    aia_sim_opts o;
    aia_summary s1, sb[NRUN], sr;
    aia_trace t1, tb[NRUN];
    static traces b1, b2, bb[NRUN];
    aia_status st, st_exp;
    const unsigned mode = fz_u8(&in);
    const int n = (mode & 0x80u) ? fz_int(&in, -1, AIA_MAX_ORDER + 1) : 1 + (int)(fz_u8(&in) % 4u);
    const int substeps = (mode & 0x40u) ? fz_int(&in, -2, AIA_MAX_SUBSTEPS + 2) : 1 + (int)(fz_u8(&in) % 3u);
    const int nn = (n >= 1 && n <= AIA_MAX_ORDER) ? n : 1;
    const int with_x0 = (mode & 0x20u) != 0;
    long k, nsteps;
    int i, j;

    for (i = 0; i < nn * nn; i++) {
        /* a diagonal-dominant stable-ish A unless the input says otherwise */
        A[i] = (mode & 0x10u) ? fz_real(&in) : (aia_real)(fz_moderate(&in) / (64.0 * nn));
        if (!(mode & 0x10u) && i % (nn + 1) == 0) {
            A[i] += (aia_real)0.9;
        }
    }
    for (i = 0; i < nn; i++) {
        B[i] = fz_real(&in);
        C[i] = fz_real(&in);
        x0[i] = (mode & 0x10u) ? fz_real(&in) : 0;
    }
    D = (mode & 0x08u) ? fz_real(&in) : 0;
    st = aia_lss_init(&l, n, A, B, C, D, with_x0 ? x0 : NULL, substeps);
    st_exp = lss_expected(n, A, B, C, D, with_x0 ? x0 : NULL, substeps);
    FZ_PROMISE(st == st_exp);
    if (st != AIA_OK) {
        return 0;
    }
    if (substeps > 3) {
        /* many sub-steps were accepted; the runs take a few (the work of an input stays small) */
        FZ_PROMISE(aia_lss_init(&l, n, A, B, C, D, with_x0 ? x0 : NULL, 1 + substeps % 3) == AIA_OK);
    }
    FZ_PROMISE(aia_plant_from_lss(&plant, &l) == AIA_OK);

    fz_ctrl_config(&in, &cfg);
    if (aia_ctrl_init(&c0, &cfg) != AIA_OK) {
        return 0;
    }
    nsteps = (mode & 0x04u) ? fz_int(&in, -1, NMAX) : 16 + fz_int(&in, 0, NMAX - 16);
    aia_sim_opts_default(&o, nsteps, cfg.dt);
    if (mode & 0x02u) {
        const unsigned s = fz_u8(&in);
        if (s & 1u) o.y_quantum = fz_real(&in);
        if (s & 2u) o.noise_std = fz_real(&in);
        if (s & 4u) o.delay_samples = fz_int(&in, -1, AIA_MAX_DELAY + 1);
        if (s & 8u) o.diverge_limit = fz_real(&in);
        if (s & 16u) o.settle_band = fz_real(&in);
        if (s & 32u) o.y_initial = fz_real(&in);
        o.noise_seed = fz_bytes(&in, 8);
    }
    for (k = 0; k < NMAX; k++) {
        r[k] = (k < 4 || (fz_u8(&in) & 1u)) ? fz_real(&in) : r[k - 1];
    }
    if (mode & 0x01u) {
        corrupted(&in, &plant, &c0, &o, r);
    }

    /* one run, with traces */
    c1 = c0;
    p1 = plant;
    trace_bind(&t1, &b1);
    st = aia_sim_run(&c1, &p1, &o, r, &t1, &s1);
    if (st < 0) {
        /* only the options can be wrong here */
        FZ_PROMISE(st == AIA_ERR_SIM_OPTIONS || st == AIA_ERR_DT);
        return 0;
    }
    FZ_PROMISE(st == AIA_OK || st == AIA_WARN_DIVERGED);
    FZ_PROMISE((st == AIA_WARN_DIVERGED) == (s1.diverged_at >= 0));
    FZ_PROMISE(s1.diverged_at >= -1 && s1.diverged_at < nsteps);
    {
        const long stop = s1.diverged_at >= 0 ? s1.diverged_at : nsteps;
        long faults = 0;
        for (k = 0; k < nsteps; k++) {
            if (k < stop) {
                FZ_PROMISE(isfinite(b1.y[k]) && isfinite(b1.u[k]));
                faults += (b1.flags[k] & AIA_FLAG_FAULT) != 0;
            } else {
                FZ_PROMISE(isnan(b1.y[k]) && isnan(b1.u[k]) && b1.flags[k] == 0);
            }
        }
        FZ_PROMISE(faults == s1.n_faults);
    }

    /* the same run by hand: aia_ctrl_step and the plant, sensor off */
    if (o.y_quantum == 0 && o.noise_std == 0 && o.delay_samples == 0) {
        aia_real u_held = c0.u, y = 0, u = 0;
        const long stop = s1.diverged_at >= 0 ? s1.diverged_at : nsteps;
        c2 = c0;
        p2 = plant;
        for (k = 0; k < stop; k++) {
            FZ_PROMISE(aia_plant_output(&p2, u_held, &y) == AIA_OK);
            FZ_PROMISE(fz_same(y, b1.y[k]));
            st = aia_ctrl_step(&c2, r[k], y, &u);
            FZ_PROMISE(fz_same(u, b1.u[k]) && c2.flags == b1.flags[k]);
            FZ_PROMISE(aia_plant_advance(&p2, u, o.dt) == AIA_OK);
            u_held = u;
        }
        if (s1.diverged_at < 0) {
            for (j = 0; j < nn; j++) {
                FZ_PROMISE(fz_same(p2.m.lss.x[j], p1.m.lss.x[j]));
            }
        }
    }

    /* a batch of NRUN runs (gains scaled per run) equals NRUN single runs
     * (every other input: the batch is most of the work) */
    if (!(fz_u8(&in) & 1u)) {
        return 0;
    }
    for (i = 0; i < NRUN; i++) {
        aia_ctrl_config ci = cfg;
        ci.kp = cfg.kp * (aia_real)(1 + i) * (aia_real)0.5;
        pb[i] = plant;
        if (aia_ctrl_init(&cb[i], &ci) != AIA_OK) {
            cb[i] = c0;
        }
        trace_bind(&tb[i], &bb[i]);
    }
    st = aia_sim_batch(NRUN, cb, pb, &o, 0, r, 0, tb, sb);
    FZ_PROMISE(st == AIA_OK);
    for (i = 0; i < NRUN; i++) {
        aia_ctrl_config ci = cfg;
        aia_trace t2;
        ci.kp = cfg.kp * (aia_real)(1 + i) * (aia_real)0.5;
        p2 = plant;
        if (aia_ctrl_init(&c2, &ci) != AIA_OK) {
            c2 = c0;
        }
        trace_bind(&t2, &b2);
        st = aia_sim_run(&c2, &p2, &o, r, &t2, &sr);
        FZ_PROMISE(st == AIA_OK || st == AIA_WARN_DIVERGED);
        FZ_PROMISE(same_summary(&sr, &sb[i]));
        FZ_PROMISE(same_traces(&b2, &bb[i], nsteps));
        FZ_PROMISE(fz_same(c2.kp, cb[i].kp) && fz_same(c2.integ, cb[i].integ) && fz_same(c2.u, cb[i].u));
        for (j = 0; j < nn; j++) {
            FZ_PROMISE(fz_same(p2.m.lss.x[j], pb[i].m.lss.x[j]));
        }
    }
    return 0;
}
