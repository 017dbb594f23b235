/**
 * @file aia_pneumatic.h
 * @brief Physics-based model of the intelligent pneumatic actuator (IPA).
 *
 * PLACEHOLDER INTERFACE: the full model (PWM on/off valves, ISO 6358 flow,
 * compressible chamber 2, Karnopp friction, end stops) is being written in
 * aia_pneumatic.c; the names below are the contract the simulator relies on.
 */
#ifndef AIACTL_AIA_PNEUMATIC_H
#define AIACTL_AIA_PNEUMATIC_H

#include "aia_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Parameters of the pneumatic plant (SI units inside; position output in mm). */
typedef struct {
    aia_real dt_int;     /**< integration step, s */
} aia_pneu_params;

/** State of the pneumatic plant. */
typedef struct {
    aia_pneu_params p;
    aia_real x;          /**< piston position, m */
} aia_pneu;

aia_status aia_pneu_params_default(aia_pneu_params *prm);
aia_status aia_pneu_init(aia_pneu *s, const aia_pneu_params *prm);
aia_status aia_pneu_reset(aia_pneu *s);
/** Piston position in mm at the current instant. */
aia_real aia_pneu_output(const aia_pneu *s);
/** Advance dt seconds with the command u held (u: valve command, see the model docs). */
aia_status aia_pneu_advance(aia_pneu *s, aia_real u, aia_real dt);

#ifdef __cplusplus
}
#endif

#endif /* AIACTL_AIA_PNEUMATIC_H */
