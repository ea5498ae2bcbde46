// libFuzzer harness: the csv parser (see entry_points.cpp for what it is fed).
#include "entry_points.hpp"

BCG_FUZZ_HARNESS("csv")
