// The SIMD width of the CPU kernels, chosen at run time. The hot kernel files (kernels/cpu/skeleton_conv.cpp)
// are compiled once per width into their own namespace (isa_sse2, isa_avx2, isa_avx512: see
// kernels/cpu/simd_target.h and CMakeLists.txt), and the public kernels call the variant of the width in
// use. Every width gives the same bits: the variants differ only in how many independent lanes and rows
// one instruction covers, never in the order of any sum, and FMA contraction is off everywhere.
// The width is picked once, at the first kernel call: SKELBLEND_SIMD=sse2|avx2|avx512 if set (an error if
// this CPU or build cannot run it), else the widest this CPU supports. Checked by
// tests/kernels/test_simd_widths.cpp (every width against every other, 1/2/3 threads, bit for bit).
#pragma once

namespace sb::kern::cpu {

enum class SimdWidth : int { SSE2 = 0, AVX2 = 1, AVX512 = 2 };
constexpr int kSimdWidths = 3;

const char* simd_name(SimdWidth w);  // "sse2", "avx2", "avx512"
// Compiled into this build and runnable on this CPU (SSE2, the x86-64 baseline, always is).
bool simd_supported(SimdWidth w);
// The width in use (chosen at the first call, see above).
SimdWidth simd_width();
// The width named by a SKELBLEND_SIMD value; throws "[simd] ..." for an unknown name or a width this
// CPU or build cannot run.
SimdWidth simd_width_from_name(const char* name);
// Forces a width (tests, benchmarks); throws "[simd] ..." when it is not supported. Not meant to be
// changed while kernels run on other threads.
void set_simd_width(SimdWidth w);

}  // namespace sb::kern::cpu

// Inside a public kernel: returns the call of the variant of the width in use, e.g.
//   SB_SIMD_DISPATCH(skeleton_conv_forward<T>(g, s, x, w, b, y, apply_act, leaky_slope));
#if defined(SKELBLEND_SIMD_VARIANTS)
#define SB_SIMD_DISPATCH(call)               \
  switch (::sb::kern::cpu::simd_width()) {   \
    case ::sb::kern::cpu::SimdWidth::AVX512: \
      return isa_avx512::call;               \
    case ::sb::kern::cpu::SimdWidth::AVX2:   \
      return isa_avx2::call;                 \
    default:                                 \
      return isa_sse2::call;                 \
  }
#else
#define SB_SIMD_DISPATCH(call) return isa_sse2::call
#endif
