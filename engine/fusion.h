// The run-time switch between the training step's fused kernels and the composite paths they replace
// (docs/cuda.md, "Fewer, fuller launches"): SKELBLEND_FUSED=0 in the environment runs the composite
// paths, anything else (or unset) the fused ones, so both can be timed from one binary. Each fused path
// gives its composite's bits where the arithmetic order is the same; the tests that compare them set the
// switch with FusedOverride (tests/engine/test_fusion.cpp).
#pragma once

namespace sb::ops {

// Whether the fused paths run: the innermost live FusedOverride's value, else SKELBLEND_FUSED (read once).
bool fused_paths();

// Sets fused_paths() while it lives (tests and benchmarks; not thread-safe against concurrent steps).
class FusedOverride {
 public:
  explicit FusedOverride(bool on);
  ~FusedOverride();
  FusedOverride(const FusedOverride&) = delete;
  FusedOverride& operator=(const FusedOverride&) = delete;

 private:
  int previous_;
};

}  // namespace sb::ops
