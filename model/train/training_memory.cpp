// The training memory estimate and the memory still available (model/train/training_memory.h).
#include "model/train/training_memory.h"

#include <sys/resource.h>

#include <algorithm>
#include <fstream>
#include <limits>
#include <sstream>

#include "base/check.h"
#include "engine/cuda_graph.h"
#include "io/pyramid.h"
#include "model/net/network_config.h"
#include "model/net/topology.h"

namespace sb::model {

namespace {

// Activations kept per float of layer output, fitted to the measured peaks of docs/performance.md: the
// generator chain with grad, the critic on real and fake and its gradient penalty's double backward, and
// the reconstruction step each hold several tensors per layer output.
constexpr double kActivationFactor = 3.2;
// Per dense weight: the weight, its gradient, two Adam moments, a masked copy when saving.
constexpr double kWeightFactor = 3.5;
// GPU: floats kept per layer output of the group's stages (generator and modulation stacks with grad,
// critic with its gradient-penalty double backward), fitted like the above to the CPU pool's footprint of
// the same run (tests/model/test_training_memory.cpp), and the pool's margin over what is live.
constexpr double kGpuGeneratorFactor = 2.0, kGpuCriticFactor = 3.0, kGpuCachingShare = 0.25;
constexpr uint64_t kGpuFixedBytes = uint64_t{64} << 20;  // device tables, kernel scratch

int64_t channel_sum(const StackWidths& w) {
  int64_t n = 0;
  for (int64_t l = 0; l <= w.skeleton_layers(); ++l) n += w.channels(l);
  return n + w.final_plain_out;
}

int64_t dense_weights(const StackWidths& w, int64_t k) {
  int64_t n = 0;
  for (int64_t l = 0; l < w.skeleton_layers(); ++l) n += w.channels(l) * w.channels(l + 1) * k;
  if (w.final_plain_out > 0) n += w.channels(w.skeleton_layers()) * w.final_plain_out * k;
  return n;
}

uint64_t meminfo_available() {
  std::ifstream f("/proc/meminfo");
  std::string key;
  uint64_t kib = 0;
  std::string unit;
  while (f >> key >> kib >> unit)
    if (key == "MemAvailable:") return kib * 1024;
  return std::numeric_limits<uint64_t>::max();
}

uint64_t status_bytes(const char* key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(key, 0) == 0) {
      std::istringstream s(line.substr(std::string(key).size()));
      uint64_t kib = 0;
      s >> kib;
      return kib * 1024;
    }
  return 0;
}

uint64_t file_number(const char* path) {
  std::ifstream f(path);
  std::string v;
  if (!(f >> v) || v == "max") return std::numeric_limits<uint64_t>::max();
  return std::stoull(v);
}

}  // namespace

MemoryEstimate estimate_training_memory(const std::vector<MotionData>& motions, const Settings& st) {
  MemoryEstimate e;
  const int64_t K = static_cast<int64_t>(motions.size());
  std::vector<int> T;
  for (const auto& m : motions) T.push_back(m.frames());
  const int S = io::stage_count(T, st.stages, st.pyramid);
  const GanConfig cfg = network_config(motions[0].clip.skeleton, st, K, S);
  const StackWidths g = generator_widths(cfg.entities, cfg.channels), d = critic_widths(cfg.entities, cfg.channels),
                    mod = modulation_widths(cfg.entities, cfg.map_channels, cfg.channels);
  const int64_t mod_k = cfg.settings.cond_type == Modulation::film ? 1 : 5;
  double weights = 0, activations = 0, data = 0;
  std::vector<int64_t> level_sum(static_cast<size_t>(S), 0);
  for (int k = 0; k < K; ++k) {
    const std::vector<int> lv = io::training_levels(T[static_cast<size_t>(k)], S, st.pyramid);
    for (int s = 0; s < S; ++s) level_sum[static_cast<size_t>(s)] += lv[static_cast<size_t>(s)];
  }
  for (int s = 0; s < S; ++s) {
    const bool cond = cfg.conditioned[static_cast<size_t>(s)];
    weights +=
        static_cast<double>(dense_weights(g, 5) + dense_weights(d, 5) + (cond ? 2 * dense_weights(mod, mod_k) : 0));
    const double L = static_cast<double>(level_sum[static_cast<size_t>(s)]);
    activations += L * static_cast<double>(channel_sum(g) + channel_sum(d) + (cond ? 2 * channel_sum(mod) : 0));
    // The level data (real motions), the noise and the fake pool of this stage.
    data += L * static_cast<double>(cfg.channels) * 3.0;
  }
  e.weights = static_cast<uint64_t>(weights * kWeightFactor * 4);
  e.activations = static_cast<uint64_t>(activations * kActivationFactor * 4);
  e.data = static_cast<uint64_t>(data * 4);
  return e;
}

int64_t stack_parameters(const StackWidths& w, int64_t k) {
  int64_t n = 0;
  for (int64_t l = 0; l < w.skeleton_layers(); ++l) n += w.channels(l + 1) * (w.channels(l) * k + 1);
  if (w.final_plain_out > 0) n += w.final_plain_out * (w.channels(w.skeleton_layers()) * k + 1);
  return n;
}

int64_t parameter_count(const GanConfig& cfg) {
  const StackWidths g = generator_widths(cfg.entities, cfg.channels), d = critic_widths(cfg.entities, cfg.channels),
                    mod = modulation_widths(cfg.entities, cfg.map_channels, cfg.channels);
  const int64_t mod_k = cfg.settings.cond_type == Modulation::film ? 1 : 5;
  int64_t n = 0;
  for (int s = 0; s < cfg.stages; ++s)
    n += stack_parameters(g, 5) + stack_parameters(d, 5) +
         (cfg.conditioned[static_cast<size_t>(s)] ? 2 * stack_parameters(mod, mod_k) : 0);
  return n;
}

TrainingShape training_shape(const std::vector<MotionData>& motions, const Settings& st) {
  TrainingShape sh;
  std::vector<int> T;
  for (const auto& m : motions) T.push_back(m.frames());
  // The trainer's common length (model/train/trainer.cpp apply_common_length) before the pyramid.
  if (st.batching == Batching::crop_common || st.batching == Batching::loop_common) {
    const int c = st.batching == Batching::crop_common ? *std::min_element(T.begin(), T.end())
                                                       : *std::max_element(T.begin(), T.end());
    for (int& t : T) t = c;
  }
  const int S = io::stage_count(T, st.stages, st.pyramid);
  sh.config = network_config(motions[0].clip.skeleton, st, static_cast<int64_t>(motions.size()), S);
  sh.lengths.assign(static_cast<size_t>(S), std::vector<int64_t>(motions.size()));
  for (size_t k = 0; k < T.size(); ++k) {
    const std::vector<int> lv = io::training_levels(T[k], S, st.pyramid);
    for (int s = 0; s < S; ++s) sh.lengths[static_cast<size_t>(s)][k] = lv[static_cast<size_t>(s)];
  }
  sh.group_size = st.group_size;
  sh.per_step_motion = st.batching == Batching::sequential_steps;
  sh.cuda_graphs = cuda_graphs_requested();
  return sh;
}

GpuMemoryEstimate estimate_gpu_training_memory(const TrainingShape& sh) {
  const GanConfig& cfg = sh.config;
  const int S = cfg.stages;
  SB_CHECK(static_cast<int>(sh.lengths.size()) == S && sh.group_size >= 1,
           "[train] memory estimate: {} stages of level lengths for {} stages", sh.lengths.size(), S);
  const StackWidths g = generator_widths(cfg.entities, cfg.channels), d = critic_widths(cfg.entities, cfg.channels),
                    mod = modulation_widths(cfg.entities, cfg.map_channels, cfg.channels);
  const int64_t mod_k = cfg.settings.cond_type == Modulation::film ? 1 : 5;
  GpuMemoryEstimate e;
  e.parameters = parameter_count(cfg);
  e.weights = static_cast<uint64_t>(e.parameters) * 4 * 3;
  double data = 0, largest_grads = 0, largest_act = 0, all_act = 0;
  for (int s0 = 0; s0 < S; s0 += sh.group_size) {
    double grads = 0, act = 0;
    for (int s = s0; s < std::min(S, s0 + sh.group_size); ++s) {
      const bool cond = cfg.conditioned[static_cast<size_t>(s)];
      grads += static_cast<double>(stack_parameters(g, 5) + stack_parameters(d, 5) +
                                   (cond ? 2 * stack_parameters(mod, mod_k) : 0));
      // Frames of one optimizer step at this stage: every motion, or the longest alone.
      int64_t step = 0;
      for (int64_t L : sh.lengths[static_cast<size_t>(s)]) step = sh.per_step_motion ? std::max(step, L) : step + L;
      const double gen = static_cast<double>(channel_sum(g) + (cond ? 2 * channel_sum(mod) : 0));
      act += static_cast<double>(step) *
             (kGpuGeneratorFactor * gen + kGpuCriticFactor * static_cast<double>(channel_sum(d)));
    }
    largest_grads = std::max(largest_grads, grads);
    largest_act = std::max(largest_act, act);
    all_act += act;
  }
  for (int s = 0; s < S; ++s) {
    int64_t L = 0;
    for (int64_t l : sh.lengths[static_cast<size_t>(s)]) L += l;
    // Real levels, noise amplitudes, element weights, id maps; z* at stage 1; the chain's stage outputs.
    data += static_cast<double>(L) * static_cast<double>(4 * cfg.channels + cfg.map_channels + 1);
  }
  e.gradients = static_cast<uint64_t>(largest_grads * 4);
  e.activations = static_cast<uint64_t>(largest_act * 4);
  e.data = static_cast<uint64_t>(data * 4);
  const double live = static_cast<double>(e.gradients + e.activations + e.data);
  // The pool keeps the blocks of the earlier groups too: their levels have other lengths, so the largest
  // group seldom reuses them.
  const uint64_t earlier = static_cast<uint64_t>((all_act - largest_act) * 4);
  e.caching =
      static_cast<uint64_t>(kGpuCachingShare * live) + earlier + kGpuFixedBytes + (sh.cuda_graphs ? e.activations : 0);
  return e;
}

void check_gpu_memory(const GpuMemoryEstimate& need, uint64_t free_bytes, const std::string& device,
                      const std::string& output) {
  const auto mib = [](uint64_t b) { return static_cast<unsigned long long>((b + (1 << 20) - 1) >> 20); };
  SB_CHECK(need.total() <= free_bytes,
           "[train] {}: this run needs about {} MiB of GPU memory ({} MiB of weights and Adam state, {} MiB of "
           "gradients, {} MiB of activations, {} MiB of training data, {} MiB for the allocator's caching) but {} has "
           "{} MiB free; nothing was trained: train fewer or shorter clips, fewer stages, or with --device cpu",
           output, mib(need.total()), mib(need.weights), mib(need.gradients), mib(need.activations), mib(need.data),
           mib(need.caching), device, mib(free_bytes));
}

uint64_t available_memory(std::string* what) {
  uint64_t best = meminfo_available();
  std::string why = "the machine's available memory";
  auto consider = [&](uint64_t v, const char* w) {
    if (v < best) best = v, why = w;
  };
  rlimit rl{};
  if (::getrlimit(RLIMIT_AS, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY) {
    const uint64_t used = status_bytes("VmSize:");
    consider(rl.rlim_cur > used ? rl.rlim_cur - used : 0, "the address-space limit (ulimit -v) less what is in use");
  }
  if (::getrlimit(RLIMIT_DATA, &rl) == 0 && rl.rlim_cur != RLIM_INFINITY) {
    const uint64_t used = status_bytes("VmData:");
    consider(rl.rlim_cur > used ? rl.rlim_cur - used : 0, "the data-size limit (ulimit -d) less what is in use");
  }
  const uint64_t max = file_number("/sys/fs/cgroup/memory.max");
  if (max != std::numeric_limits<uint64_t>::max()) {
    const uint64_t cur = file_number("/sys/fs/cgroup/memory.current");
    consider(max > cur ? max - cur : 0, "the cgroup's memory.max less memory.current");
  }
  if (what) *what = why;
  return best;
}

}  // namespace sb::model
