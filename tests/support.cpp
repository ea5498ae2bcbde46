#include "support.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <thread>

extern char** environ;

namespace bcg::test {
namespace fs = std::filesystem;

ScratchDir::ScratchDir() {
  std::random_device device;
  path_ = fs::temp_directory_path() /
          ("bcg-test-" + std::to_string(::getpid()) + "-" + std::to_string(device()));
  fs::create_directories(path_);
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  fs::permissions(path_, fs::perms::owner_all, fs::perm_options::add, ec);
  fs::remove_all(path_, ec);
}

std::optional<fs::path> real_data_dir() {
  const fs::path dir = fs::path(BCG_SOURCE_DIR) / ".." / "shared" / "data" / "real";
  if (fs::is_directory(dir)) return fs::canonical(dir);
  return std::nullopt;
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream all;
  all << in.rdbuf();
  return all.str();
}

RunResult run_bcg(const std::vector<std::string>& args) {
  std::vector<std::string> argv{BCG_EXECUTABLE};
  argv.insert(argv.end(), args.begin(), args.end());
  return run_program(argv);
}

RunResult run_program(const std::vector<std::string>& argv, const std::vector<std::string>& environment,
                      double timeout_s) {
  ScratchDir capture;
  const std::string out_path = (capture / "stdout").string();
  const std::string err_path = (capture / "stderr").string();
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<std::string> argv_storage = argv;
  std::vector<char*> argv_pointers;
  for (auto& a : argv_storage) argv_pointers.push_back(a.data());
  argv_pointers.push_back(nullptr);
  std::vector<std::string> environment_storage = environment;
  std::vector<char*> environment_pointers;
  for (auto& e : environment_storage) environment_pointers.push_back(e.data());
  environment_pointers.push_back(nullptr);
  pid_t pid = 0;
  RunResult result;
  bool timed_out = false;
  if (posix_spawnp(&pid, argv_storage.at(0).c_str(), &actions, nullptr, argv_pointers.data(),
                   environment.empty() ? environ : environment_pointers.data()) == 0) {
    int status = 0;
    if (timeout_s <= 0) {
      waitpid(pid, &status, 0);
    } else {
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
      while (waitpid(pid, &status, WNOHANG) == 0) {
        if (std::chrono::steady_clock::now() > deadline) {
          ::kill(pid, SIGKILL);
          waitpid(pid, &status, 0);
          timed_out = true;
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
    result.exit_code = timed_out ? -1 : WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  }
  posix_spawn_file_actions_destroy(&actions);
  result.out = read_text(out_path);
  result.err = read_text(err_path);
  if (timed_out) {
    std::ostringstream note;
    note << "\n" << argv.at(0) << " was killed after " << timeout_s << " s\n";
    result.err += note.str();
  }
  return result;
}

std::optional<std::string> on_path(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  for (std::string d; std::getline(dirs, d, ':');)
    if (!d.empty() && ::access((fs::path(d) / program).c_str(), X_OK) == 0) return (fs::path(d) / program).string();
  return std::nullopt;
}

RunResult run_shell(const std::string& command) {
  RunResult result;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return result;
  char buffer[4096];
  while (std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) result.out.append(buffer, n);
  result.exit_code = ::pclose(pipe);
  return result;
}

std::optional<std::string> chromium() {
  for (const char* candidate : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(candidate)) return std::string(candidate);
  return std::nullopt;
}

std::string chromium_flags(const fs::path& profile) {
  return " --headless --no-sandbox --disable-gpu --no-first-run --disable-background-networking"
         " --disable-component-update --disable-sync --user-data-dir=" + profile.string();
}

}  // namespace bcg::test
