/* Input of the cffi declaration generator: the public API, preprocessed. */
#include "aiactl/aiactl.h"
/* the fixed-point conversion, so that `aiactl export --fixed` uses the C function itself */
#include "aiactl/aia_fixed.h"
