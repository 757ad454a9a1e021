// For CPU-only builds (no nvcc): the random-number and optimizer kernels of kernels/cuda/kernels.h
// (CUDA code in kernels/cuda/random_adam.cu) defined as throws, so a CUDA tensor that reaches one says
// "[op] has no CUDA build". Checked by linking: every declaration has a definition for float and double.
#include "kernels/cuda/stub.h"

namespace sb::kern::gpu {

template <class T>
void random_uniform(T*, int64_t, uint64_t, uint64_t, const int64_t*) {
  SB_GPU_STUB("random_uniform");
}
template <class T>
void random_normal(T*, int64_t, uint64_t, uint64_t, const int64_t*) {
  SB_GPU_STUB("random_normal");
}
template <class T>
void adam_update(int64_t, T*, const T*, T*, T*, const int64_t*, const AdamHyper&) {
  SB_GPU_STUB("adam_update");
}
void increment_step(int64_t*) { SB_GPU_STUB("increment_step"); }

template void random_uniform<float>(float*, int64_t, uint64_t, uint64_t, const int64_t*);
template void random_uniform<double>(double*, int64_t, uint64_t, uint64_t, const int64_t*);
template void random_normal<float>(float*, int64_t, uint64_t, uint64_t, const int64_t*);
template void random_normal<double>(double*, int64_t, uint64_t, uint64_t, const int64_t*);
template void adam_update<float>(int64_t, float*, const float*, float*, float*, const int64_t*, const AdamHyper&);
template void adam_update<double>(int64_t, double*, const double*, double*, double*, const int64_t*,
                                  const AdamHyper&);

}  // namespace sb::kern::gpu
