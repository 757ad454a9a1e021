// Run-time choice of the SIMD width (kernels/cpu/simd.h).
#include "kernels/cpu/simd.h"

#include <atomic>
#include <cstdlib>
#include <string>

#include "base/check.h"

namespace sb::kern::cpu {

namespace {

// -1: not chosen yet.
std::atomic<int> g_width{-1};

bool cpu_has(SimdWidth w) {
#if defined(SKELBLEND_SIMD_VARIANTS) && (defined(__x86_64__) || defined(__i386__))
  // __builtin_cpu_supports also checks that the OS saves the wide registers (XCR0).
  if (w == SimdWidth::AVX2) return __builtin_cpu_supports("avx2");
  if (w == SimdWidth::AVX512) return __builtin_cpu_supports("avx512f");
#endif
  return w == SimdWidth::SSE2;
}

SimdWidth choose() {
  if (const char* env = std::getenv("SKELBLEND_SIMD"); env && *env) return simd_width_from_name(env);
  for (int i = kSimdWidths - 1; i > 0; --i)
    if (simd_supported(static_cast<SimdWidth>(i))) return static_cast<SimdWidth>(i);
  return SimdWidth::SSE2;
}

}  // namespace

const char* simd_name(SimdWidth w) {
  switch (w) {
    case SimdWidth::AVX512:
      return "avx512";
    case SimdWidth::AVX2:
      return "avx2";
    default:
      return "sse2";
  }
}

bool simd_supported(SimdWidth w) { return cpu_has(w); }

SimdWidth simd_width_from_name(const char* name) {
  const std::string v = name ? name : "";
  for (int i = 0; i < kSimdWidths; ++i) {
    const auto w = static_cast<SimdWidth>(i);
    if (v != simd_name(w)) continue;
    SB_CHECK(simd_supported(w), "[simd] SKELBLEND_SIMD={}: this CPU or build cannot run it", v);
    return w;
  }
  SB_FAIL("[simd] SKELBLEND_SIMD={} is not one of sse2, avx2, avx512", v);
}

SimdWidth simd_width() {
  int w = g_width.load(std::memory_order_relaxed);
  if (w < 0) {
    w = static_cast<int>(choose());  // two threads racing here choose the same
    g_width.store(w, std::memory_order_relaxed);
  }
  return static_cast<SimdWidth>(w);
}

void set_simd_width(SimdWidth w) {
  SB_CHECK(simd_supported(w), "[simd] cannot use {}: this CPU or build does not support it", simd_name(w));
  g_width.store(static_cast<int>(w), std::memory_order_relaxed);
}

}  // namespace sb::kern::cpu
