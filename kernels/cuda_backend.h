// The CUDA backend's host-side entry points that do not belong to one kernel family: device memory,
// copies, synchronisation. Listed once (SB_CUDA_RUNTIME_ENTRIES, the list form of kernels/kernel_list.h):
// implemented in kernels/cuda/runtime.cu, or, when skelblend is built without nvcc, defined from the
// list by kernels/cuda/no_cuda.cpp (the queries answer "no device", the rest throws
// "[op] has no CUDA build"). Checked by tests/kernels/test_no_cuda.cpp.
#pragma once
#include <cstddef>
#include <memory>
#include <string>

#include "kernels/kernel_list.h"

namespace sb::cuda {

enum class CopyKind { HostToDevice, DeviceToHost, DeviceToDevice };

// compiled: this build has the CUDA backend; available: ... and a usable device is present.
// device_name: "NVIDIA H100 80GB HBM3 (cuda:0)", or "" without a device.
// memory_info: free and total memory of the current device in bytes (cudaMemGetInfo: what this process
//   may still allocate there, the CUDA context already counted).
// upload: a device copy of `bytes` host bytes, freed when the last owner lets go (tables kept beside
//   host data).
// fork_begin / fork_side / fork_join: up to four branches of work on one device (engine/stream_fork.h
//   holds the rules). fork_begin marks the point every branch starts from on this thread's stream;
//   fork_side(b), b = 1..3 in increasing order, moves this thread's launches and copies to side stream b,
//   which waits for that point; fork_join makes the main stream wait for everything queued on the sides
//   and moves the thread back. Inside a graph capture the side streams join the capture, so the graph
//   holds the branches side by side.
#define SB_CUDA_RUNTIME_ENTRIES(X)                                                           \
  X(RETURNS, bool, compiled, "compiled", (), false)                                          \
  X(RETURNS, bool, available, "available", (), false)                                        \
  X(RETURNS, std::string, device_name, "device_name", (), std::string())                     \
  X(RETURNS, int, device_count, "device_count", (), 0)                                       \
  X(THROWS, void, memory_info, "memory_info", (size_t * free_bytes, size_t * total_bytes), ) \
  X(THROWS, void*, device_malloc, "device_malloc", (size_t bytes), )                         \
  X(RETURNS, void, device_free, "device_free", (void* p), )                                  \
  X(THROWS, void, copy, "copy", (void* dst, const void* src, size_t bytes, CopyKind kind), ) \
  X(RETURNS, void, synchronize, "synchronize", (), )                                         \
  X(THROWS, std::shared_ptr<void>, upload, "upload", (const void* host, size_t bytes), )     \
  X(THROWS, void, fork_begin, "stream_fork", (), )                                           \
  X(THROWS, void, fork_side, "stream_fork", (int branch), )                                  \
  X(THROWS, void, fork_join, "stream_fork", (), )

SB_DECLARE_CUDA_ENTRIES(SB_CUDA_RUNTIME_ENTRIES)

// The throw of every CPU-only stand-in: "[op] has no CUDA build" (CPU-only build, kernels/cuda/no_cuda.cpp)
// or "[op] has no CUDA kernel yet" (CUDA build, kernels/cuda/runtime.cu).
[[noreturn]] void no_cuda_build(const char* op);

}  // namespace sb::cuda
