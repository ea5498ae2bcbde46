// libFuzzer harness: the CSV files `bcg compare` reads (see entry_points.cpp).
#include "entry_points.hpp"

BCG_FUZZ_HARNESS("compare_csv")
