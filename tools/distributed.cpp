#include "distributed.hpp"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <mutex>
#include <thread>

#ifdef BCG_WITH_MPI
#include <dlfcn.h>
#include <unistd.h>

#include <filesystem>

#include "mpi/transport.hpp"
#endif

#include "bcg/error.hpp"
#include "parallel.hpp"

namespace bcg::tools {
namespace {

int environment_int(const char* name) {
  const char* text = std::getenv(name);
  return text && *text ? std::atoi(text) : 0;
}

// Runs the whole list on this process's threads.
void run_locally(const std::vector<std::size_t>& pending, unsigned threads, const Ranks::Evaluate& evaluate,
                 const Ranks::Record& record) {
  std::mutex one_at_a_time;
  parallel_for(pending.size(), threads, [&](std::size_t k) {
    const RunResult result = evaluate(pending[k]);
    std::lock_guard lock(one_at_a_time);
    record(pending[k], result);
  });
}

#ifdef BCG_WITH_MPI
// bcg-mpi.so, beside this executable, opened on first use (mpi/transport.hpp says why).
const BcgMpiTransport& mpi() {
  static const BcgMpiTransport* transport = [] {
    std::error_code ec;
    const std::filesystem::path module = std::filesystem::read_symlink("/proc/self/exe", ec).parent_path() / "bcg-mpi.so";
    void* handle = ec ? nullptr : ::dlopen(module.c_str(), RTLD_NOW | RTLD_LOCAL);
    const char* why = handle ? nullptr : ::dlerror();
    auto* entry = handle ? reinterpret_cast<BcgMpiTransportEntry>(::dlsym(handle, "bcg_mpi_transport")) : nullptr;
    if (!entry)
      fail_data(module.string(), std::string("a module that cannot be loaded (") + (why ? why : "no bcg_mpi_transport") + ")",
                "the MPI module built with this bcg, in the same folder");
    return entry();
  }();
  return *transport;
}

constexpr int results_tag = 1;  // worker -> rank 0: finished runs, and how many more it wants
constexpr int work_tag = 2;     // rank 0 -> worker: run numbers (none: stop)

// Results as bytes: wanted, count, then per run its number, ok, features, reason, payload.
class Packer {
 public:
  template <class T>
  void put(const T& v) {
    const auto* p = reinterpret_cast<const char*>(&v);
    bytes.insert(bytes.end(), p, p + sizeof v);
  }
  void put_result(std::size_t run, const RunResult& r) {
    put<std::uint64_t>(run);
    put<std::uint8_t>(r.ok ? 1 : 0);
    put<std::uint64_t>(r.features.size());
    for (double f : r.features) put(f);
    put_text(r.reason);
    put_text(r.payload);
  }
  void put_text(const std::string& text) {
    put<std::uint64_t>(text.size());
    bytes.insert(bytes.end(), text.begin(), text.end());
  }
  std::vector<char> bytes;
};

class Unpacker {
 public:
  explicit Unpacker(const std::vector<char>& bytes) : bytes_(bytes) {}
  template <class T>
  T get() {
    T v{};
    if (at_ + sizeof v > bytes_.size()) fail_data("MPI", "a message cut short", "a whole batch of results");
    std::memcpy(&v, bytes_.data() + at_, sizeof v);
    at_ += sizeof v;
    return v;
  }
  RunResult get_result(std::size_t& run) {
    RunResult r;
    run = get<std::uint64_t>();
    r.ok = get<std::uint8_t>() != 0;
    r.features.resize(get<std::uint64_t>());
    for (auto& f : r.features) f = get<double>();
    r.reason = get_text();
    r.payload = get_text();
    return r;
  }
  std::string get_text() {
    const auto length = get<std::uint64_t>();
    if (length > bytes_.size() - at_) fail_data("MPI", "a message cut short", "a whole batch of results");
    std::string text(bytes_.data() + at_, length);
    at_ += length;
    return text;
  }

 private:
  const std::vector<char>& bytes_;
  std::size_t at_ = 0;
};

constexpr int any_rank = -1;

std::vector<char> receive_bytes(int source, int tag, int& from) {
  const std::uint64_t count = mpi().probe(source, tag, &from);
  std::vector<char> bytes(count);
  mpi().receive(bytes.data(), count, from, tag);
  return bytes;
}

void coordinate(int size, const std::vector<std::size_t>& pending, unsigned threads, const Ranks::Evaluate& evaluate,
                const Ranks::Record& record) {
  std::atomic<std::size_t> next{0};
  std::mutex record_mutex;
  std::exception_ptr error;
  std::atomic<bool> stopping{false};
  auto keep = [&](std::size_t run, const RunResult& r) {
    std::lock_guard lock(record_mutex);
    if (error) return;
    try {
      record(run, r);
    } catch (...) {
      error = std::current_exception();
      stopping = true;
    }
  };
  // Rank 0's own threads take one run at a time from the same list the batches come from.
  std::thread local([&] {
    try {
      parallel_for(threads, threads, [&](std::size_t) {
        for (std::size_t k; !stopping && (k = next++) < pending.size();) keep(pending[k], evaluate(pending[k]));
      });
    } catch (...) {
      std::lock_guard lock(record_mutex);
      if (!error) error = std::current_exception();
      stopping = true;
    }
  });
  // Only this (the main) thread calls MPI (MPI_THREAD_FUNNELED); it polls
  // gently so as not to take a core from the local threads.
  int active = size - 1;
  while (active > 0) {
    if (!mpi().poll(results_tag)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      continue;
    }
    int from = 0;
    const std::vector<char> bytes = receive_bytes(any_rank, results_tag, from);
    Unpacker in(bytes);
    const auto wanted = in.get<std::uint64_t>();
    const auto count = in.get<std::uint64_t>();
    for (std::uint64_t n = 0; n < count; ++n) {
      std::size_t run = 0;
      const RunResult r = in.get_result(run);
      keep(run, r);
    }
    std::vector<std::uint64_t> batch;
    while (!stopping && batch.size() < wanted) {
      const std::size_t k = next++;
      if (k >= pending.size()) break;
      batch.push_back(pending[k]);
    }
    mpi().send(batch.data(), batch.size() * sizeof(std::uint64_t), from, work_tag);
    if (batch.empty()) --active;
  }
  local.join();
  if (error) std::rethrow_exception(error);
}

void work(unsigned threads, const Ranks::Evaluate& evaluate) {
  // A few runs per thread per batch: few messages, yet little idle time at the end.
  const std::uint64_t wanted = 4 * std::max(1u, threads);
  Packer out;
  out.put(wanted);
  out.put<std::uint64_t>(0);
  for (;;) {
    mpi().send(out.bytes.data(), out.bytes.size(), 0, results_tag);
    int from = 0;
    const std::vector<char> bytes = receive_bytes(0, work_tag, from);
    // An empty batch is the stop message (and memcpy may not take its null data).
    if (bytes.size() < sizeof(std::uint64_t)) return;
    std::vector<std::uint64_t> batch(bytes.size() / sizeof(std::uint64_t));
    std::memcpy(batch.data(), bytes.data(), batch.size() * sizeof(std::uint64_t));
    std::vector<RunResult> results(batch.size());
    parallel_for(batch.size(), threads, [&](std::size_t k) { results[k] = evaluate(batch[k]); });
    out = Packer();
    out.put(wanted);
    out.put<std::uint64_t>(batch.size());
    for (std::size_t k = 0; k < batch.size(); ++k) out.put_result(batch[k], results[k]);
  }
}
#endif

}  // namespace

bool mpi_built_in() {
#ifdef BCG_WITH_MPI
  return true;
#else
  return false;
#endif
}

int launcher_size() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"})
    if (const int n = environment_int(name); n > 0) return n;
  if (std::getenv("PMIX_RANK")) return std::max(1, environment_int("SLURM_NTASKS"));
  return 0;
}

Ranks::Ranks(bool required) {
  const int launched = launcher_size();
#ifdef BCG_WITH_MPI
  if (!required && launched == 0) return;
  if (mpi().start(&rank_, &size_, &local_size_) != 0)
    fail_data("MPI", "MPI_Init failing", "an MPI launch (mpirun or srun) that works");
  started_ = true;
#else
  if (required)
    fail_usage("--mpi", "a bcg built without MPI", "a build with OpenMPI (Debian libopenmpi-dev) installed, or no --mpi");
  if (launched > 1)
    fail_usage("mpirun", std::to_string(launched) + " processes started by an MPI launcher, but a bcg built without MPI "
               "(each would run the whole study)", "a build with OpenMPI (Debian libopenmpi-dev) installed, or one process");
#endif
}

Ranks::~Ranks() {
#ifdef BCG_WITH_MPI
  if (started_) mpi().stop();
#endif
}

std::string Ranks::share(const std::string& text) const {
#ifdef BCG_WITH_MPI
  if (size_ > 1) {
    std::uint64_t length = text.size();
    mpi().broadcast(&length, sizeof length);
    std::string out = rank_ == 0 ? text : std::string(length, '\0');
    mpi().broadcast(out.data(), length);
    return out;
  }
#endif
  return text;
}

void Ranks::agree(int exit_code) const {
#ifdef BCG_WITH_MPI
  if (size_ > 1) {
    mpi().broadcast(&exit_code, sizeof exit_code);
    if (rank_ != 0 && exit_code != 0) {
      mpi().stop();
      std::exit(exit_code);  // rank 0 prints the one message
    }
  }
#endif
  (void)exit_code;
}

void Ranks::run(const std::vector<std::size_t>& pending, unsigned threads, const Evaluate& evaluate,
                const Record& record) const {
#ifdef BCG_WITH_MPI
  if (size_ > 1) {
    if (rank_ == 0) coordinate(size_, pending, threads, evaluate, record);
    else work(threads, evaluate);
    return;
  }
#endif
  run_locally(pending, threads, evaluate, record);
}

}  // namespace bcg::tools
