// The band-pass without the copy, for the long channels of a night's recording.
#pragma once

#include <vector>

#include "bcg/dsp/filter.hpp"

namespace bcg::dsp::detail {

/// bandpass() on `x` itself (x must be finite; the config is checked).
void bandpass_in_place(std::vector<double>& x, double fs_hz, const BandpassConfig& config);

}  // namespace bcg::dsp::detail
