/* Input of the cffi declaration generator: the public API, preprocessed. */
#include "aiactl/aiactl.h"
