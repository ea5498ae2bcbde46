// The trial read of a MAT v7.3 (HDF5) file: once, in a child process whose
// address space is bounded, before this process reads it.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <fstream>
#include <new>
#include <string>
#include <vector>

#include "bcg/build.hpp"
#include "mat_internal.hpp"
#include "readers.hpp"

namespace bcg::acquisition::detail::matfile {
namespace {

// Debian's HDF5 (1.10) can crash on a damaged v7.3 file, beyond anything a
// caller can check first, and a damaged datatype makes it allocate (and
// clear) gigabytes for a file of kilobytes. So the file is read once in a
// child process whose address space is bounded by what the file could hold
// (every element inflated 1032-fold, three copies of doubles, plus 512 MiB):
// if the child dies, or its read is refused, the parent refuses the file with
// that reason and never repeats the read without the bound.

void bound_address_space(std::uint64_t file_bytes) {
  if (built_with_address_sanitizer) return;  // its shadow memory is reserved address space: no RLIMIT_AS
  std::uint64_t used_pages = 0;
  std::ifstream("/proc/self/statm") >> used_pages;
  const std::uint64_t page = std::uint64_t(::sysconf(_SC_PAGESIZE));
  const std::uint64_t inflated = std::min<std::uint64_t>(file_bytes, std::uint64_t(1) << 40) * max_inflation * 3 * 8;
  const std::uint64_t bound = used_pages * page + (std::uint64_t(512) << 20) + inflated;
  rlimit limit{};
  if (::getrlimit(RLIMIT_AS, &limit) != 0) return;
  if (limit.rlim_cur == RLIM_INFINITY || limit.rlim_cur > bound) {
    limit.rlim_cur = bound;
    (void)::setrlimit(RLIMIT_AS, &limit);
  }
}

// The child's refusal, sent whole: kind, then where, found and expected, each ended by '\0'.
std::string encode(const bcg::Error& e) {
  std::string bytes(1, e.kind() == ErrorKind::usage ? 'u' : 'd');
  for (const std::string* part : {&e.where(), &e.found(), &e.expected()}) bytes += *part + '\0';
  return bytes;
}

[[noreturn]] void rethrow_encoded(const std::string& bytes, const fs::path& path) {
  std::vector<std::string> parts;
  for (std::size_t from = 1; from < bytes.size();) {
    const std::size_t end = bytes.find('\0', from);
    if (end == std::string::npos) break;
    parts.push_back(bytes.substr(from, end - from));
    from = end + 1;
  }
  if (bytes.empty() || parts.size() != 3)
    fail_data(path.string(), "a MAT v7.3 (HDF5) file whose trial read failed without a reason", "an undamaged v7.3 file");
  throw bcg::Error(bytes[0] == 'u' ? ErrorKind::usage : ErrorKind::bad_data, parts[0], parts[1], parts[2]);
}

void write_all(int fd, const std::string& bytes) {
  for (std::size_t done = 0; done < bytes.size();) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    done += std::size_t(n);
  }
}

}  // namespace

void ensure_hdf5_survives(const fs::path& path, const ReadOptions& options, std::uint64_t file_bytes) {
  int channel[2];
  if (::pipe(channel) != 0) return;  // no pipe to spare: read it directly
  const pid_t child = fork();
  if (child < 0) {
    ::close(channel[0]);
    ::close(channel[1]);
    return;
  }
  if (child == 0) {
    ::close(channel[0]);
    // A crash here is the answer, not a bug to report: die by the signal
    // itself, past any handler a sanitizer or debugger installed.
    for (const int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) std::signal(sig, SIG_DFL);
    bound_address_space(file_bytes);
    int status = 0;
    try {
      (void)read_mat_here(path, options);
    } catch (const bcg::Error& e) {
      write_all(channel[1], encode(e));
      status = 3;
    } catch (const std::bad_alloc&) {
      write_all(channel[1], encode(bcg::Error(ErrorKind::bad_data, path.string(),
                                              "a MAT v7.3 (HDF5) file that needs more memory than a file of " +
                                                  std::to_string(file_bytes) + " bytes can hold",
                                              "an undamaged v7.3 file")));
      status = 3;
    } catch (...) {
      status = 4;
    }
    ::close(channel[1]);
    _exit(status);
  }
  ::close(channel[1]);
  std::string reason;
  char buffer[4096];
  for (;;) {
    const ssize_t n = ::read(channel[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    reason.append(buffer, std::size_t(n));
  }
  ::close(channel[0]);
  int status = 0;
  while (waitpid(child, &status, 0) < 0)
    if (errno != EINTR) return;
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
  if (WIFEXITED(status) && WEXITSTATUS(status) == 3) rethrow_encoded(reason, path);
  const std::string how = WIFSIGNALED(status) ? "signal " + std::to_string(WTERMSIG(status))
                                              : "exit code " + std::to_string(WEXITSTATUS(status));
  fail_data(path.string(), "a MAT v7.3 (HDF5) file the HDF5 library fails on (" + how + ")",
            "an undamaged v7.3 file (is it cut short or corrupted?)");
}

}  // namespace bcg::acquisition::detail::matfile
