#include "output_dir.hpp"

#include <unistd.h>

#include <random>
#include <system_error>

#include <CLI/CLI.hpp>

#include "bcg/error.hpp"
#include "interrupt.hpp"

namespace bcg::tools {
namespace fs = std::filesystem;

namespace {
// ".NAME.TAG-PID-RANDOM": hidden, beside the final folder, so the rename stays
// on one file system. (Built by appending: GCC 12 warns falsely on "." + s.)
std::string sibling_name(const fs::path& final_dir, const char* tag) {
  std::random_device device;
  std::string name(".");
  name += final_dir.filename().string();
  name += tag;
  name += std::to_string(::getpid());
  name += '-';
  name += std::to_string(device() % 1000000u);
  return name;
}
}  // namespace

StagedOutput::StagedOutput(fs::path final_dir, bool force) : final_(std::move(final_dir)), force_(force) {
  if (final_.empty()) fail_usage("--out", "an empty path", "a folder to write into");
  if (!final_.has_filename()) final_ = final_.parent_path();  // "out/" -> "out"
  std::error_code ec;
  if (fs::exists(final_, ec)) {
    if (!fs::is_directory(final_, ec))
      fail_usage("--out " + final_.string(), "an existing file", "a folder to write into");
    if (!force_)
      fail_usage("--out " + final_.string(), "a folder that already exists",
                 "a new folder, or --force to replace it once the new one is complete");
  }
  fs::path parent = final_.parent_path();
  if (parent.empty()) parent = ".";
  fs::create_directories(parent, ec);
  if (ec) fail_data(parent.string(), "a folder that cannot be created (" + ec.message() + ")",
                    "a writable place for the output");
  staging_ = parent / sibling_name(final_, ".partial-");
  remove_on_interrupt(staging_);
  fs::create_directory(staging_, ec);
  if (ec) {
    keep_on_interrupt(staging_);
    fail_data(staging_.string(), "a folder that cannot be created (" + ec.message() + ")",
              "a writable place for the output");
  }
}

StagedOutput::~StagedOutput() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
  keep_on_interrupt(staging_);
}

void StagedOutput::commit() {
  fs::path old;
  finish_uninterrupted(staging_, [&] {
    std::error_code ec;
    if (fs::exists(final_, ec)) {
      if (!force_)
        fail_usage("--out " + final_.string(), "a folder that appeared meanwhile", "a new folder");
      old = staging_.parent_path() / sibling_name(final_, ".old-");
      fs::rename(final_, old, ec);
      if (ec) fail_data(final_.string(), "a folder that cannot be replaced (" + ec.message() + ")",
                        "a folder this user may rename");
    }
    fs::rename(staging_, final_, ec);
    if (ec) {
      const std::string reason = ec.message();
      if (!old.empty()) fs::rename(old, final_, ec);  // put the old folder back
      fail_data(final_.string(), "a folder that cannot be written (" + reason + ")",
                "a writable place for the output");
    }
    committed_ = true;
  });
  std::error_code ec;
  if (!old.empty()) fs::remove_all(old, ec);
}

void add_output_folder_options(CLI::App& command, std::string& out, bool& force) {
  command.add_option("--out", out, "Output folder (must not exist, unless --force)")->required();
  command.add_flag("--force", force, "Replace an existing output folder once the new one is complete");
}

}  // namespace bcg::tools
