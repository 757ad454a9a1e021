// Skeleton convolution kernels (SPEC §3-4, §7): 1-D temporal convolution with reflect padding whose
// weight is masked by entity neighbourhoods, evaluated block-sparse over the mask.
//
// Geometry. Output channel o belongs to output entity o / cout_per, input channel i to input entity
// i / cin_per. Output entity e reads input entity j (all taps) iff j is in nbr_idx[nbr_ptr[e] ..
// nbr_ptr[e+1]). A plain dense conv is entities_out = entities_in = 1 with one neighbour.
// Weights are stored dense, layout (Cout, Cin, ksize) row-major, Cout = entities_out * cout_per,
// Cin = entities_in * cin_per; entries outside the mask are never read, and the weight-gradient kernels
// write exact zeros there (so the dense parameter stays exactly masked under Adam).
// Padding: reflect by (ksize-1)/2 on each side of every segment (x[-1] = x[1], x[L] = x[L-2]); needs
// L >= (ksize-1)/2 + 1, i.e. L >= 3 for ksize 5. ksize = 1 (FiLM stacks) has no padding.
// Data layout: ragged segments (segments.h), x segment k is (Cin x L_k) at Cin*start[k], y is
// (Cout x L_k) at Cout*start[k].
//
// CPU kernels in kernels/cpu/skeleton_conv.cpp, CUDA twins (gpu::) in kernels/cuda/skeleton_conv.cu.
// Checked by tests/kernels/test_skeleton_conv.cpp against dense naive loops, by the engine's gradchecks
// through the skeleton_conv op, and on the GPU by tests/parity/parity_table.cpp.
#pragma once
#include <cstdint>
#include <vector>

#include "kernels/kernel_list.h"
#include "kernels/segments.h"

namespace sb::kern {

struct SkelConvGeom {
  int64_t entities_out = 1, entities_in = 1;
  int64_t cout_per = 1, cin_per = 1;
  int64_t ksize = 5;
  const int32_t* nbr_ptr = nullptr;  // size entities_out + 1
  const int32_t* nbr_idx = nullptr;  // input entity ids, ascending within each row
  // The transposed lists: input entity j is read by the output entities rev_idx[rev_ptr[j] .. rev_ptr[j+1])
  // (ascending), for data gradients written as gathers. Host arrays, always set by the engine.
  const int32_t* rev_ptr = nullptr;  // size entities_in + 1
  const int32_t* rev_idx = nullptr;
  // Device copies of the four arrays for the CUDA kernels; null on the CPU backend.
  const int32_t* d_nbr_ptr = nullptr;
  const int32_t* d_nbr_idx = nullptr;
  const int32_t* d_rev_ptr = nullptr;
  const int32_t* d_rev_idx = nullptr;
  int64_t cout() const { return entities_out * cout_per; }
  int64_t cin() const { return entities_in * cin_per; }
};

// Throws "[skeleton_conv] ..." unless g's host lists and s's host table are well formed (ids in range and
// ascending, odd ksize, segments long enough for the reflect padding). Every kernel calls it.
void check_skeleton_conv_geometry(const SkelConvGeom& g, const Segments& s);

// The transposed lists of g's neighbour lists (rev_ptr / rev_idx of SkelConvGeom): for every input entity
// the output entities that read it, ascending. The engine keeps them with its topology (ConvTopology);
// the CPU data gradient builds them itself when a geometry comes without them.
void skeleton_conv_reverse_lists(const SkelConvGeom& g, std::vector<int32_t>* rev_ptr, std::vector<int32_t>* rev_idx);

// skeleton_conv_forward: y = act(conv(reflectpad(x), W (.) M) + b). b may be null (no bias). act is
//   leaky_relu with slope `leaky_slope` when apply_act, identity otherwise (the fused epilogue).
// skeleton_conv_backward_data: gx = P^T (W^T (*) gy), the data gradient with the reflect-pad adjoint
//   folded in (overwrites gx).
// skeleton_conv_backward_weight: gw[o,i,k] = sum_t gy[o,t] * P(x)[i,t+k] inside the mask, exact 0 outside
//   (overwrites gw); gb[o] = sum_t gy[o,t] when gb is non-null (overwrites gb). Deterministic
//   tile-ordered sums over time.
// In both, a non-null `act` makes the kernel read gy as gy (.) phi'(act), phi'(a) = 1 if a > 0 else
//   act_slope: the leaky_relu derivative of the forward's fused epilogue, read from its output (same
//   sign as the pre-activation for a positive slope). The product is rounded once, as mul(gy,
//   leaky_mask(act)) would be, so the fused and the composite backward agree bit for bit.
// skeleton_conv_double_backward: one layer of the gradient-penalty double backward (SPEC §7 step 3) in
//   one pass:
//     G   = weight-gradient of (P(eps_in), delta)         (masked; delta read through phi'(delta_act) when
//                                                          delta_act is non-null)
//     gw  = accumulate ? gw + G : G (.) scale              (overwrite: every entry written, exact zeros outside
//                                                          the mask; scale = *gw_scale, 1 when null)
//     eps_out = phi'(u) (.) (W (*) P(eps_in))             (no bias; skipped when eps_out is null)
//   where phi'(u) = 1 if u > 0 else leaky_slope, read from the layer's saved pre-activation u (u may be
//   null when eps_out is null, i.e. for the last layer). gw_scale is one element (a device pointer on the
//   GPU: the penalty's upstream gradient, never read on the host) and needs accumulate = false. Overwriting
//   with a scale gives the bits of zeros(gw), accumulate, then mul(gw, scale): every entry is G or +0,
//   each multiplied once (G is never -0: its sums start at +0), so the GP backward needs no fill and no
//   scaling launch per layer. The penalty seed is kernels/gradient_penalty.h.
#define SB_SKELETON_CONV_KERNELS(X, T)                                                                            \
  X(T, FLOATS, void, skeleton_conv_forward, "skeleton_conv",                                                      \
    (const SkelConvGeom& g, const Segments& s, const T* x, const T* w, const T* b, T* y, bool apply_act,          \
     T leaky_slope))                                                                                              \
  X(T, FLOATS, void, skeleton_conv_backward_data, "skeleton_conv",                                                \
    (const SkelConvGeom& g, const Segments& s, const T* gy, const T* act, T act_slope, const T* w, T* gx))        \
  X(T, FLOATS, void, skeleton_conv_backward_weight, "skeleton_conv",                                              \
    (const SkelConvGeom& g, const Segments& s, const T* x, const T* gy, const T* act, T act_slope, T* gw, T* gb)) \
  X(T, FLOATS, void, skeleton_conv_double_backward, "skeleton_conv",                                              \
    (const SkelConvGeom& g, const Segments& s, const T* eps_in, const T* delta, const T* delta_act, const T* w,   \
     const T* u, T leaky_slope, bool accumulate, const T* gw_scale, T* gw, T* eps_out))

SB_DECLARE_CPU_KERNELS(SB_SKELETON_CONV_KERNELS)
namespace gpu {
SB_DECLARE_GPU_KERNELS(SB_SKELETON_CONV_KERNELS)
}  // namespace gpu

}  // namespace sb::kern
