/* Input of the cffi declaration generator: the public API, preprocessed. */
#include "aiactl/aiactl.h"
/* the fixed-point conversion, so that `aiactl export --fixed` uses the C function itself */
#include "aiactl/aia_fixed.h"
/* the wire protocol (aiactl.link encodes and decodes with the C functions) */
#include "aiactl/aia_link.h"
