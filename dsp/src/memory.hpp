// Memory advice for the long buffers of a night's recording.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <memory>

namespace bcg::dsp::detail {

/// Asks for transparent huge pages on the 2 MiB-aligned part of a large
/// buffer not yet touched: each fresh 4 KiB page costs a fault on first touch,
/// and on a virtual machine those faults can cost more than the filtering.
/// Advice only: nothing changes where the kernel declines.
void advise_huge_pages(const void* data, std::size_t bytes);

struct FreeMemory {
  void operator()(void* p) const noexcept { std::free(p); }
};
using HugePageArray = std::unique_ptr<double[], FreeMemory>;

/// n doubles, not initialised; when large, on whole 2 MiB-aligned huge pages
/// (advised). Throws std::bad_alloc when memory is short.
HugePageArray huge_page_array(std::size_t n);

}  // namespace bcg::dsp::detail
