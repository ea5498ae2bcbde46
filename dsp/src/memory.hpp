// Memory advice for the long buffers of a night's recording.
#pragma once

#include <cstddef>

namespace bcg::dsp::detail {

/// Asks for transparent huge pages on the 2 MiB-aligned part of a large
/// buffer not yet touched: each fresh 4 KiB page costs a fault on first touch,
/// and on a virtual machine those faults can cost more than the filtering.
/// Advice only: nothing changes where the kernel declines.
void advise_huge_pages(const void* data, std::size_t bytes);

}  // namespace bcg::dsp::detail
