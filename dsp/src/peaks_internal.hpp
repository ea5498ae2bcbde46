// The detectors taking their input by value, so a long channel is not copied twice.
#pragma once

#include <cstddef>
#include <vector>

#include "bcg/dsp.hpp"

namespace bcg::dsp::detail {

std::vector<std::size_t> pulse_peaks_of(std::vector<double> pulse, double fs_hz, const PulsePeakConfig& config);
std::vector<std::size_t> ecg_r_peaks_of(std::vector<double> ecg, double fs_hz, const EcgPeakConfig& config);
std::vector<std::size_t> reference_peaks_of(std::vector<double> reference, double fs_hz, const ReferenceConfig& config);

}  // namespace bcg::dsp::detail
