// What the two text readers (delimited.cpp, labchart_text.cpp) share: lines
// with their numbers, fields, samples parsed in place. Internal.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "bcg/acquisition.hpp"

namespace bcg::acquisition::detail {

/// The physical lines of a text file, numbered from 1, without their '\n',
/// '\r\n' or (old Mac) '\r' ending; a UTF-8 byte-order mark is skipped.
class TextLines {
 public:
  explicit TextLines(std::string_view text);
  /// The next line, or false at the end of the text.
  bool next(std::string_view& line);
  std::size_t number() const { return number_; }   ///< of the line next() gave last
  std::size_t offset() const { return offset_; }   ///< bytes before the next line
  std::size_t size() const { return text_.size(); }
  /// Splits the lines still to come at the first line end at least `bytes`
  /// after the next line's start: this one keeps the lines before it, the one
  /// returned reads the rest and numbers them from 1 (add the number of the
  /// lines before them for the file's). Empty when there is no line end to
  /// split at.
  TextLines split_after(std::size_t bytes);
  /// The text from the next line on, for a caller that parses lines itself.
  std::string_view rest() const { return text_.substr(offset_); }
  /// Marks the next `bytes` of text, `lines` whole lines ending with '\n', as read.
  void skip(std::size_t bytes, std::size_t lines) { offset_ += bytes, number_ += lines; }
  /// How many lines are still to come; `nul_found` tells whether they hold
  /// a NUL byte (the same pass, for require_text's check of a large file).
  std::size_t count_remaining(bool& nul_found) const;
  /// True when lines end with '\n' (or '\r\n'), false for old Mac '\r' ends.
  bool newline_ends() const { return end_of_line_ == '\n'; }

 private:
  std::string_view text_;
  std::size_t offset_ = 0;
  std::size_t number_ = 0;
  char end_of_line_ = '\n';
};

/// Throws unless the bytes are text: no NUL byte (a binary file; the error
/// gives its offset and line), no UTF-16.
void require_text(std::string_view bytes, const std::filesystem::path& path);

/// `s` without leading and trailing spaces and tabs.
std::string_view trim(std::string_view s);

/// True for a line that is empty or only spaces and tabs.
bool is_blank(std::string_view line);

/// A header field as text: trimmed, surrounding double quotes removed, `""`
/// inside them read as `"`, bytes that are not UTF-8 read as Latin-1.
std::string header_text(std::string_view field);

/// How a data field reads.
enum class SampleText {
  number,    ///< a finite number
  missing,   ///< empty, NaN or NA: a NaN sample
  infinite,  ///< inf, or beyond the range of a double
  other,     ///< not a number
};

/// Parses a sample in place (no allocation): trimmed, optional quotes, a
/// leading '+', a decimal comma when `decimal_comma`. `value` is NaN unless a
/// number.
SampleText parse_sample(std::string_view field, bool decimal_comma, double& value);

/// The number that starts at `p`, when the text is a plain decimal:
/// [-]digits[.digits][(e|E)[+|-]digits], with ',' for '.' too when
/// `decimal_comma`, at least one digit before the exponent. Returns the character after it, or nullptr for
/// anything else (spaces, quotes, '+', nan, inf, a magnitude beyond a
/// double's), which parse_sample() then reads. Rounds as from_chars does.
const char* parse_plain_number(const char* p, const char* end, bool decimal_comma, double& value);

/// The powers of ten a double holds exactly.
inline constexpr double exact_powers_of_ten[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                                 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/// Parses one sample and throws the reader's error for anything but a finite
/// number or a missing value: "file:line: found 'abc' in column 3 ('acc');
/// expected a number". `column` is 1-based.
double sample_or_fail(std::string_view field, bool decimal_comma, const std::filesystem::path& path,
                      std::size_t line, std::size_t column, std::string_view column_name);

/// Seconds in one `unit` of time (s, sec, ms, us, µs, min, h, hr), or 0 when
/// `unit` is none of them. Case-insensitive.
double seconds_per_time_unit(std::string_view unit);

/// Splits at every `delimiter` (no quoting): "a,,b" gives "a", "", "b".
void split_at(std::string_view line, char delimiter, std::vector<std::string_view>& fields);

/// Drops every alias that is another channel's name or that two channels
/// share, so that a name leads to one channel only.
void drop_ambiguous_aliases(std::vector<Channel>& channels);

/// A field's text quoted for an error message, shortened when long.
std::string quoted_for_message(std::string_view text);

}  // namespace bcg::acquisition::detail
