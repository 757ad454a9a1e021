// Gradient-penalty seed kernel (SPEC §7 step 2): per-frame norms of the critic's input gradient, the
// penalty per segment and the seed of the double backward. The layer-by-layer double backward itself is
// skeleton_conv_double_backward (kernels/skeleton_conv.h). Checked by
// tests/kernels/test_gradient_penalty.cpp against naive per-frame norms and by the engine's
// critic_gradient_penalty tests (tests/engine/test_ops_gradient_penalty.cpp).
#pragma once
#include <cstdint>

#include "kernels/kernel_list.h"
#include "kernels/segments.h"

namespace sb::kern {

// Gradient-penalty seed (SPEC §7 steps 2): for gradients g of shape (C x L_k) per segment,
//   penalty[k] = (1/L_k) sum_t (||g[:,t]||_2 - 1)^2
//   seed[:,t]  = coef[k] * (2/L_k) * (||g_t|| - 1) * g_t / ||g_t||   (0 where ||g_t|| = 0)
// coef is per segment (lambda_gp / K for the critic loss). seed may be null. With `weighted` the kernel
// writes coef[k] * penalty[k] instead (one product after the division, the bits of mul(penalty, coef)), so
// the loss needs only the sum of the outputs (no product launch).
// The host-side checks both backends run first (C >= 1, a well-formed host table of non-empty segments,
// g and, with a seed or weighted, coef given). Defined in kernels/cpu/gradient_penalty.cpp.
void check_gradient_penalty_args(int64_t C, const Segments& s, const void* g, const void* coef, bool weighted,
                                 const void* seed);

// On the GPU coef, penalty and seed are device arrays (seed may be null).
#define SB_GRADIENT_PENALTY_KERNELS(X, T)                    \
  X(T, FLOATS, void, gradient_penalty_seed, "skeleton_conv", \
    (int64_t C, const Segments& s, const T* g, const T* coef, bool weighted, T* penalty, T* seed))

SB_DECLARE_CPU_KERNELS(SB_GRADIENT_PENALTY_KERNELS)
namespace gpu {
SB_DECLARE_GPU_KERNELS(SB_GRADIENT_PENALTY_KERNELS)
}  // namespace gpu

}  // namespace sb::kern
