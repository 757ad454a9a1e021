// Per-kernel GPU timing, for bench/bench_iteration.cpp --profile (docs/cuda.md "Where the time goes").
// While on, every kernel launch of the backend (SB_CUDA_LAUNCH, kernels/cuda/common.cuh) records a CUDA
// event on the launching thread's stream, tagged with the kernel's family (its .cu file), its op name and
// the calling thread's current phase (ProfilePhase scopes; the trainer names its steps). A kernel's time
// is the time from the previous event to its own: on a stream that never runs dry that is the kernel's
// run time; time the GPU waits for the host to launch is charged to the kernel that follows, so a family
// of tiny kernels shows what it costs the iteration, not only its arithmetic. Copies and memsets between
// two kernels are charged to the second. Off by default and skipped during CUDA-graph capture (an event
// recorded there would become a graph node). Listed once (SB_CUDA_PROFILE_ENTRIES, kernels/kernel_list.h):
// implemented in kernels/cuda/profile.cu, or without nvcc defined from the list by kernels/cuda/no_cuda.cpp
// (start() throws "[profile] has no CUDA build"; nothing is recorded). The phase scopes are plain C++ here,
// the same in every build. Checked by tests/cuda/test_cuda_profile.cpp (counts and tags of known
// launches; skips without a GPU) and tests/kernels/test_no_cuda.cpp.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/kernel_list.h"

namespace sb::cuda::profile {

// Read by the launch macro on every launch: one load when off.
inline bool g_on = false;

struct Row {
  std::string phase, family, op;
  int64_t kernels = 0;
  double ms = 0;  // summed event-to-event time
};

// start: clears what was recorded, synchronises and records the first event; launches are recorded from
//   now. stop: stops recording (what was recorded stays for collect()).
// collect: synchronises and sums the recorded launches per (phase, family, op), in first-seen order.
// on_launch: called by SB_CUDA_LAUNCH after a launch while g_on; `file` is the launching source file
//   (__FILE__).
#define SB_CUDA_PROFILE_ENTRIES(X)                                         \
  X(THROWS, void, start, "profile", (), )                                  \
  X(RETURNS, void, stop, "profile", (), )                                  \
  X(RETURNS, std::vector<Row>, collect, "profile", (), std::vector<Row>()) \
  X(RETURNS, void, on_launch, "profile", (const char* file, const char* op), )

SB_DECLARE_CUDA_ENTRIES(SB_CUDA_PROFILE_ENTRIES)

// The calling thread's current phase, "other" outside every scope.
inline const char*& phase_slot() {
  static thread_local const char* phase = "other";
  return phase;
}

// The calling thread's phase for the launches inside the scope (a string literal, kept by pointer);
// scopes nest, the innermost names the phase. Costs a pointer swap whether profiling is on or not.
class ProfilePhase {
 public:
  explicit ProfilePhase(const char* name) : outer_(phase_slot()) { phase_slot() = name; }
  ~ProfilePhase() { phase_slot() = outer_; }
  ProfilePhase(const ProfilePhase&) = delete;
  ProfilePhase& operator=(const ProfilePhase&) = delete;

 private:
  const char* outer_;
};
inline const char* current_phase() { return phase_slot(); }

}  // namespace sb::cuda::profile
