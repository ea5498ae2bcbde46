// What the delimited reader's two files share (delimited.cpp reads the
// header and checks the times, delimited_parallel.cpp parses the rows). Internal.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "readers.hpp"
#include "text_fields.hpp"

namespace bcg::acquisition::detail::delimited {

constexpr char whitespace = ' ';  // the delimiter "runs of spaces and tabs"

/// Raw fields of a line, quotes kept: a delimiter inside quotes does not split.
void split_fields(std::string_view line, char delimiter, std::vector<std::string_view>& fields);
/// A line whose first character after spaces and tabs is '#'.
bool is_comment(std::string_view line);
/// "tab", "semicolon", "comma" or "whitespace".
const char* delimiter_name(char delimiter);

// What the header settles for every row.
struct RowLayout {
  const std::filesystem::path& path;
  char delimiter;
  bool decimal_comma;
  bool trailing_delimiter;  // "a,b," : every row ends with the delimiter
  std::size_t header_line;
  const std::vector<std::string>& names;  // one per column
  const char* readable_from;              // the file's first byte: fields are read with the bytes before them
};

// The line of each row, stored only once rows stop being consecutive lines.
class RowLines {
 public:
  void add(std::size_t number) {
    if (count_ == 0) {
      first_ = number;
    } else if (!lines_.empty() || number != first_ + count_) {
      if (lines_.empty())
        for (std::size_t i = 0; i < count_; ++i) lines_.push_back(first_ + i);
      lines_.push_back(number);
    }
    ++count_;
  }
  // The consecutive lines first, first + 1, ..., first + count - 1.
  void add_consecutive(std::size_t first, std::size_t count) {
    if (count == 0) return;
    if (consecutive() && (count_ == 0 || first == first_ + count_)) {
      if (count_ == 0) first_ = first;
      count_ += count;
      return;
    }
    for (std::size_t i = 0; i < count; ++i) add(first + i);
  }
  // The lines of `part`, counted from `line_offset`, after these.
  void add(const RowLines& part, std::size_t line_offset) {
    if (part.consecutive() && consecutive() && (count_ == 0 || line_offset + part.first_ == first_ + count_)) {
      if (count_ == 0) first_ = line_offset + part.first_;
      count_ += part.count_;
      return;
    }
    for (std::size_t i = 0; i < part.count_; ++i) add(line_offset + part.line_of_row(i));
  }
  bool consecutive() const { return lines_.empty(); }
  std::size_t line_of_row(std::size_t i) const { return consecutive() ? first_ + i : lines_[i]; }

 private:
  std::size_t count_ = 0;
  std::size_t first_ = 0;
  std::vector<std::size_t> lines_;
};

// Runs `beside` on a helper thread while `here` runs on this one, then
// rethrows what `here` threw, else what `beside` threw; one after the
// other on this thread unless `parallel`.
template <typename Here, typename Beside>
void run_in_parallel(bool parallel, Here&& here, Beside&& beside) {
  if (!parallel) {
    here();
    beside();
    return;
  }
  HelperTask beside_task(beside);  // should `here` throw, destroying it waits for `beside`
  here();
  beside_task.get();
}

/// The rows below the header, one column each, and the line of each row.
struct ParsedRows {
  std::vector<LargeVector<double>> columns;
  RowLines row_lines;
  bool in_parallel = false;  ///< parsed in parts by two threads: a large file, whose later passes split too
};

/// Parses every row of `lines` (from the line after the header on; the
/// header too when `headerless`), in parts that this thread and a helper take
/// in turn when the rows are large. `bytes` is the whole file. Throws the
/// reader's error for the first bad row in the file.
ParsedRows parse_rows_in_parts(const RowLayout& layout, const TextLines& lines, std::string_view bytes,
                               bool headerless, std::string_view header);

}  // namespace bcg::acquisition::detail::delimited
