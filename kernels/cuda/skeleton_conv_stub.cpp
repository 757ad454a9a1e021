// For CPU-only builds (no nvcc): the skeleton-convolution entry points of kernels/cuda/kernels.h
// (forward, backward_data, backward_weight, double_backward, gradient_penalty_seed; float and double),
// each a throw "[skeleton_conv] has no CUDA build" in place of kernels/cuda/skeleton_conv.cu. Checked by
// linking the CPU-only build; tests/cuda/test_cuda_skeleton_conv.cpp skips there.
#include "kernels/cuda/stub.h"

namespace sb::kern::gpu {

template <class T>
void skeleton_conv_forward(const SkelConvGeom&, const Segments&, const T*, const T*, const T*, T*, bool, T) {
  SB_GPU_STUB("skeleton_conv");
}

template <class T>
void skeleton_conv_backward_data(const SkelConvGeom&, const Segments&, const T*, const T*, T*) {
  SB_GPU_STUB("skeleton_conv");
}

template <class T>
void skeleton_conv_backward_weight(const SkelConvGeom&, const Segments&, const T*, const T*, T*, T*) {
  SB_GPU_STUB("skeleton_conv");
}

template <class T>
void skeleton_conv_double_backward(const SkelConvGeom&, const Segments&, const T*, const T*, const T*, const T*, T, T*,
                                   T*) {
  SB_GPU_STUB("skeleton_conv");
}

template <class T>
void gradient_penalty_seed(int64_t, const Segments&, const T*, const T*, T*, T*) {
  SB_GPU_STUB("skeleton_conv");
}

#define SB_INSTANTIATE_GPU_SKELETON_CONV_STUB(T)                                                                  \
  template void skeleton_conv_forward<T>(const SkelConvGeom&, const Segments&, const T*, const T*, const T*, T*, \
                                         bool, T);                                                               \
  template void skeleton_conv_backward_data<T>(const SkelConvGeom&, const Segments&, const T*, const T*, T*);    \
  template void skeleton_conv_backward_weight<T>(const SkelConvGeom&, const Segments&, const T*, const T*, T*,   \
                                                 T*);                                                            \
  template void skeleton_conv_double_backward<T>(const SkelConvGeom&, const Segments&, const T*, const T*,       \
                                                 const T*, const T*, T, T*, T*);                                 \
  template void gradient_penalty_seed<T>(int64_t, const Segments&, const T*, const T*, T*, T*);

SB_INSTANTIATE_GPU_SKELETON_CONV_STUB(float)
SB_INSTANTIATE_GPU_SKELETON_CONV_STUB(double)
#undef SB_INSTANTIATE_GPU_SKELETON_CONV_STUB

}  // namespace sb::kern::gpu
