/*
 * Physics-based model of the intelligent pneumatic actuator (IPA).
 * Equations, parameters and sources: docs/pneumatic-model.md.
 *
 * C99, no heap, no globals (only constant tables), reentrant.
 */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "aiactl/aia_pneumatic.h"
#include "aia_rule.h"

#define AIA_PNEU_MAGIC 0x504E4555u /* "PNEU" */

#if AIA_REAL_IS_FLOAT
#define P_SQRT(x) sqrtf(x)
#define P_EXP(x) expf(x)
#define P_FABS(x) fabsf(x)
#define P_POW(x, y) powf(x, y)
#define AIA_PNEU_EPS FLT_EPSILON
#else
#define P_SQRT(x) sqrt(x)
#define P_EXP(x) exp(x)
#define P_FABS(x) fabs(x)
#define P_POW(x, y) pow(x, y)
#define AIA_PNEU_EPS DBL_EPSILON
#endif

#define R_(x) ((aia_real)(x))

/* Stribeck term exp(-(v/vs)^2) is skipped beyond (v/vs)^2 > this (exp(-40) ~ 4e-18). */
#define STRIBECK_CUT R_(40.0)
/* Stuck piston with both valves closed: RK4 steps this many times dt_int. */
#define SLOW_FACTOR 16
/* Most sub-steps one sliding RK4 step is split into (split_count) */
#define MAX_SPLIT 64

/* ------------------------------------------------------------ parameters */

/* The fields of aia_pneu_params in struct order: name, default (the
 * "default" preset) and the sane physical range [lo, hi] every value must be
 * in (docs/pneumatic-model.md).  The ranges keep every derived constant and
 * intermediate far from overflow and underflow in float as in double; the
 * relations between fields and the stability of RK4 are checked after. */
static const struct {
    const char *name;
    aia_real value, lo, hi;
} aia_pneu_fields[AIA_PNEU_N_PARAMS] = {
#define AIA_PNEU_ROW(name, dflt, lo, hi) {#name, R_(dflt), R_(lo), R_(hi)},
    AIA_PNEU_PARAMS_FIELDS(AIA_PNEU_ROW)
#undef AIA_PNEU_ROW
};

aia_status aia_pneu_params_default(aia_pneu_params *prm)
{
    aia_real *f;
    int i;
    if (prm == NULL) {
        return AIA_ERR_NULL;
    }
    memset(prm, 0, sizeof *prm);
    f = &prm->p_supply;
    for (i = 0; i < AIA_PNEU_N_PARAMS; i++) {
        f[i] = aia_pneu_fields[i].value;
    }
    return AIA_OK;
}

aia_status aia_pneu_params_preset(aia_pneu_params *prm, int preset)
{
    aia_status st = aia_pneu_params_default(prm);
    if (st != AIA_OK) {
        return st;
    }
    switch (preset) {
    case AIA_PNEU_PRESET_DEFAULT:
        return AIA_OK;
    case AIA_PNEU_PRESET_LIGHT:
        prm->mass = R_(0.2);      /* piston, rod and sensor stripe only */
        return AIA_OK;
    case AIA_PNEU_PRESET_HEAVY:
        prm->mass = R_(2.0);      /* 1.5 kg payload on a guided slide */
        prm->f_load = R_(10.0);   /* process force opposing extension */
        return AIA_OK;
    default:
        return AIA_ERR_PNEU_PARAM;
    }
}

aia_status aia_pneu_param_name(int i, const char **name)
{
    if (name == NULL) {
        return AIA_ERR_NULL;
    }
    if (i < 0 || i >= AIA_PNEU_N_PARAMS) {
        *name = NULL;
        return AIA_ERR_PNEU_PARAM;
    }
    *name = aia_pneu_fields[i].name;
    return AIA_OK;
}

#define CHECK(cond, field, why) AIA_RULE(cond, AIA_ERR_PNEU_PARAM, field, why)
/* the reason of a stability limit (the field named is the one whose term dominates) */
#define RK4_WHY \
    "makes RK4 at dt_int unstable (stiffness limit AIA_PNEU_RK4_LIMIT, docs/pneumatic-model.md): lower dt_int"

/* Steepest slope |d f / d r| of the ISO 6358 flow function f(r) of a valve
 * with critical ratio b: the subsonic ellipse is steepest at r_lam, the
 * laminar line has slope lam (both as in aia_pneu_init). */
static double flow_slope(double b, double r_lam)
{
    double z = (r_lam - b) / (1.0 - b);
    double q = sqrt(1.0 - z * z);
    double ell = z / (q * (1.0 - b));
    double lam = q / (1.0 - r_lam);
    return ell > lam ? ell : lam;
}

/* Air-spring stiffness k_spring max(p_max, 2 |f| / a_p): the force f at twice
 * its balance pressure or the highest pressure p_max, N/m. */
static double air_spring(double k_spring, double p_max, double f, double a_p)
{
    double pb = 2.0 * fabs(f) / a_p;
    return k_spring * (pb > p_max ? pb : p_max);
}

/*
 * RK4 at dt_int is stable for a linear mode lambda when |lambda| dt_int <=
 * 2.78 (real) / 2.83 (imaginary axis); each stiffness estimate of the plant
 * must stay below AIA_PNEU_RK4_LIMIT (docs/pneumatic-model.md).  Computed in
 * double from parameters already in their ranges (no overflow).
 */
static aia_status rk4_stability_check(const aia_pneu_params *prm, const char **bad_field,
                                       const char **reason)
{
    const double pi = 3.14159265358979323846;
    const double h = (double)prm->dt_int, m = (double)prm->mass, lim = AIA_PNEU_RK4_LIMIT;
    const double a_p = 0.25 * pi * (double)prm->bore * (double)prm->bore;
    const double a_rod = 0.25 * pi * (double)prm->rod * (double)prm->rod;
    const double f_bias = (double)prm->p_chamber1 * (a_p - a_rod) + (double)prm->p_atm * a_rod +
                          (double)prm->f_load;
    const double k0 = AIA_PNEU_RHO_REF * sqrt(AIA_PNEU_T_REF / (double)prm->t_supply);
    const double s_in = flow_slope((double)prm->b_in, (double)prm->r_lam);
    const double s_out = flow_slope((double)prm->b_out, (double)prm->r_lam);
    const double k_spring = (double)prm->n_poly * a_p * a_p / (double)prm->v_dead2;
    const double f_step = (double)prm->f_step, k_far = (double)prm->k_load * (double)prm->stroke;
    double p_max = (double)prm->p_supply, g, t_in, t_out, t_leak;
    /* the stiffest air spring k_spring p_max: the highest pressure chamber 2
     * is likely to see (supply, chamber 1, the initial pressure, twice the
     * force balance at the far end) at its smallest volume; first without the
     * elastic load (a failure is then the mass's), then with it, then both
     * with the force after the load step (a failure only there is f_step's) */
    if ((double)prm->p_chamber1 > p_max) p_max = (double)prm->p_chamber1;
    if ((double)prm->p2_init > p_max) p_max = (double)prm->p2_init;
    CHECK(sqrt(air_spring(k_spring, p_max, f_bias, a_p) / m) * h <= lim, "mass", RK4_WHY);
    CHECK(sqrt(((double)prm->k_load + air_spring(k_spring, p_max, f_bias + k_far, a_p)) / m) * h <= lim,
          "k_load", RK4_WHY);
    CHECK(sqrt(air_spring(k_spring, p_max, f_bias + f_step, a_p) / m) * h <= lim &&
          sqrt(((double)prm->k_load + air_spring(k_spring, p_max, f_bias + f_step + k_far, a_p)) / m) * h <= lim,
          "f_step", "makes RK4 at dt_int unstable after the load step (the force balance f_load + f_step "
          "stiffens the air spring; stiffness limit AIA_PNEU_RK4_LIMIT, docs/pneumatic-model.md): lower dt_int");
    CHECK((double)prm->c_viscous / m * h <= lim, "c_viscous", RK4_WHY);
    /* pressure: d(dP2/dt)/dP2 = (n R T / V) d(mdot)/dP2, |d mdot / dP2| <=
     * k (1 + S) for either flow direction (f <= 1, r <= 1); the inlet and the
     * exhaust are never open together, the leak always is */
    g = (double)prm->n_poly * AIA_PNEU_R_AIR * (double)prm->t_supply / (double)prm->v_dead2 * h;
    t_in = g * (double)prm->c_in * k0 * (1.0 + s_in);
    t_out = g * (double)prm->c_out * k0 * (1.0 + s_out);
    t_leak = g * (double)prm->c_leak * k0 * (1.0 + s_out);
    if (!((t_in > t_out ? t_in : t_out) + t_leak <= lim)) {
        CHECK(!(t_in >= t_out && t_in >= t_leak), "c_in", RK4_WHY);
        CHECK(!(t_out >= t_leak), "c_out", RK4_WHY);
        CHECK(0, "c_leak", RK4_WHY);
    }
    return AIA_OK;
}

aia_status aia_pneu_params_explain(const aia_pneu_params *prm, const char **bad_field, const char **reason)
{
    const aia_real *f;
    int i;
    if (bad_field != NULL) {
        *bad_field = NULL;
    }
    if (reason != NULL) {
        *reason = NULL;
    }
    if (prm == NULL) {
        return AIA_ERR_NULL;
    }
    f = &prm->p_supply;
    for (i = 0; i < AIA_PNEU_N_PARAMS; i++) {
        CHECK(isfinite(f[i]), aia_pneu_fields[i].name, "must be finite");
    }
    for (i = 0; i < AIA_PNEU_N_PARAMS; i++) {
        CHECK(f[i] >= aia_pneu_fields[i].lo && f[i] <= aia_pneu_fields[i].hi,
              aia_pneu_fields[i].name, "is outside its accepted range (aia_pneu_param_info)");
    }
    CHECK(prm->p_atm > 0, "p_atm", "must be > 0 Pa");
    CHECK(prm->p_supply > prm->p_atm, "p_supply", "must exceed p_atm (absolute pressures)");
    CHECK(prm->p_chamber1 > 0, "p_chamber1", "must be > 0 Pa (absolute)");
    CHECK(prm->t_supply > 0, "t_supply", "must be > 0 K");
    CHECK(prm->n_poly >= 1 && prm->n_poly <= R_(1.4), "n_poly", "must be in [1, 1.4]");
    CHECK(prm->bore > 0, "bore", "must be > 0 m");
    CHECK(prm->rod >= 0 && prm->rod < prm->bore, "rod", "must satisfy 0 <= rod < bore");
    CHECK(prm->stroke > 0, "stroke", "must be > 0 m");
    CHECK(prm->v_dead2 > 0, "v_dead2", "must be > 0 m^3");
    CHECK(prm->mass > 0, "mass", "must be > 0 kg");
    CHECK(prm->k_load >= 0, "k_load", "must be >= 0 N/m");
    CHECK(fabs((double)prm->f_load + (double)prm->f_step) <= 1e8, "f_step",
          "must keep f_load + f_step within f_load's accepted range [-1e8, 1e8] N");
    CHECK(prm->f_coulomb >= 0, "f_coulomb", "must be >= 0 N");
    CHECK(prm->f_static >= prm->f_coulomb, "f_static", "must be >= f_coulomb");
    CHECK(prm->c_viscous >= 0, "c_viscous", "must be >= 0 N s/m");
    CHECK(prm->v_stribeck > 0, "v_stribeck", "must be > 0 m/s");
    CHECK(prm->v_stick > 0, "v_stick", "must be > 0 m/s");
    CHECK(prm->r_lam > 0 && prm->r_lam < 1, "r_lam", "must be in (0, 1)");
    CHECK(prm->c_in >= 0, "c_in", "must be >= 0");
    CHECK(prm->b_in >= 0 && prm->b_in < prm->r_lam, "b_in", "must satisfy 0 <= b_in < r_lam");
    CHECK(prm->c_out >= 0, "c_out", "must be >= 0");
    CHECK(prm->b_out >= 0 && prm->b_out < prm->r_lam, "b_out", "must satisfy 0 <= b_out < r_lam");
    CHECK(prm->c_leak >= 0, "c_leak", "must be >= 0");
    CHECK(prm->t_pwm > 0, "t_pwm", "must be > 0 s");
    CHECK(prm->t_open >= 0 && prm->t_open < prm->t_pwm, "t_open", "must satisfy 0 <= t_open < t_pwm");
    CHECK(prm->t_close >= 0 && prm->t_close < prm->t_pwm, "t_close", "must satisfy 0 <= t_close < t_pwm");
    CHECK(prm->dt_int > 0 && prm->dt_int <= prm->t_pwm, "dt_int", "must satisfy 0 < dt_int <= t_pwm");
    CHECK(prm->x_init >= 0 && prm->x_init <= prm->stroke, "x_init", "must be in [0, stroke]");
    CHECK(prm->p2_init == 0 || prm->p2_init > 0, "p2_init", "must be 0 (force balance) or > 0 Pa abs");
    return rk4_stability_check(prm, bad_field, reason);
}

aia_status aia_pneu_params_check(const aia_pneu_params *prm, const char **bad_field)
{
    return aia_pneu_params_explain(prm, bad_field, NULL);
}

aia_status aia_pneu_param_info(int i, const char **name, aia_real *lo, aia_real *hi)
{
    if (i < 0 || i >= AIA_PNEU_N_PARAMS) {
        if (name != NULL) {
            *name = NULL;
        }
        return AIA_ERR_FIELD_INDEX;
    }
    if (name != NULL) {
        *name = aia_pneu_fields[i].name;
    }
    if (lo != NULL) {
        *lo = aia_pneu_fields[i].lo;
    }
    if (hi != NULL) {
        *hi = aia_pneu_fields[i].hi;
    }
    return AIA_OK;
}

/** @cond */
#define AIA_PNEU_DOC_X(name, dflt, lo, hi)
#define AIA_PNEU_DOC_D(doc) doc,
/** @endcond */
static const char *const aia_pneu_docs[AIA_PNEU_N_PARAMS] = {
    AIA_PNEU_PARAMS_FIELDS_DOC(AIA_PNEU_DOC_X, AIA_PNEU_DOC_D)
};

aia_status aia_pneu_param_doc(int i, const char **doc)
{
    if (doc == NULL) {
        return AIA_ERR_NULL;
    }
    if (i < 0 || i >= AIA_PNEU_N_PARAMS) {
        *doc = NULL;
        return AIA_ERR_FIELD_INDEX;
    }
    *doc = aia_pneu_docs[i];
    return AIA_OK;
}

#undef CHECK
#undef RK4_WHY

/* ------------------------------------------------------------------ flow */

/*
 * ISO 6358 mass flow from pu to pd (pu >= pd > 0), kg/s:
 * k = C rho_ref sqrt(T_ref/T_u); choked for r = pd/pu <= b, subsonic ellipse
 * up to r_lam, then linear in (1 - r) down to 0 at r = 1.
 */
static aia_real iso_flow_fwd(aia_real pu, aia_real r, aia_real k, aia_real b,
                             aia_real inv_1mb, aia_real rlam, aia_real lam)
{
    if (r <= b) {
        return k * pu;
    }
    if (r < rlam) {
        aia_real z = (r - b) * inv_1mb;
        return k * pu * P_SQRT(R_(1.0) - z * z);
    }
    return k * pu * lam * (R_(1.0) - r);
}

/* Net mass flow into chamber 2 at pressure p2 for the given valve states. */
static aia_real net_flow(const aia_pneu *s, aia_real p2, int in, int out)
{
    const aia_pneu_params *p = &s->p;
    aia_real m = 0;
    if (in) {
        if (p2 <= p->p_supply) {
            m += iso_flow_fwd(p->p_supply, p2 * s->inv_p_supply, s->k_in, p->b_in,
                              s->inv_1mb_in, p->r_lam, s->lam_in);
        } else {
            m -= iso_flow_fwd(p2, p->p_supply / p2, s->k_in, p->b_in,
                              s->inv_1mb_in, p->r_lam, s->lam_in);
        }
    }
    if (out || s->k_leak > 0) {
        aia_real k = (out ? s->k_out : 0) + s->k_leak;
        if (p2 >= p->p_atm) {
            /* choked test without a division: pd/pu <= b  <=>  p_atm <= b p2 */
            aia_real r = (p->p_atm <= p->b_out * p2) ? 0 : p->p_atm / p2;
            m -= iso_flow_fwd(p2, r, k, p->b_out, s->inv_1mb_out, p->r_lam, s->lam_out);
        } else {
            m += iso_flow_fwd(p->p_atm, p2 / p->p_atm, k, p->b_out, s->inv_1mb_out,
                              p->r_lam, s->lam_out);
        }
    }
    return m;
}

/* ------------------------------------------------------------- mechanics */

/* Net applied force (everything but friction), N. */
static aia_real applied_force(const aia_pneu *s, aia_real x, aia_real p2)
{
    return p2 * s->a_p - s->f_bias_now - s->p.k_load * x;
}

static aia_real clamp_x(const aia_pneu *s, aia_real x)
{
    if (x < 0) {
        return 0;
    }
    if (x > s->p.stroke) {
        return s->p.stroke;
    }
    return x;
}

/* Sliding-mode derivatives with friction direction dir (fixed over a step). */
static void deriv_slide(const aia_pneu *s, aia_real x, aia_real v, aia_real p2, aia_real dir,
                        int in, int out, aia_real *dv, aia_real *dp)
{
    const aia_pneu_params *p = &s->p;
    aia_real xc = clamp_x(s, x);
    aia_real vol = p->v_dead2 + s->a_p * xc;
    aia_real mdot = net_flow(s, p2, in, out);
    aia_real ff = p->f_coulomb;
    aia_real q = v * v * s->inv_vs2;
    if (q < STRIBECK_CUT) {
        ff += (p->f_static - p->f_coulomb) * P_EXP(-q);
    }
    *dv = (applied_force(s, xc, p2) - dir * ff - p->c_viscous * v) * s->inv_mass;
    *dp = (s->nrt * mdot - s->n_ap * p2 * v) / vol;
}

/* Break-away test of a stuck piston: returns the direction (+1/-1) or 0 (stays). */
static int breakaway(const aia_pneu *s)
{
    aia_real f = applied_force(s, s->x, s->p2);
    aia_real fs = s->p.f_static;
    if (f > fs && s->x < s->p.stroke) {
        return 1;
    }
    if (f < -fs && s->x > 0) {
        return -1;
    }
    return 0;
}

/* A stuck piston whose applied force exceeds break-away starts sliding (from v = 0). */
static void release(aia_pneu *s)
{
    int d = breakaway(s);
    if (d != 0) {
        s->stuck = 0;
        s->dir = d;
        s->v = 0;
        s->n_breakaway++;
    }
}

/* After a sliding step with friction direction dir: the inelastic end stops,
 * the Karnopp stick test and the break-away of a piston that stuck. */
static void after_slide(aia_pneu *s, aia_real dir)
{
    /* inelastic end stops */
    if (s->x <= 0) {
        s->x = 0;
        if (s->v <= 0) {
            s->v = 0;
            s->stuck = 1;
        }
    } else if (s->x >= s->p.stroke) {
        s->x = s->p.stroke;
        if (s->v >= 0) {
            s->v = 0;
            s->stuck = 1;
        }
    }
    if (!s->stuck) {
        /* Karnopp: inside the stick band, or crossing v = 0, the piston sticks
         * unless the applied force exceeds break-away. */
        if (s->v * dir <= 0 || P_FABS(s->v) < s->p.v_stick) {
            aia_real f = applied_force(s, s->x, s->p2);
            if (P_FABS(f) <= s->p.f_static) {
                s->v = 0;
                s->stuck = 1;
            } else if (P_FABS(s->v) >= s->p.v_stick) {
                s->dir = s->v > 0 ? 1 : -1;
            } else {
                s->dir = f > 0 ? 1 : -1;
            }
        }
    }
    if (s->stuck) {
        int d = breakaway(s);
        if (d != 0) {
            s->stuck = 0;
            s->dir = d;
            s->n_breakaway++;
        }
    }
}

/* One RK4 step of length h, sliding. Then end stops and stick detection. */
static void step_slide(aia_pneu *s, aia_real h, int in, int out)
{
    aia_real x = s->x, v = s->v, p2 = s->p2, dir = (aia_real)s->dir;
    aia_real a1, a2, a3, a4, q1, q2, q3, q4, v2, v3, v4;
    aia_real hh = R_(0.5) * h;
    deriv_slide(s, x, v, p2, dir, in, out, &a1, &q1);
    v2 = v + hh * a1;
    deriv_slide(s, x + hh * v, v2, p2 + hh * q1, dir, in, out, &a2, &q2);
    v3 = v + hh * a2;
    deriv_slide(s, x + hh * v2, v3, p2 + hh * q2, dir, in, out, &a3, &q3);
    v4 = v + h * a3;
    deriv_slide(s, x + h * v3, v4, p2 + h * q3, dir, in, out, &a4, &q4);
    s->x = x + (h / 6) * (v + 2 * v2 + 2 * v3 + v4);
    s->v = v + (h / 6) * (a1 + 2 * a2 + 2 * a3 + a4);
    s->p2 = p2 + (h / 6) * (q1 + 2 * q2 + 2 * q3 + q4);

    after_slide(s, dir);
}

static void step_stuck_p2(aia_pneu *s, aia_real h, int in, int out);

/*
 * Number of equal sub-steps for one sliding step of length h.  The check of
 * the parameters bounds the stiffness of the plant at the speeds and
 * pressures it normally sees; a piston thrown into an end stop (say by a
 * chamber-1 pressure far above the supply) can reach speeds and chamber-2
 * pressures beyond those bounds, where RK4 at dt_int is unstable.  Estimated
 * at the start of the step, over what the step can reach: the speed
 * |v| + h |a|max, the smallest volume, and the pressure term
 * n A |v| / V of dP2/dt and the air spring sqrt(n P2 A^2 / (V m)).  Returns 1
 * (the step taken as before, bit for bit) whenever both are below
 * AIA_PNEU_RK4_LIMIT, else the count that brings them below it, at most
 * MAX_SPLIT.
 */
static int split_count(const aia_pneu *s, aia_real h)
{
    const aia_pneu_params *p = &s->p;
    const aia_real lim = R_(AIA_PNEU_RK4_LIMIT);
    aia_real v = P_FABS(s->v);
    aia_real acc = (P_FABS(applied_force(s, s->x, s->p2)) + p->f_static + p->c_viscous * v) * s->inv_mass;
    aia_real ve = v + h * acc;
    aia_real vol = p->v_dead2 + s->a_p * clamp_x(s, s->x - ve * h);
    aia_real wc = h * s->n_ap * ve;                  /* lc = wc / vol */
    aia_real wk = h * h * s->n_ap * s->a_p * s->p2;  /* lk^2 = wk / (vol mass) */
    aia_real lc, lk2, l, n;
    if (wc <= lim * vol && wk <= lim * lim * vol * p->mass) {
        return 1; /* the common case: no division on the RK4 loop's path */
    }
    lc = wc / vol;
    lk2 = wk / (vol * p->mass);
    l = lk2 > lc * lc ? P_SQRT(lk2) : lc;
    n = l / lim + 1;
    if (!(n < (aia_real)MAX_SPLIT)) { /* also NaN */
        return MAX_SPLIT;
    }
    return (int)n;
}

/* One sliding step of length h, split (split_count) where it must be; a
 * piston that sticks on the way spends the rest of h stuck. */
static void step_slide_split(aia_pneu *s, aia_real h, int in, int out)
{
    int n = split_count(s, h), j;
    aia_real hs;
    if (n == 1) {
        step_slide(s, h, in, out);
        return;
    }
    hs = h / (aia_real)n;
    for (j = 0; j < n; j++) {
        if (s->stuck) {
            step_stuck_p2(s, hs, in, out);
            release(s);
        } else {
            step_slide(s, hs, in, out);
        }
    }
}

/* Stuck piston: only P2 evolves (fixed volume). One RK4 step of length h. */
static void step_stuck_p2(aia_pneu *s, aia_real h, int in, int out)
{
    aia_real vol = s->p.v_dead2 + s->a_p * s->x;
    aia_real g = s->nrt / vol;
    aia_real p2 = s->p2, q1, q2, q3, q4, hh = R_(0.5) * h;
    q1 = g * net_flow(s, p2, in, out);
    q2 = g * net_flow(s, p2 + hh * q1, in, out);
    q3 = g * net_flow(s, p2 + hh * q2, in, out);
    q4 = g * net_flow(s, p2 + h * q3, in, out);
    s->p2 = p2 + (h / 6) * (q1 + 2 * q2 + 2 * q3 + q4);
}

/*
 * Integrate over h_seg with the physical valve states constant.  Every RK4
 * step (a slow step that is redone counts too) takes one unit of *budget; 0
 * is returned when it runs out before h_seg is done (the caller restores the
 * plant), 1 otherwise.  The loop runs at most *budget times: it terminates
 * on any input, and with the budget aia_pneu_advance() gives it, it is never
 * cut short for an accepted dt (h_seg <= AIA_PNEU_MAX_STEPS dt_int).
 */
static int integrate(aia_pneu *s, aia_real h_seg, long *budget)
{
    const aia_real dt = s->p.dt_int;
    const aia_real tol = s->tol_t;
    int in = s->open_in, out = s->open_out;
    while (h_seg > tol) {
        aia_real h;
        if (*budget <= 0) {
            return 0;
        }
        --*budget;
        if (s->stuck) {
            if (!in && !out) {
                aia_real p_save;
                if (s->k_leak <= 0) {
                    return 1; /* nothing moves, nothing flows */
                }
                /* leak only: slow; take a long step, redo finely if it breaks away */
                h = dt * SLOW_FACTOR;
                if (h > h_seg) {
                    h = h_seg;
                }
                p_save = s->p2;
                step_stuck_p2(s, h, in, out);
                if (breakaway(s) == 0) {
                    h_seg -= h;
                    continue;
                }
                s->p2 = p_save;
                if (*budget <= 0) {
                    return 0;
                }
                --*budget;
            }
            h = dt < h_seg ? dt : h_seg;
            step_stuck_p2(s, h, in, out);
            release(s);
        } else {
            h = dt < h_seg ? dt : h_seg;
            step_slide_split(s, h, in, out);
        }
        h_seg -= h;
    }
    return 1;
}

/* ------------------------------------------------- integration by error */

/*
 * rk_tol > 0: the embedded Dormand-Prince 5(4) pair (Dormand & Prince 1980;
 * Hairer, Norsett & Wanner, Solving ODE I, II.5), advancing the 5th-order
 * solution (local extrapolation), first stage of a step = last of the one
 * before when nothing changed in between (FSAL).  State (x, v, P2): sliding
 * with the friction direction fixed over a step, or stuck (x and v held, P2
 * alone).  Error norm: the largest of |err_x| / (rk_tol stroke),
 * |err_v| / (rk_tol stroke / t_pwm), |err_p| / (rk_tol p_supply).
 */
/* step factor: 0.9 (1 / err)^(1/4) (two square roots: cheaper than pow,
 * a little more cautious than the exponent 1/5), within [DP_FAC_MIN, DP_FAC_MAX] */
#define DP_FAC_MIN R_(0.2)
#define DP_FAC_MAX R_(5.0)

/* Derivative of (x, v, P2): sliding with friction direction dir, or stuck. */
static void deriv_any(const aia_pneu *s, const aia_real *y, aia_real dir, int stuck, int in, int out,
                      aia_real *k)
{
    if (stuck) {
        k[0] = 0;
        k[1] = 0;
        k[2] = s->nrt / (s->p.v_dead2 + s->a_p * y[0]) * net_flow(s, y[2], in, out);
    } else {
        k[0] = y[1];
        deriv_slide(s, y[0], y[1], y[2], dir, in, out, &k[1], &k[2]);
    }
}

/*
 * The locals of one aia_pneu_advance() call, kept between the rounds of
 * trial steps of aia_pneu_advance_lanes() (one aia_pneu_advance() is one
 * lane of it).  The Dormand-Prince stages k1..k7 of (x, v, P2) are kx, kv,
 * kp[0..6]: k1 in [0], k7 (FSAL) in [6].
 */
typedef struct {
    aia_pneu *s;
    aia_pneu save; /* the state on entry (PNEU_SAVE), restored on an error */
    aia_real dt, duty, rem, to_step, hp;
    long pass, max_pass, budget;
    aia_status ret;
    int phase; /* LANE_PASS, LANE_SEG (integrate_err's loop) or LANE_DONE */
    /* integrate_err: the segment, the trial step */
    aia_real h_seg, h_cut, h, dir, err, g;
    aia_real k1[3], k7[3], y1[3], kx[7], kv[7], kp[7];
    int have_k1, stuck, in, out;
} pneu_lane;

enum { LANE_PASS, LANE_SEG, LANE_DONE };

/* The stage sums of the Dormand-Prince 5(4) pair over k[0..6] (the zero
 * coefficients left out, the terms in the order of the tableau). */
#define DP_A2(k) (R_(1.0 / 5.0) * (k)[0])
#define DP_A3(k) (R_(3.0 / 40.0) * (k)[0] + R_(9.0 / 40.0) * (k)[1])
#define DP_A4(k) (R_(44.0 / 45.0) * (k)[0] + R_(-56.0 / 15.0) * (k)[1] + R_(32.0 / 9.0) * (k)[2])
#define DP_A5(k) (R_(19372.0 / 6561.0) * (k)[0] + R_(-25360.0 / 2187.0) * (k)[1] + \
                  R_(64448.0 / 6561.0) * (k)[2] + R_(-212.0 / 729.0) * (k)[3])
#define DP_A6(k) (R_(9017.0 / 3168.0) * (k)[0] + R_(-355.0 / 33.0) * (k)[1] + R_(46732.0 / 5247.0) * (k)[2] + \
                  R_(49.0 / 176.0) * (k)[3] + R_(-5103.0 / 18656.0) * (k)[4])
#define DP_B(k) (R_(35.0 / 384.0) * (k)[0] + R_(500.0 / 1113.0) * (k)[2] + R_(125.0 / 192.0) * (k)[3] + \
                 R_(-2187.0 / 6784.0) * (k)[4] + R_(11.0 / 84.0) * (k)[5])
#define DP_E(k) (R_(71.0 / 57600.0) * (k)[0] + R_(-71.0 / 16695.0) * (k)[2] + R_(71.0 / 1920.0) * (k)[3] + \
                 R_(-17253.0 / 339200.0) * (k)[4] + R_(22.0 / 525.0) * (k)[5] + R_(-1.0 / 40.0) * (k)[6])

/* Stage J (k_{J+1}, sum A) of the trial step of every lane of ls[0..n-1]:
 * the lanes' chains are independent, one after the other in the loop, so
 * the out-of-order core overlaps their latencies.  A stuck piston: P2 alone
 * at the fixed volume (the factor g = n R T / V2); sliding: (x, v, P2). */
#define DP_STAGE(J, A)                                                                   \
    for (l = 0; l < n; l++) {                                                            \
        pneu_lane *L = ls[l];                                                            \
        const aia_pneu *s = L->s;                                                        \
        const aia_real h = L->h;                                                         \
        if (L->stuck) {                                                                  \
            L->kp[J] = L->g * net_flow(s, s->p2 + h * A(L->kp), L->in, L->out);         \
        } else {                                                                         \
            L->kx[J] = s->v + h * A(L->kv);                                              \
            deriv_slide(s, s->x + h * A(L->kx), L->kx[J], s->p2 + h * A(L->kp), L->dir,  \
                        L->in, L->out, &L->kv[J], &L->kp[J]);                            \
        }                                                                                \
    }

/*
 * The trial steps of the lanes ls[0..n-1], each from its k1 over its h: the
 * new state in y1, its derivative in k7 (FSAL) and the error norm in err
 * (NaN stays NaN): the largest of |err_x| / (rk_tol stroke),
 * |err_v| / (rk_tol stroke / t_pwm), |err_p| / (rk_tol p_supply); a stuck
 * piston keeps x and v.  Each lane's arithmetic is the same whatever the
 * other lanes are (a batch of plants equals each plant alone, bit for bit).
 */
static void dp_trials(pneu_lane *const *ls, int n)
{
    int l;
    for (l = 0; l < n; l++) {
        pneu_lane *L = ls[l];
        const aia_pneu *s = L->s;
        L->kx[0] = L->k1[0];
        L->kv[0] = L->k1[1];
        L->kp[0] = L->k1[2];
        if (L->stuck) {
            L->g = s->nrt / (s->p.v_dead2 + s->a_p * s->x);
        }
    }
    DP_STAGE(1, DP_A2)
    DP_STAGE(2, DP_A3)
    DP_STAGE(3, DP_A4)
    DP_STAGE(4, DP_A5)
    DP_STAGE(5, DP_A6)
    for (l = 0; l < n; l++) {
        pneu_lane *L = ls[l];
        const aia_pneu *s = L->s;
        const aia_real h = L->h;
        if (L->stuck) {
            const aia_real y = s->p2 + h * DP_B(L->kp);
            L->kp[6] = L->g * net_flow(s, y, L->in, L->out);
            L->y1[0] = s->x;
            L->y1[1] = 0;
            L->y1[2] = y;
            L->k7[0] = L->k7[1] = 0;
            L->k7[2] = L->kp[6];
            L->err = P_FABS(h * DP_E(L->kp)) * s->inv_ep;
        } else {
            aia_real ex, ev, ep, nrm;
            L->y1[0] = s->x + h * DP_B(L->kx);
            L->y1[1] = s->v + h * DP_B(L->kv);
            L->y1[2] = s->p2 + h * DP_B(L->kp);
            L->kx[6] = L->y1[1];
            deriv_slide(s, L->y1[0], L->y1[1], L->y1[2], L->dir, L->in, L->out, &L->kv[6], &L->kp[6]);
            L->k7[0] = L->kx[6];
            L->k7[1] = L->kv[6];
            L->k7[2] = L->kp[6];
            ex = P_FABS(h * DP_E(L->kx));
            ev = P_FABS(h * DP_E(L->kv));
            ep = P_FABS(h * DP_E(L->kp));
            nrm = ex * s->inv_ex;
            if (!(ev * s->inv_ev <= nrm)) {
                nrm = ev * s->inv_ev; /* also NaN */
            }
            if (!(ep * s->inv_ep <= nrm)) {
                nrm = ep * s->inv_ep;
            }
            L->err = nrm;
        }
    }
}
#undef DP_STAGE

/* Where in a trial step (0 .. 1) the first event lies that changes the mode:
 * a stop reached, the piston sticking or its friction turning, a stuck piston
 * breaking away (linear interpolation); 2 if none.  *h_loc: the length of a
 * step over the event that is accepted: dt_int, dt_int / MAX_SPLIT for a stop
 * (a piston that hits it at speed compresses chamber 2 fast until it is
 * there: ~3e7 Pa/s at 0.3 m/s for the default plant).  An accepted step
 * advances at least h_loc / 4, which bounds the steps of a call. */
static aia_real event_frac(const aia_pneu *s, const aia_real *y1, aia_real dir, int stuck, aia_real *h_loc)
{
    const aia_pneu_params *p = &s->p;
    aia_real fr = 2;
    *h_loc = p->dt_int;
    if (stuck) {
        aia_real f0 = applied_force(s, s->x, s->p2), f1 = applied_force(s, s->x, y1[2]);
        if (f1 > p->f_static && s->x < p->stroke) {
            fr = (p->f_static - f0) / (f1 - f0);
        } else if (f1 < -p->f_static && s->x > 0) {
            fr = (-p->f_static - f0) / (f1 - f0);
        }
    } else if (y1[0] <= 0) {
        fr = s->x / (s->x - y1[0]);
        *h_loc = p->dt_int / (aia_real)MAX_SPLIT;
    } else if (y1[0] >= p->stroke) {
        fr = (p->stroke - s->x) / (y1[0] - s->x);
        *h_loc = p->dt_int / (aia_real)MAX_SPLIT;
    } else if (y1[1] * dir <= 0 || P_FABS(y1[1]) < p->v_stick) {
        aia_real f = applied_force(s, y1[0], y1[2]);
        aia_real nd = P_FABS(y1[1]) >= p->v_stick ? (y1[1] > 0 ? 1 : -1) : (f > 0 ? 1 : -1);
        if (P_FABS(f) <= p->f_static || nd != dir) {
            aia_real w0 = s->v * dir - p->v_stick, w1 = y1[1] * dir - p->v_stick;
            fr = w0 > 0 ? w0 / (w0 - w1) : 0;
        }
    }
    if (!(fr >= 0)) {
        fr = 0; /* also NaN */
    }
    return fr;
}

/*
 * A stuck piston with both valves closed (integration by error): P2 alone
 * under the leak, dP2/dt = q(P2) = (n R T / V2) mdot_leak(P2) at the fixed
 * volume, over the whole remaining segment h in one step of Heun's method
 * (two evaluations of the flow instead of the seven of a Dormand-Prince
 * step).  Accepted when the step is smooth: the difference between Heun's
 * and Euler's results (Euler's local error, h^2/2 |q q'|) at most
 * LEAK_EST rk_tol p_supply; Heun's own error is smaller than that by about
 * |h q'| (under 1e-6 at the default leak over a 1 ms sample, where the
 * estimate itself is about 1e-13 Pa).  The solution of a scalar autonomous
 * equation is monotone in time, and so is the applied force in P2: the
 * piston stays stuck over the step exactly when it does at its end, so the
 * break-away test at the end is the test of the whole step.  Returns 1 with
 * P2 advanced, or 0 with the plant unchanged (not smooth, a break-away
 * inside: the Dormand-Prince steps take the segment, locating the event).
 */
#define LEAK_EST R_(1e-3)
static int leak_step(aia_pneu *s, aia_real h)
{
    const aia_real g = s->nrt / (s->p.v_dead2 + s->a_p * s->x);
    const aia_real p0 = s->p2;
    const aia_real q0 = g * net_flow(s, p0, 0, 0);
    const aia_real pe = p0 + h * q0;
    const aia_real q1 = g * net_flow(s, pe, 0, 0);
    const aia_real p1 = p0 + R_(0.5) * h * (q0 + q1);
    if (!(P_FABS(p1 - pe) * s->inv_ep <= LEAK_EST)) {
        return 0; /* also NaN */
    }
    s->p2 = p1;
    if (breakaway(s) != 0) {
        s->p2 = p0;
        return 0;
    }
    return 1;
}

/*
 * Integrate over the segment h_seg of a lane with the physical valve states
 * constant, by error (rk_tol > 0): ie_next() sets up the next trial step
 * (dp_trials computes it), ie_after() accepts or retries it.  Each trial step
 * takes one unit of the lane's budget (ie_next returns -1 when it runs out:
 * the caller restores the plant); a step is at least dt_int / MAX_SPLIT
 * (accepted there whatever its error) and a trial step longer than dt_int
 * that crosses an event is retried shorter (ending before the event, or in a
 * step of at most dt_int over it), so every accepted step advances by at
 * least dt_int / MAX_SPLIT and the segment ends.  ie_next: 1 a trial step
 * is set up, 0 the segment is done.
 */
static int ie_next(pneu_lane *L)
{
    aia_pneu *s = L->s;
    const aia_real h_min = s->p.dt_int / (aia_real)MAX_SPLIT;
    const int stuck = s->stuck;
    const aia_real dir = (aia_real)s->dir;
    aia_real h = s->h_next;
    if (!(L->h_seg > s->tol_t)) {
        return 0;
    }
    if (stuck && !L->in && !L->out && s->k_leak <= 0) {
        return 0; /* nothing moves, nothing flows */
    }
    if (!(isfinite(s->x) && isfinite(s->v) && isfinite(s->p2))) {
        return 0; /* aia_pneu_advance() reports it (AIA_ERR_PNEU_DIVERGED) */
    }
    if (stuck && !L->in && !L->out && L->h_cut <= 0 && leak_step(s, L->h_seg)) {
        return 0; /* the rest of the segment in one step: P2 under the leak */
    }
    if (L->budget <= 0) {
        return -1;
    }
    --L->budget;
    if (!(h >= h_min)) {
        h = h_min;
    }
    if (L->h_cut > 0) {
        if (L->h_cut < h) {
            h = L->h_cut; /* a retry; locating an event it may be below h_min */
        }
    } else if (h > L->h_seg - h_min) {
        h = L->h_seg; /* no sliver left before the segment's end */
    }
    if (h > L->h_seg) {
        h = L->h_seg;
    }
    if (!L->have_k1) {
        const aia_real y0[3] = {s->x, s->v, s->p2};
        deriv_any(s, y0, dir, stuck, L->in, L->out, L->k1);
    }
    L->have_k1 = 1; /* k1 stays the derivative at the state of s until a step is accepted */
    L->h = h;
    L->stuck = stuck;
    L->dir = dir;
    return 1;
}

static void ie_after(pneu_lane *L)
{
    aia_pneu *s = L->s;
    const aia_real h_min = s->p.dt_int / (aia_real)MAX_SPLIT;
    const aia_real h = L->h, err = L->err, dir = L->dir;
    const int stuck = L->stuck;
    aia_real fac;
    int c;
    if (err <= R_(1.0)) {
        fac = err > 0 ? R_(0.9) / P_SQRT(P_SQRT(err)) : DP_FAC_MAX;
        if (fac > DP_FAC_MAX) {
            fac = DP_FAC_MAX;
        }
    } else {
        fac = err == err ? R_(0.9) / P_SQRT(P_SQRT(err)) : DP_FAC_MIN;
        if (fac < DP_FAC_MIN) {
            fac = DP_FAC_MIN;
        }
        if (h > h_min) {
            /* rejected: the retry is shorter (a cut, so not stretched to
             * the segment's end), at least h_min */
            s->h_next = h * fac;
            L->h_cut = s->h_next > h_min ? s->h_next : h_min;
            return;
        }
    }
    if (h > h_min) {
        aia_real h_loc, fr = event_frac(s, L->y1, dir, stuck, &h_loc);
        if (fr < 1 && h > h_loc) {
            /* an event inside: retry ending a quarter of h_loc before it,
             * or (near) just past it in a step of at most h_loc */
            aia_real hr = fr * h;
            hr = hr > R_(0.5) * h_loc ? hr - R_(0.25) * h_loc : hr + R_(0.5) * h_loc;
            L->h_cut = hr < h ? hr : R_(0.5) * h;
            return;
        }
    }
    /* accepted */
    s->x = L->y1[0];
    s->v = L->y1[1];
    s->p2 = L->y1[2];
    if (stuck) {
        release(s);
    } else {
        after_slide(s, dir);
    }
    if (s->stuck == stuck && (aia_real)s->dir == dir && s->x == L->y1[0] && s->v == L->y1[1]) {
        for (c = 0; c < 3; c++) {
            L->k1[c] = L->k7[c]; /* FSAL */
        }
    } else {
        L->have_k1 = 0;
    }
    /* a step cut short (segment end, event) keeps the step it was cut from
     * unless its error asks for less */
    s->h_next = (h < s->h_next && s->h_next < h * fac) ? s->h_next : h * fac;
    L->h_cut = 0;
    L->h_seg -= h;
}

/* ------------------------------------------------------------ valves/PWM */

static void set_cmd(aia_pneu *s, int is_in, int cmd)
{
    int *c = is_in ? &s->cmd_in : &s->cmd_out;
    int *o = is_in ? &s->open_in : &s->open_out;
    aia_real *pend = is_in ? &s->pend_in : &s->pend_out;
    if (*c == cmd) {
        return;
    }
    *c = cmd;
    if (cmd == *o) {
        *pend = 0; /* the pulse was shorter than the delay: swallowed */
        return;
    }
    *pend = cmd ? s->p.t_open : s->p.t_close;
    if (*pend <= s->tol_t) {
        *pend = 0;
        *o = cmd;
    }
}

static void latch(aia_pneu *s, aia_real duty)
{
    aia_real on = P_FABS(duty) * s->p.t_pwm;
    int active = on > s->tol_t;
    s->duty = active ? duty : 0;
    set_cmd(s, 1, active && duty > 0);
    set_cmd(s, 0, active && duty < 0);
}

/* Time of the current period's falling command edge, or a large value if none. */
static aia_real falling_edge(const aia_pneu *s)
{
    aia_real on = P_FABS(s->duty) * s->p.t_pwm;
    if ((s->cmd_in || s->cmd_out) && on < s->p.t_pwm - s->tol_t) {
        return on;
    }
    return R_(2.0) * s->p.t_pwm + R_(1.0);
}

/* The load step happens now: the force after it is in effect, and a stuck
 * piston breaks away at once if that force exceeds break-away (a sliding one
 * is re-examined by the Karnopp test at the end of its next RK4 step). */
static void load_step(aia_pneu *s)
{
    s->load_pending = 0;
    s->f_bias_now = s->f_bias_step;
    if (s->stuck) {
        release(s);
    }
}

/* -------------------------------------------------------------- lifecycle */

#define PNEU_IS_SET_UP(s) ((s)->magic == AIA_PNEU_MAGIC)

/* AIA_ERR_NULL for a NULL plant s or output out (out = s where there is
 * none), AIA_ERR_STATE for a plant aia_pneu_init() has not set up, else AIA_OK */
static aia_status pneu_check(const aia_pneu *s, const void *out)
{
    if (s == NULL || out == NULL) {
        return AIA_ERR_NULL;
    }
    if (!PNEU_IS_SET_UP(s)) {
        return AIA_ERR_STATE;
    }
    return AIA_OK;
}

aia_status aia_pneu_check(const aia_pneu *s)
{
    return pneu_check(s, s);
}

aia_status aia_pneu_check_dt(const aia_pneu *s, aia_real dt)
{
    aia_status st = pneu_check(s, s);
    if (st != AIA_OK) {
        return st;
    }
    if (!isfinite(dt) || dt <= 0) {
        return AIA_ERR_DT;
    }
    /* in double: dt_int * 1e6 cannot overflow, the ratio is exact enough */
    if (!((double)dt <= (double)AIA_PNEU_MAX_STEPS * (double)s->p.dt_int)) {
        return AIA_ERR_PNEU_STEPS;
    }
    return AIA_OK;
}

aia_status aia_pneu_init(aia_pneu *s, const aia_pneu_params *prm)
{
    aia_status st;
    aia_real a_rod, a_ann, zi, zo, k0;
    if (s == NULL || prm == NULL) {
        return AIA_ERR_NULL;
    }
    st = aia_pneu_params_check(prm, NULL);
    if (st != AIA_OK) {
        return st;
    }
    memset(s, 0, sizeof *s);
    s->p = *prm;
    s->a_p = R_(0.25 * 3.14159265358979323846) * prm->bore * prm->bore;
    a_rod = R_(0.25 * 3.14159265358979323846) * prm->rod * prm->rod;
    a_ann = s->a_p - a_rod;
    s->f_bias = prm->p_chamber1 * a_ann + prm->p_atm * a_rod + prm->f_load;
    s->f_bias_step = s->f_bias + prm->f_step;
    k0 = R_(AIA_PNEU_RHO_REF) * P_SQRT(R_(AIA_PNEU_T_REF) / prm->t_supply);
    s->k_in = prm->c_in * k0;
    s->k_out = prm->c_out * k0;
    s->k_leak = prm->c_leak * k0;
    s->inv_1mb_in = R_(1.0) / (R_(1.0) - prm->b_in);
    s->inv_1mb_out = R_(1.0) / (R_(1.0) - prm->b_out);
    zi = (prm->r_lam - prm->b_in) * s->inv_1mb_in;
    zo = (prm->r_lam - prm->b_out) * s->inv_1mb_out;
    s->lam_in = P_SQRT(R_(1.0) - zi * zi) / (R_(1.0) - prm->r_lam);
    s->lam_out = P_SQRT(R_(1.0) - zo * zo) / (R_(1.0) - prm->r_lam);
    s->inv_p_supply = R_(1.0) / prm->p_supply;
    s->nrt = prm->n_poly * R_(AIA_PNEU_R_AIR) * prm->t_supply;
    s->n_ap = prm->n_poly * s->a_p;
    s->inv_mass = R_(1.0) / prm->mass;
    s->inv_vs2 = R_(1.0) / (prm->v_stribeck * prm->v_stribeck);
    s->tol_t = R_(1e-4) * prm->dt_int;
    {
        /* the error scales of integration by error; rk_tol is floored at 64 ulp */
        const aia_real tol = prm->rk_tol > R_(64.0) * AIA_PNEU_EPS ? prm->rk_tol : R_(64.0) * AIA_PNEU_EPS;
        s->inv_ex = R_(1.0) / (tol * prm->stroke);
        s->inv_ev = prm->t_pwm / (tol * prm->stroke);
        s->inv_ep = R_(1.0) / (tol * prm->p_supply);
    }
    s->magic = AIA_PNEU_MAGIC;
    return aia_pneu_reset(s);
}

aia_status aia_pneu_reset(aia_pneu *s)
{
    aia_status st = pneu_check(s, s);
    if (st != AIA_OK) {
        return st;
    }
    s->x = s->p.x_init;
    s->v = 0;
    /* the load step: pending, or (t_step == 0) in effect from the start */
    s->load_pending = s->p.f_step != 0 && s->p.t_step > 0;
    s->f_bias_now = (s->p.f_step != 0 && !s->load_pending) ? s->f_bias_step : s->f_bias;
    if (s->p.p2_init > 0) {
        s->p2 = s->p.p2_init;
    } else {
        aia_real pb = (s->f_bias_now + s->p.k_load * s->x) / s->a_p;
        if (pb < s->p.p_atm) {
            pb = s->p.p_atm;
        }
        if (pb > s->p.p_supply) {
            pb = s->p.p_supply;
        }
        s->p2 = pb;
    }
    s->tau = 0;
    s->duty = 0;
    s->pend_in = 0;
    s->pend_out = 0;
    s->time = 0;
    s->h_next = s->p.dt_int;
    s->stuck = 1;
    s->dir = 1;
    s->need_latch = 1;
    s->cmd_in = s->cmd_out = 0;
    s->open_in = s->open_out = 0;
    s->n_breakaway = 0;
    {
        int d = breakaway(s);
        if (d != 0) {
            s->stuck = 0;
            s->dir = d;
        }
    }
    return AIA_OK;
}

aia_real aia_pneu_output(const aia_pneu *s)
{
    if (s == NULL || !PNEU_IS_SET_UP(s)) {
        return (aia_real)NAN;
    }
    return s->x * R_(1000.0);
}

/*
 * Bounds of one aia_pneu_advance() call (the proof that it returns).  dt <=
 * AIA_PNEU_MAX_STEPS dt_int and dt_int <= t_pwm, so the call spans at most
 * n_per = dt / t_pwm + 2 PWM periods (partial ones at both ends).  Each pass
 * of the event loop ends at the nearest event, or at the end of dt; a period
 * has at most four events (two valve completions, the falling command edge,
 * its end), and rounding can split an event over two passes: 8 passes a
 * period; the load step adds one event to one call (LOAD_PASSES).  PASS_FACTOR = 32 leaves a factor 4 for float, where one pass's
 * rem -= h rounds by up to 2^-24 rem <= t_pwm / 16.  The RK4 steps of the
 * call: ceil(h / dt_int) per pass, so at most dt / dt_int + passes, twice
 * that where a slow step of the leak-only mode is redone.  Reaching either
 * bound (not seen for any accepted input: the fuzz target checks it) returns
 * AIA_ERR_PNEU_STEPS with the plant restored.
 */
#define PASS_FACTOR 32
#define LOAD_PASSES 2

/*
 * What aia_pneu_advance() changes: the state fields, from x to the end of
 * aia_pneu (the parameters and derived constants before them are only read).
 * An error restores them from a copy taken on entry (a copy of the state
 * alone: a fifth of the struct, measurable at one call per control sample).
 */
#define PNEU_STATE_OFF offsetof(aia_pneu, x)
#define PNEU_STATE_SIZE (sizeof(aia_pneu) - offsetof(aia_pneu, x))
#define PNEU_SAVE(s, save) memcpy((unsigned char *)&(save) + PNEU_STATE_OFF, \
                                  (const unsigned char *)(s) + PNEU_STATE_OFF, PNEU_STATE_SIZE)
#define PNEU_RESTORE(s, save) memcpy((unsigned char *)(s) + PNEU_STATE_OFF, \
                                     (const unsigned char *)&(save) + PNEU_STATE_OFF, PNEU_STATE_SIZE)

/* The start of aia_pneu_advance(s, u, dt) in lane L: the checks, the copy
 * of the state, the bounds, the latch and a load step due now. */
static void lane_begin(pneu_lane *L, aia_pneu *s, aia_real u, aia_real dt)
{
    aia_status ret = aia_pneu_check_dt(s, dt);
    L->s = s;
    L->phase = LANE_DONE;
    L->ret = ret;
    if (ret != AIA_OK) {
        return;
    }
    if (!isfinite(u)) {
        L->duty = 0;
        L->ret = AIA_WARN_NONFINITE_INPUT;
    } else {
        L->duty = u > 100 ? R_(1.0) : (u < -100 ? R_(-1.0) : u * R_(0.01));
    }
    PNEU_SAVE(s, L->save);
    /* both <= 32 (1e6 + 2) and 2 (1e6 + 1 + 3.2e7): no overflow of a 32-bit long */
    L->max_pass = PASS_FACTOR * ((long)((double)dt / (double)s->p.t_pwm) + 2) + LOAD_PASSES;
    L->budget = 2 * ((long)((double)dt / (double)s->p.dt_int) + 1 + L->max_pass);
    if (s->p.rk_tol > 0) {
        /* integration by error: accepted steps down to dt_int / (4 MAX_SPLIT)
         * while a stop is located, and the rejected and event trials between
         * them (at most ~25: step factors >= 0.2 and <= 0.9, halving event
         * retries); bounded in double, at most 2^30 */
        double b = (double)L->budget * (128.0 * MAX_SPLIT);
        L->budget = b < 1073741824.0 ? (long)b : 1073741824L;
    }
    if (s->need_latch) {
        latch(s, L->duty);
        s->need_latch = 0;
    }
    L->to_step = 0;
    if (s->load_pending) {
        /* time to the load step, counted down like the valve delays */
        L->to_step = s->p.t_step - s->time;
        if (L->to_step <= s->tol_t) {
            load_step(s);
        }
    }
    L->dt = dt;
    L->rem = dt;
    L->pass = 0;
    L->phase = LANE_PASS;
}

/* The end of a pass of lane L that advanced by h: the events at this
 * instant (valve completions, command edge, period end). */
static void lane_events(pneu_lane *L, aia_real h)
{
    aia_pneu *s = L->s;
    const aia_real tol = s->tol_t, t_pwm = s->p.t_pwm;
    s->tau += h;
    L->rem -= h;
    if (s->cmd_in != s->open_in) {
        s->pend_in -= h;
        if (s->pend_in <= tol) {
            s->pend_in = 0;
            s->open_in = s->cmd_in;
        }
    }
    if (s->cmd_out != s->open_out) {
        s->pend_out -= h;
        if (s->pend_out <= tol) {
            s->pend_out = 0;
            s->open_out = s->cmd_out;
        }
    }
    if (s->load_pending) {
        L->to_step -= h;
        if (L->to_step <= tol) {
            load_step(s);
        }
    }
    if (s->tau >= falling_edge(s) - tol) {
        set_cmd(s, 1, 0);
        set_cmd(s, 0, 0);
    }
    if (s->tau >= t_pwm - tol) {
        s->tau = 0;
        if (L->rem > tol) {
            latch(s, L->duty);
        } else {
            s->need_latch = 1;
        }
    }
    L->pass++;
}

/* An error of lane L: the plant as it was on entry. */
static void lane_fail(pneu_lane *L, aia_status st)
{
    PNEU_RESTORE(L->s, L->save);
    L->ret = st;
    L->phase = LANE_DONE;
}

/*
 * Run lane L until it needs a trial step of integration by error (1: set up
 * by ie_next) or its call is complete (0; the status in L->ret).  The fixed
 * RK4 steps (rk_tol 0) are taken here, one lane at a time.
 */
static int lane_run(pneu_lane *L)
{
    aia_pneu *s = L->s;
    while (L->phase != LANE_DONE) {
        const aia_real tol = s->tol_t;
        aia_real h, fe;
        if (L->phase == LANE_SEG) {
            const int r = ie_next(L);
            if (r > 0) {
                return 1;
            }
            if (r < 0) {
                lane_fail(L, AIA_ERR_PNEU_STEPS);
                return 0;
            }
            L->phase = LANE_PASS;
            lane_events(L, L->hp);
            continue;
        }
        if (!(L->rem > tol)) {
            /* NaN and Inf never poison the state: an unstable integration
             * is an error, and the plant stays as it was */
            if (!isfinite(s->x) || !isfinite(s->v) || !isfinite(s->p2)) {
                lane_fail(L, AIA_ERR_PNEU_DIVERGED);
                return 0;
            }
            s->time += L->dt;
            L->phase = LANE_DONE;
            return 0;
        }
        /* a pass: to the nearest event, or to the end of dt */
        if (L->pass >= L->max_pass) {
            lane_fail(L, AIA_ERR_PNEU_STEPS);
            return 0;
        }
        h = s->p.t_pwm - s->tau;
        fe = falling_edge(s) - s->tau;
        if (fe > 0 && fe < h) {
            h = fe;
        }
        if (s->cmd_in != s->open_in && s->pend_in < h) {
            h = s->pend_in;
        }
        if (s->cmd_out != s->open_out && s->pend_out < h) {
            h = s->pend_out;
        }
        if (s->load_pending && L->to_step < h - tol) {
            /* cut at the step; within tol of the end of h it is at the end (the
             * clock's rounding must not split the step before it) */
            h = L->to_step;
        }
        if (h > L->rem) {
            h = L->rem;
        }
        if (h > tol) {
            if (s->p.rk_tol > 0) {
                L->h_seg = L->hp = h;
                L->h_cut = 0;
                L->have_k1 = 0;
                L->in = s->open_in;
                L->out = s->open_out;
                L->phase = LANE_SEG;
                continue;
            }
            if (!integrate(s, h, &L->budget)) {
                lane_fail(L, AIA_ERR_PNEU_STEPS);
                return 0;
            }
        } else if (h < 0) {
            h = 0;
        }
        lane_events(L, h);
    }
    return 0;
}

aia_status aia_pneu_advance(aia_pneu *s, aia_real u, aia_real dt)
{
    pneu_lane L, *w = &L;
    lane_begin(&L, s, u, dt);
    while (lane_run(&L)) {
        dp_trials(&w, 1);
        ie_after(&L);
    }
    return L.ret;
}

aia_status aia_pneu_advance_lanes(aia_pneu *const *s, const aia_real *u, const aia_real *dt, int n,
                                  aia_status *st)
{
    pneu_lane L[AIA_PNEU_LANES], *w[AIA_PNEU_LANES];
    int i, j;
    if (s == NULL || u == NULL || dt == NULL || st == NULL) {
        return AIA_ERR_NULL;
    }
    if (n < 1 || n > AIA_PNEU_LANES) {
        return AIA_ERR_SIM_OPTIONS;
    }
    for (i = 0; i < n; i++) {
        for (j = 0; j < i; j++) {
            if (s[j] == s[i] && s[i] != NULL) {
                return AIA_ERR_SIM_OPTIONS; /* one plant twice */
            }
        }
    }
    for (i = 0; i < n; i++) {
        lane_begin(&L[i], s[i], u[i], dt[i]);
    }
    /* rounds: every lane runs to its next trial step, then the trial steps
     * of all of them are computed together; each round takes one unit of
     * the budget of every lane in it, so the loop ends */
    for (;;) {
        int m = 0;
        for (i = 0; i < n; i++) {
            if (lane_run(&L[i])) {
                w[m++] = &L[i];
            }
        }
        if (m == 0) {
            break;
        }
        dp_trials(w, m);
        for (j = 0; j < m; j++) {
            ie_after(w[j]);
        }
    }
    for (i = 0; i < n; i++) {
        st[i] = L[i].ret;
    }
    return AIA_OK;
}

/* ----------------------------------------------------------- diagnostics */

aia_status aia_pneu_balance_pressure(const aia_pneu *s, aia_real x, aia_real *p2)
{
    aia_status st = pneu_check(s, p2);
    if (st != AIA_OK) {
        return st;
    }
    *p2 = (s->f_bias_now + s->p.k_load * x) / s->a_p;
    return AIA_OK;
}

aia_status aia_pneu_air_mass(const aia_pneu *s, aia_real *m)
{
    aia_real vol, rho_s;
    aia_status st = pneu_check(s, m);
    if (st != AIA_OK) {
        return st;
    }
    vol = s->p.v_dead2 + s->a_p * s->x;
    rho_s = s->p.p_supply / (R_(AIA_PNEU_R_AIR) * s->p.t_supply);
    *m = rho_s * P_POW(s->p2 / s->p.p_supply, R_(1.0) / s->p.n_poly) * vol;
    return AIA_OK;
}

aia_status aia_pneu_mass_flow(const aia_pneu *s, aia_real *mdot)
{
    aia_status st = pneu_check(s, mdot);
    if (st != AIA_OK) {
        return st;
    }
    *mdot = net_flow(s, s->p2, s->open_in, s->open_out);
    return AIA_OK;
}
