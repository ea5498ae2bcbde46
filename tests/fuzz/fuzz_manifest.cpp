// libFuzzer harness: the manifest that bcg batch reads (see entry_points.cpp).
#include "entry_points.hpp"

BCG_FUZZ_HARNESS("manifest")
