/* Closed-loop simulation: one run and batches (see aiactl/aia_sim.h). */
#include <math.h>
#include <string.h>

#include "aiactl/aia_sim.h"

#if AIA_REAL_IS_FLOAT
#define AIA_NAN ((aia_real)NAN)
#else
#define AIA_NAN ((aia_real)NAN)
#endif

aia_status aia_sim_opts_default(aia_sim_opts *opts, long n_steps, aia_real dt)
{
    if (opts == NULL) {
        return AIA_ERR_NULL;
    }
    memset(opts, 0, sizeof *opts);
    opts->n_steps = n_steps;
    opts->dt = dt;
    opts->y_quantum = 0;
    opts->noise_std = 0;
    opts->noise_seed = 0;
    opts->delay_samples = 0;
    opts->diverge_limit = INFINITY;
    opts->y_initial = 0;
    opts->settle_band = (aia_real)0.02;
    return AIA_OK;
}

static aia_status aia_sim_opts_check(const aia_sim_opts *o)
{
    if (o->n_steps < 1 || !(o->y_quantum >= 0) || !isfinite(o->y_quantum) ||
        !(o->noise_std >= 0) || !isfinite(o->noise_std) || o->delay_samples < 0 ||
        o->delay_samples > AIA_MAX_DELAY || !(o->diverge_limit > 0) ||
        !(o->settle_band > 0) || !isfinite(o->settle_band) || !isfinite(o->y_initial)) {
        return AIA_ERR_SIM_OPTIONS;
    }
    if (!isfinite(o->dt) || !(o->dt > 0)) {
        return AIA_ERR_DT;
    }
    return AIA_OK;
}

/* splitmix64 (Steele, Lea & Flood 2014) and Box-Muller: reentrant, seeded. */
static uint64_t aia_splitmix64(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double aia_uniform(uint64_t *s)
{
    return (double)(aia_splitmix64(s) >> 11) * (1.0 / 9007199254740992.0);
}

static double aia_gauss(uint64_t *s)
{
    double u1 = aia_uniform(s);
    double u2 = aia_uniform(s);
    if (u1 <= 0.0) {
        u1 = 1.0 / 9007199254740992.0;
    }
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

static void aia_trace_fill_nan(aia_trace *tr, long from, long n)
{
    long k;
    if (tr == NULL) {
        return;
    }
    for (k = from; k < n; k++) {
        if (tr->y) tr->y[k] = AIA_NAN;
        if (tr->ym) tr->ym[k] = AIA_NAN;
        if (tr->u) tr->u[k] = AIA_NAN;
        if (tr->kp) tr->kp[k] = AIA_NAN;
        if (tr->ki) tr->ki[k] = AIA_NAN;
        if (tr->kd) tr->kd[k] = AIA_NAN;
        if (tr->eta) tr->eta[k] = AIA_NAN;
        if (tr->i_term) tr->i_term[k] = AIA_NAN;
        if (tr->flags) tr->flags[k] = 0;
    }
}

aia_status aia_sim_run(aia_ctrl *ctrl, aia_plant *plant, const aia_sim_opts *opts,
                       const aia_real *r, aia_trace *tr, aia_summary *sum)
{
    aia_real ring[AIA_MAX_DELAY + 1];
    aia_real dt, u_held, y_first = 0, r_final, y0, delta, sgn, band;
    aia_real lvl10, lvl90, prev_y = 0, prev_abs = 0, prev_sq = 0;
    aia_real iae = 0, ise = 0, itae = 0, itse = 0, os = 0, max_u = 0;
    aia_real t_rise10 = AIA_NAN, t_rise90 = AIA_NAN, y = 0;
    long n, k, last_out = -1, n_sat = 0, n_faults = 0, diverged_at = -1;
    uint64_t rs;
    int dl;
    aia_status st;

    if (ctrl == NULL || plant == NULL || opts == NULL || r == NULL) {
        return AIA_ERR_NULL;
    }
    st = aia_sim_opts_check(opts);
    if (st != AIA_OK) {
        return st;
    }
    if (ctrl->cfg.dt != opts->dt) {
        return AIA_ERR_DT_MISMATCH;
    }
    if (plant->kind != AIA_PLANT_LSS && plant->kind != AIA_PLANT_PNEUMATIC) {
        return AIA_ERR_PLANT_KIND;
    }

    n = opts->n_steps;
    dt = opts->dt;
    dl = opts->delay_samples;
    rs = opts->noise_seed;
    u_held = ctrl->u;
    r_final = r[n - 1];
    y0 = opts->y_initial;
    delta = r_final - y0;
    sgn = (delta >= 0) ? (aia_real)1 : (aia_real)-1;
    band = opts->settle_band * (delta >= 0 ? delta : -delta);
    lvl10 = y0 + (aia_real)0.1 * delta;
    lvl90 = y0 + (aia_real)0.9 * delta;

    for (k = 0; k < n; k++) {
        aia_real t = (aia_real)k * dt, ym, u, e, ae, dev;
        st = aia_plant_output(plant, u_held, &y);
        if (st != AIA_OK) {
            return st;
        }
        /* a non-finite r_k is not a divergence: the controller reports it as a fault */
        if (!isfinite(y) || fabs((double)(r[k] - y)) > (double)opts->diverge_limit) {
            diverged_at = k;
            break;
        }
        /* sensor */
        if (k == 0) {
            y_first = y;
        }
        if (dl > 0) {
            ring[k % (dl + 1)] = y;
            ym = (k >= dl) ? ring[(k - dl) % (dl + 1)] : y_first;
        } else {
            ym = y;
        }
        if (opts->noise_std > 0) {
            ym = ym + (aia_real)((double)opts->noise_std * aia_gauss(&rs));
        }
        if (opts->y_quantum > 0) {
            ym = opts->y_quantum * (aia_real)round((double)(ym / opts->y_quantum));
        }
        /* controller */
        st = aia_ctrl_step(ctrl, r[k], ym, &u);
        if (st < 0) {
            return st;
        }
        if (st == AIA_WARN_NONFINITE_INPUT) {
            n_faults++;
        }
        if (tr != NULL) {
            if (tr->y) tr->y[k] = y;
            if (tr->ym) tr->ym[k] = ym;
            if (tr->u) tr->u[k] = u;
            if (tr->kp) tr->kp[k] = ctrl->kp;
            if (tr->ki) tr->ki[k] = ctrl->ki;
            if (tr->kd) tr->kd[k] = ctrl->kd;
            if (tr->eta) tr->eta[k] = ctrl->eta;
            if (tr->i_term) tr->i_term[k] = ctrl->i_term;
            if (tr->flags) tr->flags[k] = ctrl->flags;
        }
        /* summary */
        e = r[k] - y;
        ae = e >= 0 ? e : -e;
        if (k > 0) {
            aia_real tp = t - dt;
            iae += (aia_real)0.5 * dt * (prev_abs + ae);
            ise += (aia_real)0.5 * dt * (prev_sq + e * e);
            itae += (aia_real)0.5 * dt * (tp * prev_abs + t * ae);
            itse += (aia_real)0.5 * dt * (tp * prev_sq + t * e * e);
        }
        prev_abs = ae;
        prev_sq = e * e;
        dev = sgn * (y - r_final);
        if (dev > os) {
            os = dev;
        }
        if ((y - r_final > band) || (r_final - y > band)) {
            last_out = k;
        }
        if (t_rise10 != t_rise10 && sgn * (y - lvl10) >= 0) {
            t_rise10 = (k == 0) ? 0 : t - dt + dt * (lvl10 - prev_y) / (y - prev_y);
        }
        if (t_rise90 != t_rise90 && sgn * (y - lvl90) >= 0) {
            t_rise90 = (k == 0) ? 0 : t - dt + dt * (lvl90 - prev_y) / (y - prev_y);
        }
        prev_y = y;
        if ((u >= 0 ? u : -u) > max_u) {
            max_u = u >= 0 ? u : -u;
        }
        if (ctrl->flags & (AIA_FLAG_SAT_HIGH | AIA_FLAG_SAT_LOW)) {
            n_sat++;
        }
        /* plant */
        st = aia_plant_advance(plant, u, dt);
        if (st != AIA_OK) {
            return st;
        }
        u_held = u;
    }

    if (diverged_at >= 0) {
        aia_trace_fill_nan(tr, diverged_at, n);
    }
    if (sum != NULL) {
        sum->n_faults = n_faults;
        sum->diverged_at = diverged_at;
        sum->final_kp = ctrl->kp;
        sum->final_ki = ctrl->ki;
        sum->final_kd = ctrl->kd;
        if (diverged_at >= 0) {
            sum->iae = sum->ise = sum->itae = sum->itse = AIA_NAN;
            sum->overshoot = sum->rise_time = sum->settling_time = AIA_NAN;
            sum->final_error = sum->max_abs_u = sum->time_saturated = AIA_NAN;
        } else {
            aia_real fe = r[n - 1] - y;
            sum->iae = iae;
            sum->ise = ise;
            sum->itae = itae;
            sum->itse = itse;
            sum->final_error = fe >= 0 ? fe : -fe;
            sum->max_abs_u = max_u;
            sum->time_saturated = (aia_real)n_sat * dt;
            if (delta == 0) {
                sum->overshoot = sum->rise_time = sum->settling_time = AIA_NAN;
            } else {
                sum->overshoot = (aia_real)100 * os / (sgn * delta);
                sum->rise_time = t_rise90 - t_rise10;
                if (last_out == n - 1) {
                    sum->settling_time = AIA_NAN;
                } else {
                    sum->settling_time = (aia_real)(last_out + 1) * dt;
                }
            }
        }
    }
    return diverged_at >= 0 ? AIA_WARN_DIVERGED : AIA_OK;
}

aia_status aia_sim_batch(size_t n_runs, aia_ctrl *ctrls, aia_plant *plants,
                         const aia_sim_opts *opts, size_t opts_stride,
                         const aia_real *r, size_t r_stride,
                         aia_trace *traces, aia_summary *sums)
{
    size_t i;
    if (n_runs == 0) {
        return AIA_OK;
    }
    if (ctrls == NULL || plants == NULL || opts == NULL || r == NULL) {
        return AIA_ERR_NULL;
    }
    for (i = 0; i < n_runs; i++) {
        const aia_sim_opts *o = opts + i * opts_stride;
        aia_status st = aia_sim_run(&ctrls[i], &plants[i], o, r + i * r_stride,
                                    traces ? &traces[i] : NULL, sums ? &sums[i] : NULL);
        if (st < 0) {
            return st;
        }
    }
    return AIA_OK;
}
