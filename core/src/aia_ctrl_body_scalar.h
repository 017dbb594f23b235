/*
 * Accessor macros shared by the two scalar instantiations of the controller
 * sample body (aia_ctrl_step in aia_controller.c, aia_sim_run in aia_sim.c):
 * plain C conditions and a real branch on commit.  The including file defines
 * the state and input accessors (AIA_B_CF, AIA_B_ST, AIA_B_R, AIA_B_Y,
 * AIA_B_FIRST, AIA_B_SQRT_EMAX, AIA_B_SET, AIA_B_COUNT), includes this file and
 * then aia_ctrl_body.h; aia_ctrl_body_undef.h removes them all.
 */
#define AIA_B_LIVE 1
#define AIA_B_FINITE(x) isfinite(x)
#define AIA_B_COSH(x) aia_cosh_scalar(x)
#define AIA_B_GATE(feature, cond) (cond)
#define AIA_B_FLAGS_T unsigned int
#define AIA_B_BOOL int
#define AIA_B_AND(a, b) ((a) && (b))
#define AIA_B_OR(a, b) ((a) || (b))
#define AIA_B_COMMIT(ok) if (ok)
