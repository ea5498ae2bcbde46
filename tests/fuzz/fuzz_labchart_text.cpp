// libFuzzer harness: the labchart_text parser (see entry_points.cpp for what it is fed).
#include "entry_points.hpp"

BCG_FUZZ_HARNESS("labchart_text")
