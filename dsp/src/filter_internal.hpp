// The band-pass without checks of the input or copies of it, for the long
// channels of a night's recording.
#pragma once

#include <span>
#include <vector>

#include "bcg/dsp/filter.hpp"
#include "bcg/large_buffer.hpp"

namespace bcg::dsp::detail {

/// bandpass() on `x` itself (x must be finite; the config is checked).
void bandpass_in_place(std::span<double> x, double fs_hz, const BandpassConfig& config);

/// bandpass() of x (which must be finite; the config is checked) into a fresh buffer.
LargeVector<double> bandpassed_copy(std::span<const double> x, double fs_hz, const BandpassConfig& config);

}  // namespace bcg::dsp::detail
