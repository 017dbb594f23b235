/* Transitional: replaced by the physics model (issue 6). Not usable yet. */
#include "aiactl/aia_pneumatic.h"

aia_status aia_pneu_params_default(aia_pneu_params *prm) { if (!prm) return AIA_ERR_NULL; prm->dt_int = (aia_real)1e-4; return AIA_OK; }
aia_status aia_pneu_init(aia_pneu *s, const aia_pneu_params *prm) { (void)s; (void)prm; return AIA_ERR_PLANT_KIND; }
aia_status aia_pneu_reset(aia_pneu *s) { (void)s; return AIA_ERR_PLANT_KIND; }
aia_real aia_pneu_output(const aia_pneu *s) { return s->x; }
aia_status aia_pneu_advance(aia_pneu *s, aia_real u, aia_real dt) { (void)s; (void)u; (void)dt; return AIA_ERR_PLANT_KIND; }
