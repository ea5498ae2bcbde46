// LabChart's "Export MATLAB" layout: one MAT file of C channels x B blocks,
// the blocks of each channel joined, its comments kept.
#include <matio.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "mat_internal.hpp"
#include "readers.hpp"

namespace bcg::acquisition::detail::matfile {
namespace {

// LabChart layout (one file, C channels x B blocks):
//   data              1 x M, every channel and block one after another
//   datastart/dataend C x B, 1-based indices into data; -1 (or start > end)
//                     where a channel has no data in a block
//   samplerate        C x B [Hz];  titles: C char rows, space-padded
//   unittext          char rows;   unittextmap C x B, 1-based row, -1 none
//   rangemin/max      C x B in the channel's unit
//   blocktimes        1 x B MATLAB datenums (days from year 0)
//   firstsampleoffset C x B;  tickrate 1 x B [ticks/s]
//   com               K x 5: channel (-1 all), block, position [ticks],
//                     type, 1-based row of comtext

// A C x B matrix of the LabChart layout, column-major as MATLAB stores it.
struct Grid {
  std::size_t rows = 0, cols = 0;
  std::vector<double> values;
  double at(std::size_t c, std::size_t b) const { return values[c + b * rows]; }
};

std::string format_iso_datenum(double datenum) {
  // MATLAB's datenum counts days from 0000-01-00; 719529 is 1970-01-01.
  const double ms_total = std::round((datenum - 719529.0) * 86400000.0);
  const auto ms = static_cast<long long>(ms_total);
  long long days = ms / 86400000LL;
  long long ms_of_day = ms % 86400000LL;
  if (ms_of_day < 0) {
    ms_of_day += 86400000LL;
    --days;
  }
  // Civil date from days since 1970-01-01 (H. Hinnant's days_from_civil inverse).
  const long long z = days + 719468;
  const long long era = (z >= 0 ? z : z - 146096) / 146097;
  const long long doe = z - era * 146097;
  const long long yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const long long doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const long long mp = (5 * doy + 2) / 153;
  const long long day = doy - (153 * mp + 2) / 5 + 1;
  const long long month = mp < 10 ? mp + 3 : mp - 9;
  const long long year = yoe + era * 400 + (month <= 2);
  char text[64];
  const long long h = ms_of_day / 3600000, m = ms_of_day / 60000 % 60, s = ms_of_day / 1000 % 60,
                  frac = ms_of_day % 1000;
  if (frac)
    std::snprintf(text, sizeof text, "%04lld-%02lld-%02lldT%02lld:%02lld:%02lld.%03lld", year, month, day, h, m, s, frac);
  else
    std::snprintf(text, sizeof text, "%04lld-%02lld-%02lldT%02lld:%02lld:%02lld", year, month, day, h, m, s);
  return text;
}

class LabChartReader {
 public:
  LabChartReader(const MatReader& mat, const ReadOptions& options) : mat_(mat), options_(options) {}

  Recording read() {
    Recording rec;
    rec.format = "labchart-mat";
    const auto& path = mat_.path();

    const auto data_info = mat_.info("data");
    if (!is_real_numeric(*data_info) || !vector_length(*data_info))
      fail_data(var_where(path, "data"), describe(*data_info),
                "a real numeric row vector holding every channel and block (LabChart layout)");
    const auto data = mat_.numbers("data");

    const Grid start = grid("datastart", true);
    const Grid end = grid("dataend", true);
    require_shape(end, "dataend", start);
    channels_ = start.rows;
    blocks_ = start.cols;
    const Grid rate = grid_like("samplerate", start, true);
    const auto titles = rows_of("titles", channels_);
    const auto units = unit_texts();
    const Grid unit_map = grid_like("unittextmap", start, false);
    const Grid range_min = grid_like("rangemin", start, false);
    const Grid range_max = grid_like("rangemax", start, false);
    const Grid first_offset = grid_like("firstsampleoffset", start, false);
    const auto block_times = block_vector("blocktimes");
    const auto tick_rate = block_vector("tickrate");

    // Block offsets from the start of block 1, by the wall clock.
    std::vector<double> block_offset_s(blocks_, 0.0);
    if (!block_times.empty()) {
      for (std::size_t b = 0; b < blocks_; ++b) {
        // Years 0 to 9999: anything else is damage, and would overflow the
        // millisecond count the start time is formatted from.
        constexpr double datenum_of_year_10000 = 3652426.0;
        if (!(block_times[b] >= 0.0 && block_times[b] < datenum_of_year_10000))
          fail_data(var_where(path, "blocktimes"), "block " + std::to_string(b + 1) + " at " + format_number(block_times[b]),
                    "MATLAB datenums of years 0 to 9999");
        block_offset_s[b] = (block_times[b] - block_times[0]) * 86400.0;
      }
      rec.metadata.start_time = format_iso_datenum(block_times[0]);
      for (std::size_t b = 1; b < blocks_; ++b)
        rec.metadata.other["block_" + std::to_string(b + 1) + ".start_s"] = format_number(block_offset_s[b]);
    }

    std::vector<std::size_t> kept_index(channels_, SIZE_MAX);  // file channel -> recording channel
    for (std::size_t c = 0; c < channels_; ++c) {
      Channel channel;
      std::string title = c < titles.size() ? titles[c] : std::string();
      if (title.empty())
        title = c < options_.channel_names.size() ? options_.channel_names[c] : "Channel " + std::to_string(c + 1);
      std::optional<std::size_t> unit_row;
      std::string without_data;
      std::size_t total = 0;
      for (std::size_t b = 0; b < blocks_; ++b)
        if (start.at(c, b) >= 1 && end.at(c, b) >= start.at(c, b) && end.at(c, b) <= double(data.size()))
          total += std::size_t(end.at(c, b) - start.at(c, b)) + 1;
      channel.samples.reserve(total);
      for (std::size_t b = 0; b < blocks_; ++b) {
        const std::string cell = "channel " + std::to_string(c + 1) + ", block " + std::to_string(b + 1);
        const double s = start.at(c, b), e = end.at(c, b);
        if (s == -1 || e == -1 || s > e) {
          without_data += (without_data.empty() ? "" : " ") + std::to_string(b + 1);
          continue;
        }
        if (s < 1 || e > double(data.size()) || s != std::floor(s) || e != std::floor(e))
          fail_data(var_where(path, "datastart"),
                    "datastart " + format_number(s) + ", dataend " + format_number(e) + " for " + cell,
                    "whole indices within data's 1.." + std::to_string(data.size()));
        const double fs = rate.at(c, b);
        if (!(fs > 0) || !std::isfinite(fs))
          fail_data(var_where(path, "samplerate"), format_number(fs) + " Hz for " + cell, "a positive rate");
        if (channel.rate_hz == 0) {
          channel.rate_hz = fs;
        } else if (std::abs(fs - channel.rate_hz) > 1e-9 * fs) {
          fail_data(var_where(path, "samplerate"), format_number(fs) + " Hz for " + cell + " after " +
                        format_number(channel.rate_hz) + " Hz in an earlier block",
                    "one rate per channel across blocks (blocks are joined)");
        }
        if (!unit_map.values.empty()) {
          const double u = unit_map.at(c, b);
          std::optional<std::size_t> row;
          if (u != -1) {
            if (u < 1 || u > double(units.size()) || u != std::floor(u))
              fail_data(var_where(path, "unittextmap"), format_number(u) + " for " + cell,
                        "-1 or a row of unittext, 1.." + std::to_string(units.size()));
            row = std::size_t(u) - 1;
          }
          if (channel.samples.empty()) {
            unit_row = row;
          } else if (row != unit_row && (row ? units[*row] : "") != (unit_row ? units[*unit_row] : "")) {
            fail_data(var_where(path, "unittextmap"),
                      "unit '" + (row ? units[*row] : "") + "' for " + cell + " after '" +
                          (unit_row ? units[*unit_row] : "") + "' in an earlier block",
                      "one unit per channel across blocks (blocks are joined)");
          }
        }
        if (!range_min.values.empty() && !range_max.values.empty()) {
          const double lo = range_min.at(c, b), hi = range_max.at(c, b);
          if (std::isfinite(lo) && std::isfinite(hi) && lo < hi) {
            if (channel.samples.empty()) {
              channel.range_min = lo;
              channel.range_max = hi;
            } else if (lo != *channel.range_min || hi != *channel.range_max) {
              rec.metadata.other[title + ".range_block_" + std::to_string(b + 1)] =
                  format_number(lo) + " " + format_number(hi);
            }
          }
        }
        if (!first_offset.values.empty() && first_offset.at(c, b) != 0)
          rec.metadata.other[title + ".first_sample_offset_block_" + std::to_string(b + 1)] =
              format_number(first_offset.at(c, b));
        const auto first = data.begin() + std::ptrdiff_t(s - 1), last = data.begin() + std::ptrdiff_t(e);
        check_finite(first, last, fs, path, "data", std::size_t(s) - 1, " into " + cell);
        if (!channel.samples.empty()) channel.block_starts.push_back(channel.samples.size());
        channel.samples.insert(channel.samples.end(), first, last);
      }
      if (channel.samples.empty()) {
        rec.metadata.other[title] = "no data in any block";
        continue;
      }
      if (unit_row) channel.unit = units[*unit_row];
      if (!without_data.empty()) rec.metadata.other[title + ".blocks_without_data"] = without_data;
      name_channel(channel, title);
      kept_index[c] = rec.channels.size();
      rec.channels.push_back(std::move(channel));
      note_nans(rec, rec.channels.back());
    }

    read_comments(rec, rate, block_offset_s, tick_rate, kept_index);
    return rec;
  }

 private:
  // A numeric matrix variable; `required` ones must be there.
  Grid grid(const std::string& name, bool required) const {
    Grid g;
    const auto info = mat_.info(name);
    if (!info) {
      if (required) fail_data(mat_.path().string(), "no variable '" + name + "'", "the LabChart export's '" + name + "'");
      return g;
    }
    const auto dims = dims_of(*info);
    if (!is_real_numeric(*info) || dims.size() != 2)
      fail_data(var_where(mat_.path(), name), describe(*info), "a real numeric channel x block matrix");
    g.rows = dims[0];
    g.cols = dims[1];
    g.values = mat_.numbers(name);
    return g;
  }

  void require_shape(const Grid& g, const std::string& name, const Grid& like) const {
    if (g.rows != like.rows || g.cols != like.cols)
      fail_data(var_where(mat_.path(), name), std::to_string(g.rows) + "x" + std::to_string(g.cols),
                std::to_string(like.rows) + "x" + std::to_string(like.cols) +
                    " (channels x blocks, like datastart)");
  }

  // A C x B matrix; a scalar stands for every channel and block.
  Grid grid_like(const std::string& name, const Grid& like, bool required) const {
    Grid g = grid(name, required);
    if (g.values.size() == 1 && like.values.size() != 1) {
      g.values.assign(like.values.size(), g.values[0]);
      g.rows = like.rows;
      g.cols = like.cols;
    }
    if (!g.values.empty() || required) require_shape(g, name, like);
    return g;
  }

  // One value per block (blocktimes, tickrate), or empty when absent.
  std::vector<double> block_vector(const std::string& name) const {
    const auto info = mat_.info(name);
    if (!info) return {};
    if (!is_real_numeric(*info)) fail_data(var_where(mat_.path(), name), describe(*info), "a real numeric vector, one value per block");
    auto values = mat_.numbers(name);
    if (values.size() != blocks_)
      fail_data(var_where(mat_.path(), name), std::to_string(values.size()) + " values",
                std::to_string(blocks_) + ", one per block (datastart's columns)");
    return values;
  }

  std::vector<std::string> rows_of(const std::string& name, std::size_t expected_rows) const {
    const auto info = mat_.info(name);
    if (!info) return {};
    auto rows = char_rows(*mat_.read(name), mat_.path(), name);
    if (rows.size() != expected_rows)
      fail_data(var_where(mat_.path(), name), std::to_string(rows.size()) + " rows",
                std::to_string(expected_rows) + ", one per channel (datastart's rows)");
    return rows;
  }

  std::vector<std::string> unit_texts() const {
    if (!mat_.info("unittext")) return {};
    return char_rows(*mat_.read("unittext"), mat_.path(), "unittext");
  }

  void read_comments(Recording& rec, const Grid& rate, const std::vector<double>& block_offset_s,
                     const std::vector<double>& tick_rate, const std::vector<std::size_t>& kept_index) const {
    const auto info = mat_.info("com");
    if (!info || element_count(*info).value_or(0) == 0) return;
    const auto& path = mat_.path();
    const Grid com = grid("com", true);
    if (com.cols != 5)
      fail_data(var_where(path, "com"), std::to_string(com.rows) + "x" + std::to_string(com.cols),
                "one row per comment with 5 columns: channel, block, position, type, text index");
    std::vector<std::string> texts;
    if (mat_.info("comtext")) texts = char_rows(*mat_.read("comtext"), path, "comtext");
    for (std::size_t k = 0; k < com.rows; ++k) {
      const std::string row = "comment row " + std::to_string(k + 1);
      const double channel = com.at(k, 0), block = com.at(k, 1), position = com.at(k, 2), text = com.at(k, 4);
      if (!(channel == -1 || (channel >= 1 && channel <= double(channels_) && channel == std::floor(channel))))
        fail_data(var_where(path, "com"), "channel " + format_number(channel) + " in " + row,
                  "-1 (all channels) or 1.." + std::to_string(channels_));
      if (!(block >= 1 && block <= double(blocks_) && block == std::floor(block)))
        fail_data(var_where(path, "com"), "block " + format_number(block) + " in " + row,
                  "1.." + std::to_string(blocks_));
      if (!(text >= 1 && text <= double(texts.size()) && text == std::floor(text)))
        fail_data(var_where(path, "com"), "text index " + format_number(text) + " in " + row,
                  "a row of comtext, 1.." + std::to_string(texts.size()));
      if (!std::isfinite(position) || position < 0)
        fail_data(var_where(path, "com"), "position " + format_number(position) + " in " + row,
                  "a tick count from the block's start");
      const auto b = std::size_t(block) - 1;
      // Positions count ticks; without tickrate, ticks are the block's fastest samples.
      double ticks_per_s = tick_rate.empty() ? 0.0 : tick_rate[b];
      if (tick_rate.empty())
        for (std::size_t c = 0; c < channels_; ++c) ticks_per_s = std::max(ticks_per_s, rate.at(c, b));
      if (!(ticks_per_s > 0) || !std::isfinite(ticks_per_s))
        fail_data(var_where(path, "tickrate"), format_number(ticks_per_s) + " ticks/s for block " + std::to_string(b + 1),
                  "a positive tick rate");
      Comment comment;
      comment.time_s = block_offset_s[b] + position / ticks_per_s;
      if (channel != -1) {
        const auto index = kept_index[std::size_t(channel) - 1];
        comment.channel = index != SIZE_MAX ? rec.channels[index].name : "Channel " + format_number(channel);
      }
      comment.text = texts[std::size_t(text) - 1];
      rec.metadata.comments.push_back(std::move(comment));
    }
  }

  const MatReader& mat_;
  const ReadOptions& options_;
  std::size_t channels_ = 0, blocks_ = 0;
};

}  // namespace

Recording read_labchart(const MatReader& mat, const ReadOptions& options) {
  return LabChartReader(mat, options).read();
}

}  // namespace bcg::acquisition::detail::matfile
