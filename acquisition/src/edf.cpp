#include "readers.hpp"

namespace bcg::acquisition::detail {

Recording read_edf(const std::filesystem::path& path, const ReadOptions&) {
  fail_data(path.string(), "a format this build cannot read yet", "another format");
}

}  // namespace bcg::acquisition::detail
