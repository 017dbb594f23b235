/**
 * @file aiactl.h
 * @brief Umbrella header of the aiactl C core.
 *
 * Firmware that needs only the controllers includes aia_controller.h and
 * compiles aia_controller.c and aia_types.c; the simulator parts (plants,
 * closed-loop runs, batches) live in the other files.
 */
#ifndef AIACTL_AIACTL_H
#define AIACTL_AIACTL_H

#include "aia_types.h"
#include "aia_controller.h"
#include "aia_pneumatic.h"
#include "aia_plant.h"
#include "aia_ref.h"
#include "aia_sim.h"

#endif /* AIACTL_AIACTL_H */
