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
// thread on one of its side streams. The side streams and the events are made on first use and kept.
constexpr int kSides = 3;
struct ThreadStreams {
  cudaStream_t current = cudaStreamPerThread;
  cudaStream_t side[kSides] = {};
  cudaEvent_t forked = nullptr, joined[kSides] = {};
  bool open = false;
  unsigned entered = 0;  // bit b - 1: side branch b was entered in the open fork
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
  SB_CHECK(!t.open, "[stream_fork] a fork is already open on this thread");
  if (!t.forked) {
    check(cudaEventCreateWithFlags(&t.forked, cudaEventDisableTiming), "cudaEventCreateWithFlags");
    for (int i = 0; i < kSides; ++i) {
      check(cudaStreamCreateWithFlags(&t.side[i], cudaStreamNonBlocking), "cudaStreamCreateWithFlags");
      check(cudaEventCreateWithFlags(&t.joined[i], cudaEventDisableTiming), "cudaEventCreateWithFlags");
    }
  }
  check(cudaEventRecord(t.forked, cudaStreamPerThread), "cudaEventRecord");
  t.open = true;
  t.entered = 0;
}
void fork_side(int branch) {
  ThreadStreams& t = streams();
  SB_CHECK(t.open, "[stream_fork] fork_side without an open fork");
  // (StreamFork::side keeps the branches in increasing order; here only what would corrupt the join.)
  SB_CHECK(branch >= 1 && branch <= kSides && !(t.entered & (1u << (branch - 1))),
           "[stream_fork] side branch {}: not 1..{} or entered twice", branch, kSides);
  cudaStream_t s = t.side[branch - 1];
  check(cudaStreamWaitEvent(s, t.forked, 0), "cudaStreamWaitEvent");
  t.current = s;
  t.entered |= 1u << (branch - 1);
}
void fork_join() {
  ThreadStreams& t = streams();
  if (!t.open) return;
  t.open = false;
  t.current = cudaStreamPerThread;
  // Every side branch entered since fork_begin joins (only those: under capture a stream that never
  // waited on the fork point is not part of the graph).
  for (int i = 0; i < kSides; ++i)
    if (t.entered & (1u << i)) {
      check(cudaEventRecord(t.joined[i], t.side[i]), "cudaEventRecord");
      check(cudaStreamWaitEvent(cudaStreamPerThread, t.joined[i], 0), "cudaStreamWaitEvent");
    }
  t.entered = 0;
}

[[noreturn]] void no_cuda_build(const char* op) { SB_FAIL("[{}] has no CUDA kernel yet", op); }

}  // namespace sb::cuda

namespace sb::kern::gpu {
cudaStream_t launch_stream() { return ::sb::cuda::streams().current; }

}  // namespace sb::kern::gpu
