// For CPU-only builds (no nvcc): the ragged-segment kernels of kernels/cuda/kernels.h (modulation,
// resampling, padding, segment sums; CUDA code in kernels/cuda/ragged.cu) defined as throws, so a CUDA
// tensor that reaches one says "[op] has no CUDA build". Checked by linking: every declaration has a
// definition for float and double.
#include "kernels/cuda/stub.h"

namespace sb::kern::gpu {

template <class T>
void modulate_forward(const ModulateDesc&, const Segments&, const T*, const T*, const T*, T*, T*, T*) {
  SB_GPU_STUB("modulate");
}
template <class T>
void modulate_backward(const ModulateDesc&, const Segments&, const T*, const T*, const T*, const T*, const T*, T*, T*,
                       T*) {
  SB_GPU_STUB("modulate_backward");
}
template <class T>
void resample_linear_forward(int64_t, const Segments&, const Segments&, const T*, T*) {
  SB_GPU_STUB("resample_linear");
}
template <class T>
void resample_linear_adjoint(int64_t, const Segments&, const Segments&, const T*, T*) {
  SB_GPU_STUB("resample_linear_adjoint");
}
template <class T>
void reflect_pad_forward(int64_t, const Segments&, int64_t, const T*, T*) {
  SB_GPU_STUB("reflect_pad");
}
template <class T>
void reflect_pad_adjoint(int64_t, const Segments&, int64_t, const T*, T*) {
  SB_GPU_STUB("reflect_pad_adjoint");
}
template <class T>
void segment_channel_sum(int64_t, const Segments&, bool, const T*, T*) {
  SB_GPU_STUB("segment_channel_sum");
}
template <class T>
void segment_channel_broadcast(int64_t, const Segments&, bool, const T*, T*) {
  SB_GPU_STUB("segment_channel_broadcast");
}

#define SB_RAGGED_INSTANTIATE(T)                                                                                 \
  template void modulate_forward<T>(const ModulateDesc&, const Segments&, const T*, const T*, const T*, T*, T*,  \
                                    T*);                                                                         \
  template void modulate_backward<T>(const ModulateDesc&, const Segments&, const T*, const T*, const T*,         \
                                     const T*, const T*, T*, T*, T*);                                            \
  template void resample_linear_forward<T>(int64_t, const Segments&, const Segments&, const T*, T*);             \
  template void resample_linear_adjoint<T>(int64_t, const Segments&, const Segments&, const T*, T*);             \
  template void reflect_pad_forward<T>(int64_t, const Segments&, int64_t, const T*, T*);                         \
  template void reflect_pad_adjoint<T>(int64_t, const Segments&, int64_t, const T*, T*);                         \
  template void segment_channel_sum<T>(int64_t, const Segments&, bool, const T*, T*);                            \
  template void segment_channel_broadcast<T>(int64_t, const Segments&, bool, const T*, T*);
SB_RAGGED_INSTANTIATE(float)
SB_RAGGED_INSTANTIATE(double)
#undef SB_RAGGED_INSTANTIATE

}  // namespace sb::kern::gpu
