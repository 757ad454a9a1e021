// Per-kernel GPU timing, for bench/bench_iteration.cpp --profile (docs/cuda.md "Where the time goes").
// While on, every kernel launch of the backend (SB_CUDA_LAUNCH, kernels/cuda/common.cuh) records a CUDA
// event on the launching thread's stream, tagged with the kernel's family (its .cu file), its op name and
// the calling thread's current phase (ProfilePhase scopes; the trainer names its steps). A kernel's time
// is the time from the previous event to its own: on a stream that never runs dry that is the kernel's
// run time; time the GPU waits for the host to launch is charged to the kernel that follows, so a family
// of tiny kernels shows what it costs the iteration, not only its arithmetic. Copies and memsets between
// two kernels are charged to the second. Off by default and skipped during CUDA-graph capture (an event
// recorded there would become a graph node). Implemented in kernels/cuda/profile.cu, or by
// profile_stub.cpp without nvcc (start() throws "[profile] has no CUDA build"; phases are no-ops).
// Checked by tests/cuda/test_cuda_profile.cpp (counts and tags of known launches; skips without a GPU).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace sb::cuda::profile {

// Read by the launch macro on every launch: one load when off.
extern bool g_on;

// Clears what was recorded, synchronises and records the first event; launches are recorded from now.
void start();
// Stops recording (what was recorded stays for collect()).
void stop();

struct Row {
  std::string phase, family, op;
  int64_t kernels = 0;
  double ms = 0;  // summed event-to-event time
};
// Synchronises and sums the recorded launches per (phase, family, op), in first-seen order.
std::vector<Row> collect();

// Called by SB_CUDA_LAUNCH after a launch while g_on: `file` is the launching source file (__FILE__).
void on_launch(const char* file, const char* op);

// The calling thread's phase for the launches inside the scope (a string literal, kept by pointer);
// scopes nest, the innermost names the phase. Costs a pointer swap whether profiling is on or not.
class ProfilePhase {
 public:
  explicit ProfilePhase(const char* name);
  ~ProfilePhase();
  ProfilePhase(const ProfilePhase&) = delete;
  ProfilePhase& operator=(const ProfilePhase&) = delete;

 private:
  const char* outer_;
};
const char* current_phase();

}  // namespace sb::cuda::profile
