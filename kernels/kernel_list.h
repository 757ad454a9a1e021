// How a kernel family lists its kernels once. Each family header kernels/<family>.h defines
//   #define SB_<FAMILY>_KERNELS(X, T) X(T, TYPES, return type, name, "op", (parameters spelled with T)) ...
// one entry per kernel, and that single list produces
//   - the declarations of the CPU kernels (namespace sb::kern) and of their CUDA twins (sb::kern::gpu),
//     side by side in the family header: SB_DECLARE_CPU_KERNELS / SB_DECLARE_GPU_KERNELS;
//   - the explicit instantiations at the end of kernels/cpu/<family>.cpp (SB_INSTANTIATE_CPU_KERNELS) and
//     of kernels/cuda/<family>.cu (SB_INSTANTIATE_GPU_KERNELS);
//   - in CPU-only builds, kernels/cuda/no_cuda.cpp's definitions of every twin as a throw
//     "[op] has no CUDA build" (SB_DEFINE_NO_CUDA_KERNELS), so a CUDA tensor fails loudly, not at link time.
// The host-side CUDA entry points that belong to no family (memory and copies in kernels/cuda_backend.h,
// graphs in kernels/cuda/graph.h, the profile in kernels/cuda/profile.h) are listed the same way, at the
// end of this file: one list per header declares them and gives no_cuda.cpp their CPU-only stand-ins.
// TYPES says where a kernel exists and for which element types T:
//   FLOATS     CPU and CUDA, float and double
//   ALL        CPU and CUDA, float, double and int64_t
//   GPU_ALL    CUDA only (the CPU does the same in the engine), float, double and int64_t
//   GPU_INT64  CUDA only, int64_t (device-side counters)
// Every parameter list names T, so an instantiation deduces T from it.
//
// Conventions of the gpu:: twins (their signatures equal the CPU kernels', so the engine picks one by the
// tensors' device and passes the same arguments, see SB_KERNEL in engine/op_support.h; the CPU kernel is
// each one's reference):
// - Tensor data pointers (x, y, w, gy, idx, offset, step, ...) are device pointers.
// - Small descriptive arrays passed as pointers (shape, strides of binary/where/copy_strided) are HOST
//   arrays: the kernels copy them into their launch parameters.
// - Segments: `len`, `start` (host) size the launch; the kernels read `d_len`, `d_start` (device).
//   SkelConvGeom likewise: host lists for checks and sizing, d_* lists inside the kernels.
// - All work goes to the default stream in order; nothing synchronises except functions returning a
//   host value (count_nonfinite). Errors of a launch are checked right after it (SB_CUDA_LAUNCH).
// - Deterministic: no floating-point atomics; every sum has a fixed order, so a run repeats its bits.
// Parity with the CPU kernels: the table of tests/parity/parity_table.cpp, one entry per kernel (tag
// [cuda] against the GPU; its host/device formulas also run on the host without a card).
// The list machinery itself is checked by the CPU-only link of the suite (every twin and entry point
// defined) and by tests/kernels/test_no_cuda.cpp (every entry of every list, generated from the lists).
#pragma once

// Where an entry exists (CPU side; every entry has a CUDA twin).
#define SB_KERNEL_ON_CPU_FLOATS(...) __VA_ARGS__
#define SB_KERNEL_ON_CPU_ALL(...) __VA_ARGS__
#define SB_KERNEL_ON_CPU_GPU_ALL(...)
#define SB_KERNEL_ON_CPU_GPU_INT64(...)
// Which element types an entry is built for.
#define SB_KERNEL_TYPE_FLOATS_float(...) __VA_ARGS__
#define SB_KERNEL_TYPE_FLOATS_double(...) __VA_ARGS__
#define SB_KERNEL_TYPE_FLOATS_int64_t(...)
#define SB_KERNEL_TYPE_ALL_float(...) __VA_ARGS__
#define SB_KERNEL_TYPE_ALL_double(...) __VA_ARGS__
#define SB_KERNEL_TYPE_ALL_int64_t(...) __VA_ARGS__
#define SB_KERNEL_TYPE_GPU_ALL_float(...) __VA_ARGS__
#define SB_KERNEL_TYPE_GPU_ALL_double(...) __VA_ARGS__
#define SB_KERNEL_TYPE_GPU_ALL_int64_t(...) __VA_ARGS__
#define SB_KERNEL_TYPE_GPU_INT64_float(...)
#define SB_KERNEL_TYPE_GPU_INT64_double(...)
#define SB_KERNEL_TYPE_GPU_INT64_int64_t(...) __VA_ARGS__

// One entry, for the drivers below.
#define SB_KERNEL_DECLARE_CPU(T, types, ret, name, op, params) \
  SB_KERNEL_ON_CPU_##types(template <class T> ret name params;)
#define SB_KERNEL_DECLARE_GPU(T, types, ret, name, op, params) \
  template <class T>                                           \
  ret name params;
#define SB_KERNEL_INSTANTIATE_CPU(T, types, ret, name, op, params) \
  SB_KERNEL_ON_CPU_##types(SB_KERNEL_TYPE_##types##_##T(template ret name params;))
#define SB_KERNEL_INSTANTIATE_GPU(T, types, ret, name, op, params) \
  SB_KERNEL_TYPE_##types##_##T(template ret name params;)
#define SB_KERNEL_DEFINE_NO_CUDA(T, types, ret, name, op, params) \
  template <class T>                                              \
  ret name params {                                               \
    ::sb::cuda::no_cuda_build(op);                                \
  }

// The drivers: LIST is a family's SB_<FAMILY>_KERNELS.
#define SB_DECLARE_CPU_KERNELS(LIST) LIST(SB_KERNEL_DECLARE_CPU, T)
#define SB_DECLARE_GPU_KERNELS(LIST) LIST(SB_KERNEL_DECLARE_GPU, T)
#define SB_INSTANTIATE_CPU_KERNELS(LIST) \
  LIST(SB_KERNEL_INSTANTIATE_CPU, float) \
  LIST(SB_KERNEL_INSTANTIATE_CPU, double) LIST(SB_KERNEL_INSTANTIATE_CPU, int64_t)
#define SB_INSTANTIATE_GPU_KERNELS(LIST) \
  LIST(SB_KERNEL_INSTANTIATE_GPU, float) \
  LIST(SB_KERNEL_INSTANTIATE_GPU, double) LIST(SB_KERNEL_INSTANTIATE_GPU, int64_t)
// In namespace sb::kern::gpu of a CPU-only build (needs kernels/cuda_backend.h).
#define SB_DEFINE_NO_CUDA_KERNELS(LIST) LIST(SB_KERNEL_DEFINE_NO_CUDA, T) SB_INSTANTIATE_GPU_KERNELS(LIST)

// ---- host-side CUDA entry points ------------------------------------------------------------------
// A header lists its entry points as
//   #define SB_<GROUP>_ENTRIES(X) X(HOW, return type, name, "op", (parameters), fallback) ...
// SB_DECLARE_CUDA_ENTRIES(LIST) declares them (the .cu files define them); in a CPU-only build
// SB_DEFINE_NO_CUDA_ENTRIES(LIST) (kernels/cuda/no_cuda.cpp) defines each as HOW says:
//   THROWS   throws "[op] has no CUDA build" (fallback empty)
//   RETURNS  returns the fallback (empty for void): the answers of a build without a device, such as
//            available() = false, or the no-ops of cleanup calls (device_free, graph_destroy)
#define SB_CUDA_ENTRY_DECLARE(how, ret, name, op, params, ...) ret name params;
#define SB_CUDA_ENTRY_STUB_THROWS(ret, name, op, params, ...) \
  ret name params { ::sb::cuda::no_cuda_build(op); }
#define SB_CUDA_ENTRY_STUB_RETURNS(ret, name, op, params, ...) \
  ret name params { return __VA_ARGS__; }
#define SB_CUDA_ENTRY_DEFINE_NO_CUDA(how, ret, name, op, params, ...) \
  SB_CUDA_ENTRY_STUB_##how(ret, name, op, params, __VA_ARGS__)
#define SB_DECLARE_CUDA_ENTRIES(LIST) LIST(SB_CUDA_ENTRY_DECLARE)
// In the list's namespace, in a CPU-only build (needs kernels/cuda_backend.h).
#define SB_DEFINE_NO_CUDA_ENTRIES(LIST) LIST(SB_CUDA_ENTRY_DEFINE_NO_CUDA)
