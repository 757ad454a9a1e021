// Stream forks (engine/stream_fork.h): the CUDA side through kernels/cuda_backend.h, the held-back frees
// through the allocator.
#include "engine/stream_fork.h"

#include <cstdlib>
#include <cstring>

#include "base/check.h"
#include "engine/allocator.h"
#include "kernels/cuda_backend.h"

namespace sb {

namespace {
int& override_slot() {
  static int v = -1;  // -1: none, else 0 / 1
  return v;
}
}  // namespace

bool stage_streams() {
  if (override_slot() >= 0) return override_slot() == 1;
  static const bool on = [] {
    const char* e = std::getenv("SKELBLEND_STAGE_STREAMS");
    return !(e && std::strcmp(e, "0") == 0);
  }();
  return on;
}

StageStreamsOverride::StageStreamsOverride(bool on) : previous_(override_slot()) { override_slot() = on ? 1 : 0; }
StageStreamsOverride::~StageStreamsOverride() { override_slot() = previous_; }

StreamFork::StreamFork(Device device) : device_(device) {
  if (device_ != Device::CUDA) return;
  begin_deferred_release(device_);
  open_ = true;
  try {
    cuda::fork_begin();
  } catch (...) {
    end_deferred_release(device_);
    open_ = false;
    throw;
  }
}

StreamFork::~StreamFork() {
  try {
    join();
  } catch (...) {
    // A failing join leaves the device in an error state that the next launch reports.
  }
}

void StreamFork::side(int branch) {
  // Checked on every device, so the CPU runs (and tests) the order rules the GPU needs.
  SB_CHECK(branch > branch_ && branch < kMaxBranches,
           "[stream_fork] side({}) after side({}): branches 1..{}, increasing", branch, branch_, kMaxBranches - 1);
  branch_ = branch;
  if (!open_) return;
  cuda::fork_side(branch);
}

void StreamFork::join() {
  if (!open_) return;
  open_ = false;
  // The frees go back only after the main stream waits for the side: later work is ordered after both.
  try {
    cuda::fork_join();
  } catch (...) {
    end_deferred_release(device_);
    throw;
  }
  end_deferred_release(device_);
}

}  // namespace sb
