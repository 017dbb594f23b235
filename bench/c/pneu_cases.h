/*
 * The two closed-loop cases of the pneumatic benchmarks (bench_pneu.c, pneu_phases.c):
 *  - chattering (sweep = 0): the default plant, the paper's PI (27, 3.5) with valve limits +-100 %,
 *    encoder 0.01 mm and noise 0.005 mm, 10 s at 1 ms, step 0 -> 100 mm;
 *  - sweep (sweep = 1): the same controller and sensor, mass +-30 %, supply +-10 %, friction +-30 %,
 *    steps of 10-150 mm anywhere in the stroke (bench/bench_sweep.py's physics sweep), drawn from
 *    rng_s (reset it to 12345 before the runs of a case).
 */
#ifndef AIACTL_BENCH_PNEU_CASES_H
#define AIACTL_BENCH_PNEU_CASES_H
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "aiactl/aiactl.h"

static uint64_t rng_s = 12345;
static double urand(void)
{
    rng_s = rng_s * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(rng_s >> 11) * (1.0 / 9007199254740992.0);
}

#define T_END 10.0
#define DT 1e-3
#define NS 10000L

typedef struct {
    aia_ctrl c;
    aia_plant p;
    aia_sim_opts o;
    aia_summary s;
} run_t;

static void setup(run_t *r, int sweep, double tol, uint64_t seed, aia_real *ref)
{
    aia_ctrl_config cfg;
    aia_pneu_params prm;
    aia_pneu pn;
    double x0 = 0.0, x1 = 100.0;
    long k;
    aia_ctrl_config_default(&cfg);
    cfg.dt = (aia_real)DT;
    cfg.kp = 27;
    cfg.ki = 3.5;
    cfg.u_min = -100;
    cfg.u_max = 100;
    aia_pneu_params_default(&prm);
    if (sweep) {
        double fm = 0.7 + 0.6 * urand(), fp = 0.9 + 0.2 * urand(), ff = 0.7 + 0.6 * urand();
        double size = 10 + 140 * urand();
        int up = urand() < 0.5;
        prm.mass *= (aia_real)fm;
        prm.p_supply = (aia_real)((prm.p_supply - prm.p_atm) * fp + prm.p_atm);
        prm.p_chamber1 = (aia_real)((prm.p_chamber1 - prm.p_atm) * fp + prm.p_atm);
        prm.f_static *= (aia_real)ff;
        prm.f_coulomb *= (aia_real)ff;
        prm.c_viscous *= (aia_real)ff;
        x0 = up ? urand() * (200 - size) : size + urand() * (200 - size);
        x1 = up ? x0 + size : x0 - size;
    }
    prm.x_init = (aia_real)(x0 * 1e-3);
    prm.rk_tol = (aia_real)tol;
    if (aia_pneu_init(&pn, &prm) != AIA_OK || aia_plant_from_pneu(&r->p, &pn) != AIA_OK ||
        aia_ctrl_init(&r->c, &cfg) != AIA_OK) {
        fprintf(stderr, "setup failed\n");
        exit(2);
    }
    aia_sim_opts_default(&r->o, NS, (aia_real)DT);
    r->o.y_quantum = (aia_real)0.01;
    r->o.noise_std = (aia_real)0.005;
    r->o.noise_seed = seed;
    r->o.y_initial = (aia_real)x0;
    for (k = 0; k < NS; k++) {
        ref[k] = (aia_real)x1;
    }
}

#endif
