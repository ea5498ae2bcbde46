// The few MPI calls a distributed study makes, in a module of their own
// (bcg-mpi.so, built beside bcg) that bcg opens only when an MPI launcher
// started it or --mpi asks: linked into bcg, OpenMPI and the eight libraries
// it brings cost every command some 140 page faults (about 6 ms) at start-up.
#pragma once

#include <cstdint>

extern "C" {

struct BcgMpiTransport {
  /// MPI_Init_thread (funneled); this process's rank, the world's size and the
  /// ranks on this machine. 0 on success.
  int (*start)(int* rank, int* size, int* local_size);
  void (*stop)();  ///< MPI_Finalize
  /// Rank 0's `count` bytes at `bytes` on every rank.
  void (*broadcast)(void* bytes, std::uint64_t count);
  void (*send)(const void* bytes, std::uint64_t count, int to, int tag);
  /// Whether a message with `tag` from any rank is waiting.
  int (*poll)(int tag);
  /// Waits for a message with `tag` from `from` (-1: any rank); its size, and its sender in `source`.
  std::uint64_t (*probe)(int from, int tag, int* source);
  void (*receive)(void* bytes, std::uint64_t count, int from, int tag);
};

/// The module's one symbol.
const BcgMpiTransport* bcg_mpi_transport();
using BcgMpiTransportEntry = const BcgMpiTransport* (*)();

}  // extern "C"
