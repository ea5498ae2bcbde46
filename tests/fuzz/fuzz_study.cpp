// libFuzzer harness: the study folder that bcg sensitivity --resume reads (see entry_points.cpp).
#include "entry_points.hpp"

BCG_FUZZ_HARNESS("study")
