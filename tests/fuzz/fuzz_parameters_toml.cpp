// libFuzzer harness: the parameters_toml parser (see entry_points.cpp for what it is fed).
#include "entry_points.hpp"

BCG_FUZZ_HARNESS("parameters_toml")
