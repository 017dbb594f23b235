/* Linear state-space plant and the plant dispatcher. */
#include <math.h>
#include <string.h>

#include "aiactl/aia_plant.h"

#define AIA_LSS_MAGIC 0x4C535331u /* "LSS1" */

/* A linear plant set up by aia_lss_init() whose structure is intact: the
 * marker first (AIA_ERR_STATE), then n and substeps, so that no loop bound
 * or index is taken from a struct aia_lss_init() did not check. */
static aia_status lss_check(const aia_lss *p)
{
    if (p->magic != AIA_LSS_MAGIC) {
        return AIA_ERR_STATE;
    }
    if (p->n < 1 || p->n > AIA_MAX_ORDER) {
        return AIA_ERR_PLANT_ORDER;
    }
    if (p->substeps < 1 || p->substeps > AIA_MAX_SUBSTEPS) {
        return AIA_ERR_SUBSTEPS;
    }
    return AIA_OK;
}

aia_status aia_lss_init(aia_lss *p, int n, const aia_real *A, const aia_real *B,
                        const aia_real *C, aia_real D, const aia_real *x0, int substeps)
{
    int i, j;
    if (p == NULL || A == NULL || B == NULL || C == NULL) {
        return AIA_ERR_NULL;
    }
    if (n < 1 || n > AIA_MAX_ORDER) {
        return AIA_ERR_PLANT_ORDER;
    }
    if (substeps < 1 || substeps > AIA_MAX_SUBSTEPS) {
        return AIA_ERR_SUBSTEPS;
    }
    for (i = 0; i < n; i++) {
        if (!isfinite(B[i]) || !isfinite(C[i]) || (x0 != NULL && !isfinite(x0[i]))) {
            return AIA_ERR_PLANT_VALUE;
        }
        for (j = 0; j < n; j++) {
            if (!isfinite(A[i * n + j])) {
                return AIA_ERR_PLANT_VALUE;
            }
        }
    }
    if (!isfinite(D)) {
        return AIA_ERR_PLANT_VALUE;
    }
    memset(p, 0, sizeof *p);
    p->n = n;
    p->substeps = substeps;
    for (i = 0; i < n; i++) {
        for (j = 0; j < n; j++) {
            p->A[i * n + j] = A[i * n + j];
        }
        p->B[i] = B[i];
        p->C[i] = C[i];
        p->x0[i] = (x0 != NULL) ? x0[i] : 0;
        p->x[i] = p->x0[i];
    }
    p->D = D;
    p->magic = AIA_LSS_MAGIC;
    return AIA_OK;
}

aia_status aia_lss_reset(aia_lss *p)
{
    int i;
    aia_status st;
    if (p == NULL) {
        return AIA_ERR_NULL;
    }
    st = lss_check(p);
    if (st != AIA_OK) {
        return st;
    }
    for (i = 0; i < p->n; i++) {
        p->x[i] = p->x0[i];
    }
    return AIA_OK;
}

static aia_real aia_lss_output(const aia_lss *p, aia_real u)
{
    aia_real y = 0;
    int i;
    for (i = 0; i < p->n; i++) {
        y += p->C[i] * p->x[i];
    }
    return y + p->D * u;
}

static void aia_lss_advance(aia_lss *p, aia_real u)
{
    aia_real xn[AIA_MAX_ORDER];
    int s, i, j, n = p->n;
    for (s = 0; s < p->substeps; s++) {
        for (i = 0; i < n; i++) {
            aia_real acc = 0;
            for (j = 0; j < n; j++) {
                acc += p->A[i * n + j] * p->x[j];
            }
            xn[i] = acc + p->B[i] * u;
        }
        for (i = 0; i < n; i++) {
            p->x[i] = xn[i];
        }
    }
}

aia_status aia_plant_from_lss(aia_plant *p, const aia_lss *lss)
{
    aia_status st;
    if (p == NULL || lss == NULL) {
        return AIA_ERR_NULL;
    }
    st = lss_check(lss);
    if (st != AIA_OK) {
        return st;
    }
    memset(p, 0, sizeof *p);
    p->kind = AIA_PLANT_LSS;
    p->m.lss = *lss;
    return AIA_OK;
}

aia_status aia_plant_from_pneu(aia_plant *p, const aia_pneu *pneu)
{
    aia_status st;
    if (p == NULL || pneu == NULL) {
        return AIA_ERR_NULL;
    }
    st = aia_pneu_check(pneu);
    if (st != AIA_OK) {
        return st;
    }
    memset(p, 0, sizeof *p);
    p->kind = AIA_PLANT_PNEUMATIC;
    p->m.pneu = *pneu;
    return AIA_OK;
}

/* The structure of a plant (aia_plant_check without dt). */
static aia_status plant_valid(const aia_plant *p)
{
    switch (p->kind) {
    case AIA_PLANT_LSS:
        return lss_check(&p->m.lss);
    case AIA_PLANT_PNEUMATIC:
        return aia_pneu_check(&p->m.pneu);
    default:
        return AIA_ERR_PLANT_KIND;
    }
}

aia_status aia_plant_check(const aia_plant *p, aia_real dt)
{
    aia_status st;
    if (p == NULL) {
        return AIA_ERR_NULL;
    }
    st = plant_valid(p);
    if (st == AIA_OK && p->kind == AIA_PLANT_PNEUMATIC) {
        st = aia_pneu_check_dt(&p->m.pneu, dt);
    }
    return st;
}

aia_status aia_plant_output(const aia_plant *p, aia_real u_held, aia_real *y)
{
    aia_status st;
    if (p == NULL || y == NULL) {
        return AIA_ERR_NULL;
    }
    st = plant_valid(p);
    if (st != AIA_OK) {
        return st;
    }
    switch (p->kind) {
    case AIA_PLANT_LSS:
        *y = aia_lss_output(&p->m.lss, u_held);
        return AIA_OK;
    case AIA_PLANT_PNEUMATIC:
        *y = aia_pneu_output(&p->m.pneu);
        return AIA_OK;
    default:
        return AIA_ERR_PLANT_KIND;
    }
}

aia_status aia_plant_advance(aia_plant *p, aia_real u, aia_real dt)
{
    aia_status st;
    if (p == NULL) {
        return AIA_ERR_NULL;
    }
    st = plant_valid(p);
    if (st != AIA_OK) {
        return st;
    }
    switch (p->kind) {
    case AIA_PLANT_LSS:
        (void)dt; /* the matrices already encode the sample time */
        aia_lss_advance(&p->m.lss, u);
        return AIA_OK;
    case AIA_PLANT_PNEUMATIC:
        return aia_pneu_advance(&p->m.pneu, u, dt);
    default:
        return AIA_ERR_PLANT_KIND;
    }
}

aia_status aia_plant_reset(aia_plant *p)
{
    if (p == NULL) {
        return AIA_ERR_NULL;
    }
    switch (p->kind) {
    case AIA_PLANT_LSS:
        return aia_lss_reset(&p->m.lss);
    case AIA_PLANT_PNEUMATIC:
        return aia_pneu_reset(&p->m.pneu);
    default:
        return AIA_ERR_PLANT_KIND;
    }
}
