// A study's runs over MPI ranks when the program was started by an MPI
// launcher (mpirun, srun), or over this process's threads alone.
//
//   Ranks ranks(/*required=*/false);         // MPI_Init when launched by mpirun/srun
//   if (ranks.rank() == 0) { ... prepare ... }
//   std::string setup = ranks.share(text);   // rank 0's text on every rank
//   ranks.run(pending, threads, evaluate, record);   // record() on rank 0 only
//
// Rank 0 hands out batches of run numbers as ranks ask for them and also
// runs its own share on its threads; a result depends only on its run
// number, so the split never changes the numbers.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "study.hpp"

namespace bcg::tools {

/// Whether this bcg was built with MPI (BCG_WITH_MPI).
bool mpi_built_in();

/// The number of processes an MPI launcher says it started (OMPI, PMI or
/// PMIx environment); 0 when not started by one.
int launcher_size();

class Ranks {
 public:
  /// Starts MPI when built in and either `required` or launched by an MPI
  /// launcher. Refuses (usage error) `required` or a multi-process launch
  /// when MPI is not built in, since every process would run the whole study.
  explicit Ranks(bool required);
  ~Ranks();
  Ranks(const Ranks&) = delete;
  Ranks& operator=(const Ranks&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  /// Processes of this job on this machine (1 without MPI).
  int local_size() const { return local_size_; }

  /// Rank 0's `text` on every rank.
  std::string share(const std::string& text) const;
  /// Rank 0 tells the others whether to go on (exit_code 0) or to stop
  /// quietly with exit_code (rank 0 reports the error). Returns on rank 0
  /// and on the others when 0; otherwise the others exit.
  void agree(int exit_code) const;

  using Evaluate = std::function<RunResult(std::size_t run)>;
  using Record = std::function<void(std::size_t run, const RunResult& result)>;
  /// Runs every run of `pending` (rank 0's list; the others pass any) on
  /// `threads` threads per rank; rank 0 calls record() as each finishes
  /// (from any of its threads, one call at a time).
  void run(const std::vector<std::size_t>& pending, unsigned threads, const Evaluate& evaluate,
           const Record& record) const;

 private:
  int rank_ = 0, size_ = 1, local_size_ = 1;
  bool started_ = false;
};

}  // namespace bcg::tools
