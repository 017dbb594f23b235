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
    if (p->delay_len != 0 &&
        (p->delay_len < 1 || p->delay_buf == NULL || p->delay_pos < 0 || p->delay_pos >= p->delay_len ||
         p->delay_sub < 0 || p->delay_sub >= p->substeps || (p->delay_split != 0 && p->delay_split != 1))) {
        return AIA_ERR_PLANT_DELAY;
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

/* An entry point's check of its plant argument. */
static aia_status lss_arg(const aia_lss *p)
{
    return p == NULL ? AIA_ERR_NULL : lss_check(p);
}

aia_status aia_lss_reset(aia_lss *p)
{
    int i;
    const aia_status st = lss_arg(p);
    if (st != AIA_OK) {
        return st;
    }
    for (i = 0; i < p->n; i++) {
        p->x[i] = p->x0[i];
    }
    if (p->delay_len > 0) {
        long k;
        for (k = 0; k < p->delay_len; k++) {
            p->delay_buf[k] = p->u_before;
        }
        p->delay_pos = 0;
    }
    return AIA_OK;
}

aia_status aia_lss_set_delay(aia_lss *p, long d, int m, const aia_real *B_new, const aia_real *B_old,
                             aia_real *buf, long buf_len, aia_real u_before)
{
    int i;
    const aia_status st = lss_arg(p);
    if (st != AIA_OK) {
        return st;
    }
    if (d < 0 || m < 0 || m >= p->substeps || (B_new == NULL) != (B_old == NULL)) {
        return AIA_ERR_PLANT_DELAY;
    }
    if (!isfinite(u_before)) {
        return AIA_ERR_PLANT_VALUE;
    }
    if (B_new != NULL) {
        for (i = 0; i < p->n; i++) {
            if (!isfinite(B_new[i]) || !isfinite(B_old[i])) {
                return AIA_ERR_PLANT_VALUE;
            }
        }
    }
    if (d == 0 && m == 0 && B_new == NULL) {
        /* no delay: the plant of aia_lss_init */
        p->delay_len = 0;
        p->delay_pos = 0;
        p->delay_sub = 0;
        p->delay_split = 0;
        p->delay_buf = NULL;
        p->u_before = 0;
        for (i = 0; i < AIA_MAX_ORDER; i++) {
            p->B_new[i] = 0;
            p->B_old[i] = 0;
        }
        return AIA_OK;
    }
    if (buf == NULL) {
        return AIA_ERR_NULL;
    }
    if (d >= buf_len) { /* d + 1 > buf_len without overflow */
        return AIA_ERR_PLANT_DELAY;
    }
    p->delay_len = d + 1;
    p->delay_sub = m;
    p->delay_split = B_new != NULL;
    for (i = 0; i < AIA_MAX_ORDER; i++) {
        p->B_new[i] = (B_new != NULL && i < p->n) ? B_new[i] : 0;
        p->B_old[i] = (B_old != NULL && i < p->n) ? B_old[i] : 0;
    }
    p->u_before = u_before;
    p->delay_buf = buf;
    for (d = 0; d < p->delay_len; d++) {
        buf[d] = u_before;
    }
    p->delay_pos = 0;
    return AIA_OK;
}

static aia_real aia_lss_output(const aia_lss *p, aia_real u)
{
    aia_real y = 0;
    int i;
    for (i = 0; i < p->n; i++) {
        y += p->C[i] * p->x[i];
    }
    if (p->delay_len > 0) {
        u = p->delay_buf[p->delay_pos]; /* u_{k-d-1}: the input the plant holds at t_k */
    }
    return y + p->D * u;
}

/* x <- A x + B u (one sub-step) */
static void lss_substep(aia_lss *p, const aia_real *B, aia_real u)
{
    aia_real xn[AIA_MAX_ORDER];
    int i, j, n = p->n;
    for (i = 0; i < n; i++) {
        aia_real acc = 0;
        for (j = 0; j < n; j++) {
            acc += p->A[i * n + j] * p->x[j];
        }
        xn[i] = acc + B[i] * u;
    }
    for (i = 0; i < n; i++) {
        p->x[i] = xn[i];
    }
}

/* The period with a transport delay: the ring gives u_{k-d-1} (old) and,
 * after u_k is stored, u_{k-d} (new); see aia_plant.h. */
static void lss_advance_delayed(aia_lss *p, aia_real u)
{
    aia_real xn[AIA_MAX_ORDER];
    const aia_real u_old = p->delay_buf[p->delay_pos];
    aia_real u_new;
    int s, i, j, n = p->n;
    p->delay_buf[p->delay_pos] = u;
    p->delay_pos = (p->delay_pos + 1 == p->delay_len) ? 0 : p->delay_pos + 1;
    u_new = p->delay_buf[p->delay_pos];
    for (s = 0; s < p->substeps; s++) {
        if (s < p->delay_sub) {
            lss_substep(p, p->B, u_old);
        } else if (s == p->delay_sub && p->delay_split) {
            for (i = 0; i < n; i++) {
                aia_real acc = 0;
                for (j = 0; j < n; j++) {
                    acc += p->A[i * n + j] * p->x[j];
                }
                xn[i] = acc + p->B_new[i] * u_new + p->B_old[i] * u_old;
            }
            for (i = 0; i < n; i++) {
                p->x[i] = xn[i];
            }
        } else {
            lss_substep(p, p->B, u_new);
        }
    }
}

static void aia_lss_advance(aia_lss *p, aia_real u)
{
    aia_real xn[AIA_MAX_ORDER];
    int s, i, j, n = p->n;
    if (p->delay_len > 0) {
        lss_advance_delayed(p, u);
        return;
    }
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
