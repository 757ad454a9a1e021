// Linked in CPU-only builds in place of kernels/cuda/*.cu: every CUDA entry point throws
// "[op] has no CUDA build" so a CUDA tensor fails loudly, never silently.
#include "kernels/cuda_backend.h"

#include "base/check.h"

namespace sb::cuda {

bool compiled() { return false; }
bool available() { return false; }
std::string device_name() { return ""; }
int device_count() { return 0; }
void memory_info(size_t*, size_t*) {
  SB_FAIL("[cuda] memory_info: this skelblend has no CUDA build (configure with nvcc present)");
}
void* device_malloc(size_t) { SB_FAIL("[cuda] this skelblend has no CUDA build (configure with nvcc present)"); }
void device_free(void*) {}
void copy(void*, const void*, size_t, CopyKind) { SB_FAIL("[copy] has no CUDA build"); }
void synchronize() {}
std::shared_ptr<void> upload(const void* host, size_t bytes) {
  void* d = device_malloc(bytes);
  copy(d, host, bytes, CopyKind::HostToDevice);
  return std::shared_ptr<void>(d, [](void* q) { device_free(q); });
}
[[noreturn]] void no_cuda_build(const char* op) { SB_FAIL("[{}] has no CUDA build", op); }

}  // namespace sb::cuda
