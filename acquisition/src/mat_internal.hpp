// What the MAT readers (mat.cpp, mat_layout_checks.cpp, mat_labchart.cpp,
// mat_plain.cpp, mat_trial_read.cpp) share: the file as libmatio's variables,
// described and read as numbers or text. Internal.
#pragma once

#include <matio.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "readers.hpp"

namespace bcg::acquisition::detail::matfile {

namespace fs = std::filesystem;

// ---- libmatio's handles (mat.cpp) ---------------------------------------------

// Only made once libmatio is loaded (they call it to close and free).
struct CloseMat {
  void operator()(mat_t* mat) const;
};
struct FreeVar {
  void operator()(matvar_t* var) const;
};
using MatFile = std::unique_ptr<mat_t, CloseMat>;
using MatVar = std::unique_ptr<matvar_t, FreeVar>;

// ---- describing variables (mat.cpp) -------------------------------------------

std::vector<std::size_t> dims_of(const matvar_t& var);
/// "double 1x1000", "complex single 3x4", "char 2x12".
std::string describe(const matvar_t& var);
/// Element count, or nullopt when the product overflows.
std::optional<std::size_t> element_count(const matvar_t& var);
bool is_numeric_class(matio_classes c);
bool is_real_numeric(const matvar_t& var);
/// Length of a vector (every dimension but one is 1), else nullopt.
std::optional<std::size_t> vector_length(const matvar_t& var);
/// "FILE: variable 'NAME'".
std::string var_where(const fs::path& path, const std::string& name);
/// With 17 significant digits (%.17g): as exact as the double.
std::string format_number(double v);

// ---- where the variables lie (mat_layout_checks.cpp) ----------------------------

// The v5 layout (MathWorks, "MAT-File Format"): a 128-byte header, then one
// tagged element per variable: uint32 type (14 miMATRIX, 15 miCOMPRESSED),
// uint32 byte count. Walking the tags tells a truncated file from a damaged
// one before libmatio reads anything, and gives each variable its byte budget.
struct Element {
  std::uint64_t offset = 0;
  std::uint64_t bytes = 0;
  bool compressed = false;
};

enum class MatVersion { v4, v5, v73, unknown };

struct Layout {
  MatVersion version = MatVersion::unknown;
  std::uint64_t file_bytes = 0;
  std::vector<Element> elements;  // v5 only
};

// deflate cannot expand more than about 1032:1 (zlib technical details).
constexpr std::uint64_t max_inflation = 1032;

/// The file's version and, for v5, where each variable lies; refuses a file
/// that is cut short or whose headers claim more than it holds, before
/// libmatio allocates from them.
Layout inspect_layout(const fs::path& path);

/// Refuses a variable (or a cell inside it) claiming more elements than its
/// bytes in the file could hold.
void check_declared_size(const matvar_t& var, std::uint64_t budget_bytes, bool compressed,
                         const fs::path& path, const std::string& name);

// ---- reading values (mat.cpp) ---------------------------------------------------

/// A char matrix's rows as UTF-8, trimmed.
std::vector<std::string> char_rows(const matvar_t& var, const fs::path& path, const std::string& name);
std::string join(const std::vector<std::string>& parts, const std::string& sep);
/// A char matrix or a cell array of them as text; nullopt for anything else.
std::optional<std::vector<std::string>> text_entries(const matvar_t& var, const fs::path& path,
                                                     const std::string& name);

// ---- the file as a list of variables (mat.cpp) ----------------------------------

class MatReader {
 public:
  /// Checks the layout, opens the file and reads every variable's header.
  explicit MatReader(const fs::path& path);

  MatVersion version() const { return layout_.version; }
  const std::vector<MatVar>& infos() const { return infos_; }
  const fs::path& path() const { return path_; }
  mat_t* file() const { return file_.get(); }

  /// The header of the variable `name`, or nullptr.
  const matvar_t* info(const std::string& name) const;
  /// The variable with its data; a damaged one is refused with libmatio's reason.
  MatVar read(const std::string& name) const;
  /// A real numeric or logical variable's values in column-major order.
  std::vector<double> numbers(const std::string& name) const;

 private:
  fs::path path_;
  Layout layout_;
  MatFile file_;
  std::vector<MatVar> infos_;
};

std::string version_text(MatVersion v);

/// Throws for an infinite sample (NaN is a gap, kept). `first_index` is where
/// `first` lies in the variable; `context` names the channel and block.
void check_finite(std::vector<double>::const_iterator first, std::vector<double>::const_iterator last,
                  double rate_hz, const fs::path& path, const std::string& name, std::size_t first_index = 0,
                  const std::string& context = "");
/// Records a channel's NaN count in the metadata, when it has any.
void note_nans(Recording& rec, const Channel& channel);

// ---- the two layouts, and reading them -----------------------------------------

/// LabChart's "Export MATLAB" layout (mat_labchart.cpp).
Recording read_labchart(const MatReader& mat, const ReadOptions& options);
/// Any other MAT file: its longest vectors are the channels (mat_plain.cpp).
Recording read_plain(const MatReader& mat, const ReadOptions& options);
/// The file read in this process (mat.cpp).
Recording read_mat_here(const fs::path& path, const ReadOptions& options);
/// For a v7.3 file: a trial read in a child process of bounded address space,
/// throwing the child's refusal or the way it died (mat_trial_read.cpp).
void ensure_hdf5_survives(const fs::path& path, const ReadOptions& options, std::uint64_t file_bytes);

}  // namespace bcg::acquisition::detail::matfile
