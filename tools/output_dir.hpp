// An output folder that appears whole or not at all.
//
//   StagedOutput out("results", /*force=*/false);  // refuses if results/ exists
//   write(out.path() / "template.csv");            // into a temporary sibling
//   out.commit();                                  // rename to results/
//
// Destroyed without commit(), it removes the temporary folder.
#pragma once

#include <filesystem>
#include <string>

namespace CLI {
class App;
}

namespace bcg::tools {

/// --out DIR (required) and --force, as every command that writes a folder has them.
void add_output_folder_options(CLI::App& command, std::string& out, bool& force);

class StagedOutput {
 public:
  StagedOutput(std::filesystem::path final_dir, bool force);
  StagedOutput(const StagedOutput&) = delete;
  StagedOutput& operator=(const StagedOutput&) = delete;
  ~StagedOutput();

  /// The temporary folder to write into.
  const std::filesystem::path& path() const { return staging_; }
  /// Moves the finished folder to its final name (replacing the old one with --force).
  void commit();

 private:
  std::filesystem::path final_;
  std::filesystem::path staging_;
  bool force_ = false;
  bool committed_ = false;
};

}  // namespace bcg::tools
