// CUDA runtime glue: device memory, copies and synchronisation for the engine's CUDA device tag.
// Kernel families live beside it (one .cu per family, each next to the name of its CPU reference).
#include <cuda_runtime.h>

#include "base/check.h"
#include "kernels/cuda/common.cuh"
#include "kernels/cuda/graph.h"
#include "kernels/cuda_backend.h"

namespace sb::cuda {

static void check(cudaError_t e, const char* what) {
  if (e != cudaSuccess) SB_FAIL("[cuda] {} failed: {}", what, cudaGetErrorString(e));
}

namespace {
// This thread's streams: launches go to `current`, the per-thread default stream unless a fork put the
// thread on its side stream. The side stream and the two events are made on first use and kept.
struct ThreadStreams {
  cudaStream_t current = cudaStreamPerThread;
  cudaStream_t side = nullptr;
  cudaEvent_t forked = nullptr, joined = nullptr;
};
ThreadStreams& streams() {
  static thread_local ThreadStreams t;
  return t;
}
}  // namespace

bool compiled() { return true; }
bool available() {
  static const bool ok = [] {
    int n = 0;
    return cudaGetDeviceCount(&n) == cudaSuccess && n > 0;
  }();
  return ok;
}
std::string device_name() {
  if (!available()) return "";
  int d = 0;
  cudaDeviceProp p;
  if (cudaGetDevice(&d) != cudaSuccess || cudaGetDeviceProperties(&p, d) != cudaSuccess) return "cuda";
  return std::string(p.name) + " (cuda:" + std::to_string(d) + ")";
}
int device_count() {
  int n = 0;
  if (cudaGetDeviceCount(&n) != cudaSuccess) return 0;
  return n;
}
void memory_info(size_t* free_bytes, size_t* total_bytes) {
  size_t f = 0, t = 0;
  check(cudaMemGetInfo(&f, &t), "cudaMemGetInfo");
  if (free_bytes) *free_bytes = f;
  if (total_bytes) *total_bytes = t;
}
void* device_malloc(size_t bytes) {
  void* p = nullptr;
  check(cudaMalloc(&p, bytes), "cudaMalloc");
  return p;
}
void device_free(void* p) {
  if (p) cudaFree(p);
}
void copy(void* dst, const void* src, size_t bytes, CopyKind kind) {
  if (bytes == 0) return;
  if (kind != CopyKind::DeviceToDevice && graph_capturing())
    SB_FAIL("[cuda_graph] a host<->device copy inside a captured step (its host side would be stale at replay)");
  const cudaStream_t st = streams().current;
  if (kind == CopyKind::DeviceToHost) {
    // The caller reads dst next: wait for the work queued on this thread's stream (the side stream's, inside
    // a fork's side branch) and the copy.
    check(cudaMemcpyAsync(dst, src, bytes, cudaMemcpyDeviceToHost, st), "cudaMemcpyAsync");
    check(cudaStreamSynchronize(st), "cudaStreamSynchronize");
    return;
  }
  // Host-to-device from pageable memory is staged before cudaMemcpyAsync returns (so the caller may free
  // src at once) without the stream synchronisation a plain cudaMemcpy does first; device-to-device is
  // ordered on the stream. Either way the host keeps queueing work while the GPU runs.
  const cudaMemcpyKind k = kind == CopyKind::HostToDevice ? cudaMemcpyHostToDevice : cudaMemcpyDeviceToDevice;
  check(cudaMemcpyAsync(dst, src, bytes, k, st), "cudaMemcpyAsync");
}
void synchronize() { check(cudaDeviceSynchronize(), "cudaDeviceSynchronize"); }
std::shared_ptr<void> upload(const void* host, size_t bytes) {
  void* d = device_malloc(bytes);
  copy(d, host, bytes, CopyKind::HostToDevice);
  return std::shared_ptr<void>(d, [](void* q) { device_free(q); });
}
void fork_begin() {
  ThreadStreams& t = streams();
  SB_CHECK(t.current == cudaStreamPerThread, "[stream_fork] a fork is already open on this thread");
  if (!t.side) {
    check(cudaStreamCreateWithFlags(&t.side, cudaStreamNonBlocking), "cudaStreamCreateWithFlags");
    check(cudaEventCreateWithFlags(&t.forked, cudaEventDisableTiming), "cudaEventCreateWithFlags");
    check(cudaEventCreateWithFlags(&t.joined, cudaEventDisableTiming), "cudaEventCreateWithFlags");
  }
  check(cudaEventRecord(t.forked, cudaStreamPerThread), "cudaEventRecord");
}
void fork_side() {
  ThreadStreams& t = streams();
  SB_CHECK(t.side && t.current == cudaStreamPerThread, "[stream_fork] fork_side without an open fork");
  check(cudaStreamWaitEvent(t.side, t.forked, 0), "cudaStreamWaitEvent");
  t.current = t.side;
}
void fork_join() {
  ThreadStreams& t = streams();
  if (t.current != t.side || !t.side) return;  // the side branch was never entered: nothing to wait for
  check(cudaEventRecord(t.joined, t.side), "cudaEventRecord");
  check(cudaStreamWaitEvent(cudaStreamPerThread, t.joined, 0), "cudaStreamWaitEvent");
  t.current = cudaStreamPerThread;
}

[[noreturn]] void no_cuda_build(const char* op) { SB_FAIL("[{}] has no CUDA kernel yet", op); }

}  // namespace sb::cuda

namespace sb::kern::gpu {
cudaStream_t launch_stream() { return ::sb::cuda::streams().current; }

}  // namespace sb::kern::gpu
