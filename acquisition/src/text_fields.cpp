// Lines, fields and samples of text recordings, parsed in place.
#include "text_fields.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <cstring>
#include <limits>
#include <set>

#include "readers.hpp"

namespace bcg::acquisition::detail {

TextLines::TextLines(std::string_view text) : text_(text) {
  if (text_.substr(0, 3) == "\xEF\xBB\xBF") offset_ = 3;
  // A file with no '\n' but '\r' comes from an old Mac; '\r\n' ends are
  // handled by dropping the '\r' before each '\n'.
  if (text_.find('\n') == std::string_view::npos && text_.find('\r') != std::string_view::npos)
    end_of_line_ = '\r';
}

bool TextLines::next(std::string_view& line) {
  if (offset_ >= text_.size()) return false;
  const char* begin = text_.data() + offset_;
  const auto rest = text_.size() - offset_;
  const void* found = std::memchr(begin, end_of_line_, rest);
  const std::size_t length = found ? std::size_t(static_cast<const char*>(found) - begin) : rest;
  line = std::string_view(begin, length);
  if (end_of_line_ == '\n' && !line.empty() && line.back() == '\r') line.remove_suffix(1);
  offset_ += length + (found ? 1 : 0);
  ++number_;
  return true;
}

std::size_t TextLines::count_remaining(bool& nul_found) const {
  const std::string_view rest = this->rest();
  const auto* p = reinterpret_cast<const unsigned char*>(rest.data());
  const std::size_t n = rest.size();
  const auto end_of_line = static_cast<unsigned char>(end_of_line_);
  // Counted in byte lanes that cannot overflow within a block, which the
  // compiler turns into vector compares.
  constexpr std::size_t lanes = 64, block = 255 * lanes;
  std::size_t count = 0, i = 0;
  unsigned char nul = 0;
  for (; i + block <= n; i += block) {
    std::uint8_t lane_counts[lanes] = {};
    std::uint8_t lane_nul[lanes] = {};
    for (std::size_t j = 0; j < block; j += lanes)
      for (std::size_t k = 0; k < lanes; ++k) {
        lane_counts[k] += p[i + j + k] == end_of_line;
        lane_nul[k] |= p[i + j + k] == 0;
      }
    for (std::size_t k = 0; k < lanes; ++k) count += lane_counts[k], nul |= lane_nul[k];
  }
  for (; i < n; ++i) count += p[i] == end_of_line, nul |= p[i] == 0;
  nul_found = nul != 0;
  return count + (n > 0 && p[n - 1] != end_of_line);
}

TextLines TextLines::split_after(std::size_t bytes) {
  TextLines rest = *this;
  rest.number_ = 0;
  const std::size_t middle = offset_ + std::min(bytes, text_.size() - offset_);
  const void* found = middle < text_.size() ? std::memchr(text_.data() + middle, end_of_line_, text_.size() - middle)
                                            : nullptr;
  if (!found) {
    rest.offset_ = text_.size();
    return rest;
  }
  const auto cut = std::size_t(static_cast<const char*>(found) - text_.data()) + 1;
  rest.offset_ = cut;
  text_ = text_.substr(0, cut);
  return rest;
}

void require_text(std::string_view bytes, const std::filesystem::path& path) {
  if (bytes.substr(0, 2) == "\xFF\xFE" || bytes.substr(0, 2) == "\xFE\xFF")
    fail_data(where(path, 1), "UTF-16 text (a byte-order mark FF FE or FE FF)",
              "UTF-8 or ASCII text: save the file as UTF-8");
  const void* nul = std::memchr(bytes.data(), '\0', bytes.size());
  if (!nul) return;
  const auto offset = std::size_t(static_cast<const char*>(nul) - bytes.data());
  const auto line = std::size_t(std::count(bytes.begin(), bytes.begin() + std::ptrdiff_t(offset), '\n')) + 1;
  fail_data(where(path, line), "a NUL byte at offset " + std::to_string(offset) + ": binary data",
            "a text file (CSV/TSV or LabChart text export)");
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool is_blank(std::string_view line) { return trim(line).empty(); }

namespace {

bool is_utf8(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    const std::size_t extra = c < 0x80 ? 0 : (c >> 5) == 0x6 ? 1 : (c >> 4) == 0xE ? 2 : (c >> 3) == 0x1E ? 3 : 9;
    if (extra == 9 || i + extra >= s.size()) return false;
    for (std::size_t k = 1; k <= extra; ++k)
      if ((static_cast<unsigned char>(s[i + k]) >> 6) != 0x2) return false;
    i += extra + 1;
  }
  return true;
}

// Windows exports (LabChart's among them) write names in Latin-1/cp1252.
std::string latin1_to_utf8(std::string_view s) {
  std::string out;
  out.reserve(s.size() + 8);
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x80) {
      out += ch;
    } else {
      out += char(0xC0 | (c >> 6));
      out += char(0x80 | (c & 0x3F));
    }
  }
  return out;
}

}  // namespace

std::string header_text(std::string_view field) {
  std::string_view s = trim(field);
  std::string out;
  if (s.size() >= 2 && s.front() == '"' && s.back() == '"') {
    s = s.substr(1, s.size() - 2);
    for (std::size_t i = 0; i < s.size(); ++i) {
      out += s[i];
      if (s[i] == '"' && i + 1 < s.size() && s[i + 1] == '"') ++i;
    }
    out = std::string(trim(out));
  } else {
    out = std::string(s);
  }
  return is_utf8(out) ? out : latin1_to_utf8(out);
}

namespace {
// The longest number with a decimal comma that is read (copied with a point for from_chars).
constexpr std::size_t longest_comma_number = 64;
}  // namespace

SampleText parse_sample(std::string_view field, bool decimal_comma, double& value) {
  value = std::numeric_limits<double>::quiet_NaN();
  std::string_view s = trim(field);
  if (!s.empty() && s.front() == '"') {
    if (s.size() < 2 || s.back() != '"') return SampleText::other;
    s = trim(s.substr(1, s.size() - 2));
  }
  if (s.empty()) return SampleText::missing;
  char buffer[longest_comma_number];
  if (decimal_comma && s.find(',') != std::string_view::npos) {
    if (s.size() > sizeof buffer) return SampleText::other;
    std::replace_copy(s.begin(), s.end(), buffer, ',', '.');
    s = std::string_view(buffer, s.size());
  }
  const char* begin = s.data();
  const char* end = s.data() + s.size();
  if (*begin == '+') {
    ++begin;  // from_chars takes no '+', strtod and spreadsheets do
    if (begin == end || *begin == '+' || *begin == '-') return SampleText::other;
  }
  double parsed = 0.0;
  const auto [stop, ec] = std::from_chars(begin, end, parsed);
  if (stop == end && ec == std::errc()) {
    if (std::isnan(parsed)) return SampleText::missing;
    if (std::isinf(parsed)) return SampleText::infinite;
    value = parsed;
    return SampleText::number;
  }
  if (stop == end && ec == std::errc::result_out_of_range) {
    // Overflow is an infinite sample; underflow is a (sub)normal or zero.
    const std::string copy(begin, end);
    const double v = std::strtod(copy.c_str(), nullptr);
    if (!std::isfinite(v)) return SampleText::infinite;
    value = v;
    return SampleText::number;
  }
  // R's write.csv marks a missing value NA.
  if (s == "NA" || s == "N/A") return SampleText::missing;
  return SampleText::other;
}

namespace {

bool is_digit(char c) { return static_cast<unsigned char>(c - '0') < 10; }

// The number the first `count` (1 to 8) digit bytes of `chunk` make (read
// little-endian, the first digit lowest): shifted to be the last digits of
// eight, zeros before them, then combined into pairs, and the pairs into the
// whole in two multiplies.
std::uint64_t leading_digits_value(std::uint64_t chunk, int count) {
  std::uint64_t d = (chunk - 0x3030303030303030) << (8 * (8 - count));
  d = d * 10 + (d >> 8);  // pairs
  d = (((d & 0x000000FF000000FF) * (100 + (1000000ULL << 32))) +
       (((d >> 16) & 0x000000FF000000FF) * (1 + (10000ULL << 32)))) >> 32;
  return d & 0xFFFFFFFF;
}

constexpr std::uint64_t integer_powers_of_ten[] = {1, 10, 100, 1000, 10000, 100000, 1000000, 10000000, 100000000};

}  // namespace

const char* parse_plain_number(const char* p, const char* end, bool decimal_comma, double& value) {
  const char* const start = p;
  const bool negative = p < end && *p == '-';
  p += negative;
  std::uint64_t mantissa = 0;  // the digits, point ignored; exact while there are at most 19
  // Appends the digits from p on to the mantissa and returns how many there were.
  const auto take_digits = [&] {
    const char* const first = p;
    if constexpr (std::endian::native == std::endian::little) {
      // Eight bytes at a time: a byte is flagged when it is below '0' or above
      // '9'. A carry or borrow only moves up, so flags hold up to the first one.
      while (end - p >= 8) {
        std::uint64_t chunk;
        std::memcpy(&chunk, p, 8);
        const std::uint64_t flagged =
            ((chunk + 0x4646464646464646) | (chunk - 0x3030303030303030)) & 0x8080808080808080;
        const int count = flagged ? std::countr_zero(flagged) / 8 : 8;
        if (count == 0) return p - first;
        mantissa = mantissa * integer_powers_of_ten[count] + leading_digits_value(chunk, count);
        p += count;
        if (count < 8) return p - first;
      }
    }
    for (; p < end && is_digit(*p); ++p) mantissa = mantissa * 10 + std::uint64_t(*p - '0');
    return p - first;
  };
  auto digits = take_digits();
  long exponent = 0;
  if (p < end && (*p == '.' || (decimal_comma && *p == ','))) {
    ++p;
    const auto fraction_digits = take_digits();
    exponent = -long(fraction_digits);
    digits += fraction_digits;
  }
  if (digits == 0) return nullptr;
  if (p < end && (*p == 'e' || *p == 'E')) {
    ++p;
    const bool negative_exponent = p < end && *p == '-';
    p += p < end && (*p == '-' || *p == '+');
    const char* const first = p;
    long written = 0;
    for (; p < end && is_digit(*p); ++p)
      if (written < 100000) written = written * 10 + (*p - '0');  // beyond that from_chars decides
    if (p == first) return nullptr;
    exponent += negative_exponent ? -written : written;
  }
  // parse_sample refuses a longer number with a decimal comma.
  if (decimal_comma && std::size_t(p - start) > longest_comma_number && std::memchr(start, ',', std::size_t(p - start)))
    return nullptr;
  // Clinger's fast path: both factors exact, so the one rounding of the
  // product or quotient is the correctly rounded value.
  if (digits <= 19 && mantissa <= (std::uint64_t(1) << 53) && exponent >= -22 && exponent <= 22) {
    const double magnitude = exponent < 0 ? double(mantissa) / exact_powers_of_ten[-exponent]
                                          : double(mantissa) * exact_powers_of_ten[exponent];
    value = negative ? -magnitude : magnitude;
    return p;
  }
  if (decimal_comma && std::memchr(start, ',', std::size_t(p - start))) return nullptr;
  double parsed = 0.0;
  const auto [stop, ec] = std::from_chars(start, p, parsed);
  if (ec != std::errc() || stop != p) return nullptr;
  value = parsed;
  return p;
}

void split_at(std::string_view line, char delimiter, std::vector<std::string_view>& fields) {
  fields.clear();
  const char* p = line.data();
  const char* const end = p + line.size();
  for (;;) {
    const void* hit = std::memchr(p, delimiter, std::size_t(end - p));
    if (!hit) break;
    const char* stop = static_cast<const char*>(hit);
    fields.emplace_back(p, std::size_t(stop - p));
    p = stop + 1;
  }
  fields.emplace_back(p, std::size_t(end - p));
}

void drop_ambiguous_aliases(std::vector<Channel>& channels) {
  std::multiset<std::string> aliases;
  std::set<std::string> names;
  for (const auto& c : channels) {
    names.insert(c.name);
    aliases.insert(c.aliases.begin(), c.aliases.end());
  }
  for (auto& c : channels)
    std::erase_if(c.aliases, [&](const std::string& a) { return names.count(a) || aliases.count(a) > 1; });
}

std::string quoted_for_message(std::string_view text) {
  constexpr std::size_t longest = 40;
  std::string out(1, '\'');
  out.append(text.substr(0, text.size() <= longest ? longest : longest - 3));
  out.append(text.size() <= longest ? "'" : "...'");
  return out;
}

double sample_or_fail(std::string_view field, bool decimal_comma, const std::filesystem::path& path,
                      std::size_t line, std::size_t column, std::string_view column_name) {
  double value = 0.0;
  const SampleText kind = parse_sample(field, decimal_comma, value);
  if (kind == SampleText::number || kind == SampleText::missing) return value;
  std::string found = quoted_for_message(trim(field)) + " in column " + std::to_string(column);
  if (!column_name.empty()) found += " ('" + std::string(column_name) + "')";
  if (kind == SampleText::infinite)
    fail_data(where(path, line), found + ", an infinite sample",
              "a finite number (an empty field or NaN marks a missing sample)");
  fail_data(where(path, line), found,
            std::string("a number") + (decimal_comma ? ", with a decimal comma or point" : "") +
                " (an empty field or NaN marks a missing sample)");
}

double seconds_per_time_unit(std::string_view unit) {
  std::string u(trim(unit));
  std::transform(u.begin(), u.end(), u.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (u == "s" || u == "sec" || u == "secs" || u == "second" || u == "seconds") return 1.0;
  if (u == "ms" || u == "msec" || u == "millisecond" || u == "milliseconds") return 1e-3;
  if (u == "us" || u == "\xC2\xB5s" || u == "\xB5s" || u == "usec" || u == "microsecond" ||
      u == "microseconds")
    return 1e-6;
  if (u == "min" || u == "mins" || u == "minute" || u == "minutes") return 60.0;
  if (u == "h" || u == "hr" || u == "hrs" || u == "hour" || u == "hours") return 3600.0;
  return 0.0;
}

}  // namespace bcg::acquisition::detail
