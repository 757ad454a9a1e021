// What a training run will need in memory, estimated before anything is built (issue 18 item 5), and
// what this process may still use: `train` refuses a run whose estimate exceeds that, before any
// training, instead of failing hours later in the allocator. The estimate counts the networks' weights
// with their gradients and Adam moments, and the activations one iteration of the last stage group keeps
// for its backward passes (every stage's G, D and modulation stacks over all K motions at their level
// lengths, with the critic's gradient-penalty graph), calibrated against measured peaks
// (docs/performance.md "Training memory"). A CUDA run is also estimated in GPU memory (parameters, Adam
// state, gradients and activations of the largest group, the level data, the pool's caching), from shapes
// and settings alone, and refused when that exceeds the card's free memory. Checked by
// tests/tools/test_cli_limits.cpp and, without a GPU, tests/model/test_training_memory.cpp (the model's real
// parameter count, the CPU pool's footprint of the same run, the refusal with an injected free memory).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "model/net/gan.h"
#include "model/train/training_set.h"

namespace sb::model {

struct MemoryEstimate {
  uint64_t weights = 0;      // parameters, gradients, Adam moments, stored copies
  uint64_t activations = 0;  // one iteration of the last group
  uint64_t data = 0;         // the pyramid and fake pools
  uint64_t total() const { return weights + activations + data; }
};
MemoryEstimate estimate_training_memory(const std::vector<MotionData>& motions, const Settings& settings);

// What a CUDA run keeps in device memory. Every tensor of a training step lives there and comes from the
// engine's caching pool (engine/allocator.h), which a CPU run uses the same way.
struct GpuMemoryEstimate {
  int64_t parameters = 0;    // every stage's weights and biases (a count, not bytes)
  uint64_t weights = 0;      // the parameters and Adam's two moments of each: parameters x 4 x (1 + 2) bytes
  uint64_t gradients = 0;    // the largest group's parameters' gradients
  uint64_t activations = 0;  // one iteration of the largest group: its stages' G and modulation stacks with
                             // grad, the critic on real and fake and its double-backward gradient penalty
  uint64_t data = 0;         // level data, noise amplitudes, id maps, loss weights and z*, every stage
  uint64_t caching = 0;      // the pool's size-class rounding and cached blocks, device tables and scratch
                             // (and, with CUDA graphs, the captured step's private pool)
  uint64_t total() const { return weights + gradients + activations + data + caching; }
};

// The shapes an estimate needs: the networks and the level lengths each optimizer step sees.
struct TrainingShape {
  GanConfig config;                           // as the trainer builds it (model/net/network_config.h)
  std::vector<std::vector<int64_t>> lengths;  // [stage][motion] level lengths
  int group_size = 2;                         // stages trained together
  bool per_step_motion = false;               // batching = sequential_steps: one motion per optimizer step
  bool cuda_graphs = false;                   // steps captured as CUDA graphs (unless SKELBLEND_CUDA_GRAPHS=0)
};
TrainingShape training_shape(const std::vector<MotionData>& motions, const Settings& settings);
// Exactly the parameters Gan(config) allocates: per layer cout x cin x k weights (dense, masked) and cout
// biases, for G_s, D_s and, on conditioned stages, Gamma_s and B_s.
int64_t parameter_count(const GanConfig& config);
GpuMemoryEstimate estimate_gpu_training_memory(const TrainingShape& shape);

// Throws the `[train]` refusal when `need` exceeds `free_bytes`, the free memory of `device` (a name for
// the message; the training run passes cuda::memory_info's answer, tests any number).
void check_gpu_memory(const GpuMemoryEstimate& need, uint64_t free_bytes, const std::string& device,
                      const std::string& output);

// Bytes this process may still allocate: the least of the machine's available memory (MemAvailable),
// the address-space and data limits (RLIMIT_AS, RLIMIT_DATA) less what is in use, and the cgroup's
// memory.max less its memory.current. `what` names the bound that decided.
uint64_t available_memory(std::string* what = nullptr);

}  // namespace sb::model
