// What a training run will need in memory, estimated before anything is built (issue 18 item 5), and
// what this process may still use: `train` refuses a run whose estimate exceeds that, before any
// training, instead of failing hours later in the allocator. The estimate counts the networks' weights
// with their gradients and Adam moments, and the activations one iteration of the last stage group keeps
// for its backward passes (every stage's G, D and modulation stacks over all K motions at their level
// lengths, with the critic's gradient-penalty graph), calibrated against measured peaks
// (docs/performance.md "Training memory"). Checked by tests/tools/test_cli_limits.cpp.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "model/training_set.h"

namespace sb::model {

struct MemoryEstimate {
  uint64_t weights = 0;      // parameters, gradients, Adam moments, stored copies
  uint64_t activations = 0;  // one iteration of the last group
  uint64_t data = 0;         // the pyramid and fake pools
  uint64_t total() const { return weights + activations + data; }
};
MemoryEstimate estimate_training_memory(const std::vector<MotionData>& motions, const Settings& settings);

// Bytes this process may still allocate: the least of the machine's available memory (MemAvailable),
// the address-space and data limits (RLIMIT_AS, RLIMIT_DATA) less what is in use, and the cgroup's
// memory.max less its memory.current. `what` names the bound that decided.
uint64_t available_memory(std::string* what = nullptr);

}  // namespace sb::model
