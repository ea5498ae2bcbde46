// libFuzzer harness: the model_set parser (see entry_points.cpp for what it is fed).
#include "entry_points.hpp"

BCG_FUZZ_HARNESS("model_set")
