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
#include <mpi.h>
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
constexpr int results_tag = 1;  // worker -> rank 0: finished runs, and how many more it wants
constexpr int work_tag = 2;     // rank 0 -> worker: run numbers (none: stop)

// Results as bytes: wanted, count, then per run its number, ok, features, reason.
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
    put<std::uint64_t>(r.reason.size());
    bytes.insert(bytes.end(), r.reason.begin(), r.reason.end());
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
    const auto length = get<std::uint64_t>();
    if (at_ + length > bytes_.size()) fail_data("MPI", "a message cut short", "a whole batch of results");
    r.reason.assign(bytes_.data() + at_, length);
    at_ += length;
    return r;
  }

 private:
  const std::vector<char>& bytes_;
  std::size_t at_ = 0;
};

std::vector<char> receive_bytes(int source, int tag, int& from) {
  MPI_Status status;
  MPI_Probe(source, tag, MPI_COMM_WORLD, &status);
  int count = 0;
  MPI_Get_count(&status, MPI_BYTE, &count);
  std::vector<char> bytes(static_cast<std::size_t>(count));
  MPI_Recv(bytes.data(), count, MPI_BYTE, status.MPI_SOURCE, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  from = status.MPI_SOURCE;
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
    int arrived = 0;
    MPI_Iprobe(MPI_ANY_SOURCE, results_tag, MPI_COMM_WORLD, &arrived, MPI_STATUS_IGNORE);
    if (!arrived) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      continue;
    }
    int from = 0;
    const std::vector<char> bytes = receive_bytes(MPI_ANY_SOURCE, results_tag, from);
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
    MPI_Send(batch.data(), static_cast<int>(batch.size() * sizeof(std::uint64_t)), MPI_BYTE, from, work_tag,
             MPI_COMM_WORLD);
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
    MPI_Send(out.bytes.data(), static_cast<int>(out.bytes.size()), MPI_BYTE, 0, results_tag, MPI_COMM_WORLD);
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
  int provided = 0;
  if (MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
    fail_data("MPI", "MPI_Init failing", "an MPI launch (mpirun or srun) that works");
  started_ = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  MPI_Comm local;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &local);
  MPI_Comm_size(local, &local_size_);
  MPI_Comm_free(&local);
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
  if (started_) MPI_Finalize();
#endif
}

std::string Ranks::share(const std::string& text) const {
#ifdef BCG_WITH_MPI
  if (size_ > 1) {
    std::uint64_t length = text.size();
    MPI_Bcast(&length, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
    std::string out = rank_ == 0 ? text : std::string(length, '\0');
    MPI_Bcast(out.data(), static_cast<int>(length), MPI_CHAR, 0, MPI_COMM_WORLD);
    return out;
  }
#endif
  return text;
}

void Ranks::agree(int exit_code) const {
#ifdef BCG_WITH_MPI
  if (size_ > 1) {
    MPI_Bcast(&exit_code, 1, MPI_INT, 0, MPI_COMM_WORLD);
    if (rank_ != 0 && exit_code != 0) {
      MPI_Finalize();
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
