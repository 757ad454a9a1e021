// Id-map modulation kernels (SPEC §6): out = N(h) (.) (one_plus ? 1 + gamma : gamma) + beta, on ragged
// segments of C channels. N is identity, instance norm (per segment and channel, over time) or batch
// norm (per channel, over all segments and frames), parameter-free, eps as given, biased variance.
// Batch norm at inference uses given statistics (use_given_stats): mean and rstd are inputs then.
// Checked by tests/kernels/test_modulate.cpp against naive loops and by the engine's gradchecks.
#pragma once
#include <cstdint>

#include "kernels/kernel_list.h"
#include "kernels/segments.h"

namespace sb::kern {

enum class NormKind : int { None = 0, Instance = 1, Batch = 2 };

struct ModulateDesc {
  int64_t channels = 0;
  NormKind norm = NormKind::None;
  bool one_plus = true;          // SPADE: h(1+gamma)+beta; FiLM: h*gamma+beta
  bool use_given_stats = false;  // batch norm at inference: mean/rstd are read, not computed
  double eps = 1e-5;
};

// The host-side checks both backends run first (same messages): channels, norm and eps of d, segment
// lengths >= 1 (host table). Defined in kernels/cpu/modulate.cpp.
void check_modulate_args(const char* op, const ModulateDesc& d, const Segments& s);

// modulate_forward: statistics layout Instance -> (count x C) per segment and channel; Batch -> (C);
//   None -> unused (null). mean/rstd are outputs (saved for backward) unless use_given_stats.
// modulate_backward: gradients of out w.r.t. h, gamma, beta given gout and the saved statistics
//   (overwrites; any output pointer may be null to skip it). With use_given_stats the statistics are
//   constants.
#define SB_MODULATE_KERNELS(X, T)                                                                                    \
  X(T, FLOATS, void, modulate_forward, "modulate",                                                                   \
    (const ModulateDesc& d, const Segments& s, const T* h, const T* gamma, const T* beta, T* out, T* mean, T* rstd)) \
  X(T, FLOATS, void, modulate_backward, "modulate_backward",                                                         \
    (const ModulateDesc& d, const Segments& s, const T* h, const T* gamma, const T* gout, const T* mean,             \
     const T* rstd, T* gh, T* ggamma, T* gbeta))

SB_DECLARE_CPU_KERNELS(SB_MODULATE_KERNELS)
namespace gpu {
SB_DECLARE_GPU_KERNELS(SB_MODULATE_KERNELS)
}  // namespace gpu

}  // namespace sb::kern
