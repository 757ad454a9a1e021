// The training memory estimate and the memory still available (model/training_memory.h).
#include "model/training_memory.h"

#include <sys/resource.h>

#include <fstream>
#include <limits>
#include <sstream>

#include "io/pyramid.h"
#include "model/network_config.h"
#include "model/topology.h"

namespace sb::model {

namespace {

// Activations kept per float of layer output, fitted to the measured peaks of docs/performance.md: the
// generator chain with grad, the critic on real and fake and its gradient penalty's double backward, and
// the reconstruction step each hold several tensors per layer output.
constexpr double kActivationFactor = 3.2;
// Per dense weight: the weight, its gradient, two Adam moments, a masked copy when saving.
constexpr double kWeightFactor = 3.5;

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
  const int64_t mod_k = cfg.cond_type == Modulation::film ? 1 : 5;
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
