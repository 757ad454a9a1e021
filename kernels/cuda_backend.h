// The CUDA backend's host-side entry points that do not belong to one kernel family: device memory,
// copies, synchronisation. Implemented in kernels/cuda/runtime.cu, or by kernels/cuda/runtime_stub.cpp
// (which throws "[op] has no CUDA build") when skelblend is built without nvcc.
#pragma once
#include <cstddef>
#include <memory>
#include <string>

namespace sb::cuda {

enum class CopyKind { HostToDevice, DeviceToHost, DeviceToDevice };

bool compiled();            // this build has the CUDA backend
bool available();           // ... and a usable device is present
std::string device_name();  // "NVIDIA H100 80GB HBM3 (cuda:0)", or "" without a device
int device_count();
// Free and total memory of the current device in bytes (cudaMemGetInfo: what this process may still
// allocate there, the CUDA context already counted). The stub throws "[cuda] ... has no CUDA build".
void memory_info(size_t* free_bytes, size_t* total_bytes);
void* device_malloc(size_t bytes);
void device_free(void* p);
void copy(void* dst, const void* src, size_t bytes, CopyKind kind);
void synchronize();
// A device copy of `bytes` host bytes, freed when the last owner lets go (tables kept beside host data).
std::shared_ptr<void> upload(const void* host, size_t bytes);
// Throws "[op] has no CUDA build" (stub) or "[op] has no CUDA kernel yet" (CUDA build).
[[noreturn]] void no_cuda_build(const char* op);

}  // namespace sb::cuda
