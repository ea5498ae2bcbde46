#include "transport.hpp"

#include <mpi.h>

namespace {

int start(int* rank, int* size, int* local_size) {
  int provided = 0;
  if (MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) return 1;
  MPI_Comm_rank(MPI_COMM_WORLD, rank);
  MPI_Comm_size(MPI_COMM_WORLD, size);
  MPI_Comm local;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &local);
  MPI_Comm_size(local, local_size);
  MPI_Comm_free(&local);
  return 0;
}

void stop() { MPI_Finalize(); }

void broadcast(void* bytes, std::uint64_t count) {
  MPI_Bcast(bytes, static_cast<int>(count), MPI_BYTE, 0, MPI_COMM_WORLD);
}

void send(const void* bytes, std::uint64_t count, int to, int tag) {
  MPI_Send(bytes, static_cast<int>(count), MPI_BYTE, to, tag, MPI_COMM_WORLD);
}

int poll(int tag) {
  int arrived = 0;
  MPI_Iprobe(MPI_ANY_SOURCE, tag, MPI_COMM_WORLD, &arrived, MPI_STATUS_IGNORE);
  return arrived;
}

std::uint64_t probe(int from, int tag, int* source) {
  MPI_Status status;
  MPI_Probe(from < 0 ? MPI_ANY_SOURCE : from, tag, MPI_COMM_WORLD, &status);
  int count = 0;
  MPI_Get_count(&status, MPI_BYTE, &count);
  *source = status.MPI_SOURCE;
  return static_cast<std::uint64_t>(count);
}

void receive(void* bytes, std::uint64_t count, int from, int tag) {
  MPI_Recv(bytes, static_cast<int>(count), MPI_BYTE, from, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
}

constexpr BcgMpiTransport transport{start, stop, broadcast, send, poll, probe, receive};

}  // namespace

extern "C" const BcgMpiTransport* bcg_mpi_transport() { return &transport; }
