#include "readers.hpp"

namespace bcg::acquisition::detail {

Recording read_labchart_text(const std::filesystem::path& path, const ReadOptions&) {
  fail_data(path.string(), "a format this build cannot read yet", "another format");
}
bool looks_like_labchart_text(std::string_view) { return false; }
}  // namespace bcg::acquisition::detail
