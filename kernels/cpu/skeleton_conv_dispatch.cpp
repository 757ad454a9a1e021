// The public CPU skeleton-convolution kernels (kernels/skeleton_conv.h): each calls the variant of
// kernels/cpu/skeleton_conv.cpp compiled for the SIMD width in use (kernels/cpu/simd.h).
#include "kernels/cpu/simd.h"
#include "kernels/skeleton_conv.h"

namespace sb::kern {

namespace isa_sse2 {
SB_DECLARE_CPU_KERNELS(SB_SKELETON_CONV_KERNELS)
}
#if defined(SKELBLEND_SIMD_VARIANTS)
namespace isa_avx2 {
SB_DECLARE_CPU_KERNELS(SB_SKELETON_CONV_KERNELS)
}
namespace isa_avx512 {
SB_DECLARE_CPU_KERNELS(SB_SKELETON_CONV_KERNELS)
}
#endif

template <class T>
void skeleton_conv_forward(const SkelConvGeom& g, const Segments& s, const T* x, const T* w, const T* b, T* y,
                           bool apply_act, T leaky_slope) {
  SB_SIMD_DISPATCH(skeleton_conv_forward<T>(g, s, x, w, b, y, apply_act, leaky_slope));
}

template <class T>
void skeleton_conv_backward_data(const SkelConvGeom& g, const Segments& s, const T* gy, const T* act, T act_slope,
                                 const T* w, T* gx) {
  SB_SIMD_DISPATCH(skeleton_conv_backward_data<T>(g, s, gy, act, act_slope, w, gx));
}

template <class T>
void skeleton_conv_backward_weight(const SkelConvGeom& g, const Segments& s, const T* x, const T* gy, const T* act,
                                   T act_slope, T* gw, T* gb) {
  SB_SIMD_DISPATCH(skeleton_conv_backward_weight<T>(g, s, x, gy, act, act_slope, gw, gb));
}

template <class T>
void skeleton_conv_double_backward(const SkelConvGeom& g, const Segments& s, const T* eps_in, const T* delta,
                                   const T* delta_act, const T* w, const T* u, T leaky_slope, bool accumulate,
                                   const T* gw_scale, T* gw, T* eps_out) {
  SB_SIMD_DISPATCH(skeleton_conv_double_backward<T>(g, s, eps_in, delta, delta_act, w, u, leaky_slope, accumulate,
                                                    gw_scale, gw, eps_out));
}

SB_INSTANTIATE_CPU_KERNELS(SB_SKELETON_CONV_KERNELS)

}  // namespace sb::kern
