// libFuzzer harness: the dsp_config parser (see entry_points.cpp for what it is fed).
#include "entry_points.hpp"

BCG_FUZZ_HARNESS("dsp_config")
