// The GPU training memory estimate (model/train/training_memory.h) without a GPU: its parameter count is the one
// Gan(config) really allocates (every SPADE/FiLM and conditioning variant), its weight bytes are that count x 4
// x (1 + 2 Adam moments), its activations grow with frames and joints, it covers the caching pool's footprint
// of the same run on the CPU (the CUDA pool takes the same blocks for the same steps) without being loose by
// more than a factor 3, and the refusal happens exactly when the estimate exceeds the free memory given.
#include <catch2/catch.hpp>
#include <cstdlib>

#include "engine/allocator.h"
#include "kernels/cuda_backend.h"
#include "model/net/network_config.h"
#include "model/train/trainer.h"
#include "model/train/training_memory.h"
#include "support/data.h"
#include "tools/clip_arg.h"

using namespace sb;
using namespace sb::model;

namespace {

std::vector<MotionData> xia(const std::string& dir, const Options& o) {
  return load_training_motions({sb::cli::parse_clip_arg(dir + "/ganimator/Xia/normal.bvh"),
                                sb::cli::parse_clip_arg(dir + "/ganimator/Xia/proud.bvh")},
                               o, false);
}

int64_t real_parameter_count(const Gan& gan) {
  int64_t n = 0;
  for (int s = 0; s < gan.stages(); ++s) {
    for (const auto& p : gan.stage(s).generator_parameters()) n += p.numel();
    for (const auto& p : gan.stage(s).critic_parameters()) n += p.numel();
  }
  return n;
}

// A plain chain of E entities (each its own and its parent's neighbour), C = 6E, every stage conditioned.
GanConfig chain_config(int64_t E, int stages) {
  GanConfig c;
  c.entities = E;
  c.channels = 6 * E;
  c.map_channels = 6 * E;
  c.stages = stages;
  for (int e = 0; e < E; ++e) c.neighbours.push_back(e ? std::vector<int>{e - 1, e} : std::vector<int>{0});
  c.conditioned.assign(static_cast<size_t>(stages), true);
  return c;
}

}  // namespace

TEST_CASE("training memory: the GPU estimate counts the parameters Gan allocates, x 4 x (1 + 2 Adam moments)",
          "[model]") {
  SB_REQUIRE_DATA(dir);
  for (const std::string variant : {"cond_type=spade", "cond_type=film", "cond_stages=all", "cond_stages=none"}) {
    INFO(variant);
    Options o = Options::preset("quick");
    o.assign(variant);
    const std::vector<MotionData> m = xia(dir, o);
    const TrainingShape sh = training_shape(m, Settings(o));
    const Gan gan(sh.config, 1);
    const GpuMemoryEstimate e = estimate_gpu_training_memory(sh);
    CHECK(e.parameters == real_parameter_count(gan));
    CHECK(e.parameters == parameter_count(sh.config));
    CHECK(e.weights == static_cast<uint64_t>(real_parameter_count(gan)) * 4 * 3);
    CHECK(e.gradients <= static_cast<uint64_t>(e.parameters) * 4);
  }
}

TEST_CASE("training memory: the GPU activations grow with frames and joints, and with CUDA graphs the caching",
          "[model]") {
  auto est = [](int64_t E, int64_t frames, bool graphs = false) {
    TrainingShape sh;
    sh.config = chain_config(E, 3);
    sh.lengths = {{frames / 4, frames / 4}, {frames / 2, frames / 2}, {frames, frames}};
    sh.group_size = 2;
    sh.cuda_graphs = graphs;
    return estimate_gpu_training_memory(sh);
  };
  for (const int64_t E : {8, 16, 24}) {
    uint64_t last = 0;
    for (const int64_t T : {40, 80, 160, 320}) {
      const GpuMemoryEstimate e = est(E, T);
      CHECK(e.activations > last);
      CHECK(e.weights == est(E, 2 * T).weights);  // weights do not depend on the frames
      last = e.activations;
    }
    CHECK(est(E + 8, 160).activations > est(E, 160).activations);
    CHECK(est(E + 8, 160).weights > est(E, 160).weights);
    CHECK(est(E, 160, true).caching == est(E, 160).caching + est(E, 160).activations);
  }
  // One motion per optimizer step: the activations of the longest motion, not of all of them.
  TrainingShape sh;
  sh.config = chain_config(8, 1);
  sh.lengths = {{100, 60}};
  const uint64_t both = estimate_gpu_training_memory(sh).activations;
  sh.per_step_motion = true;
  const uint64_t longest = estimate_gpu_training_memory(sh).activations;
  sh.per_step_motion = false;
  sh.lengths = {{100}};
  CHECK(longest == estimate_gpu_training_memory(sh).activations);
  CHECK(both > longest);
}

TEST_CASE("training memory: the GPU estimate covers the caching pool's footprint of the same run", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
#if defined(__SANITIZE_ADDRESS__)
  WARN("skipped under AddressSanitizer: the pool hands cached blocks back to the sanitizer");
  return;
#endif
  if (std::getenv("SKELBLEND_NO_POOL")) {
    WARN("skipped: SKELBLEND_NO_POOL bypasses the pool whose footprint is measured");
    return;
  }
  // Short clips (weights dominate), FiLM, and a longer clip over many stages (activations, several groups).
  const std::vector<std::pair<std::string, std::string>> runs{{"ganimator/Xia/normal.bvh", "stages=2"},
                                                              {"ganimator/Xia/proud.bvh", "cond_type=film"},
                                                              {"cmu-cgspeed-assimp/BVH/01_01.bvh", "stages=7"}};
  for (const auto& [clip, variant] : runs) {
    INFO(clip << " " << variant);
    Options o = Options::preset("quick");
    o.assign(variant);
    o.set("critic_steps", "1");
    o.set("iterations", "2");
    const auto arg = sb::cli::parse_clip_arg(dir + "/" + clip);
    std::vector<MotionData> m = load_training_motions({arg, arg}, o, false);
    const GpuMemoryEstimate e = estimate_gpu_training_memory(training_shape(m, Settings(o)));
    // Everything the run takes from the system from here on: no cached block of earlier work is reused.
    allocator_release_cached(Device::CPU);
    const uint64_t before = allocator_stats(Device::CPU).system_bytes;
    {
      // Two iterations of every group: the second reuses the first's blocks, later groups add theirs.
      Trainer tr(std::move(m), o);
      tr.train(nullptr, nullptr, nullptr);
    }
    const uint64_t used = allocator_stats(Device::CPU).system_bytes - before;
    INFO("estimate " << e.total() << " bytes (weights " << e.weights << ", gradients " << e.gradients
                     << ", activations " << e.activations << ", data " << e.data << ", caching " << e.caching
                     << "), pool footprint " << used);
    CHECK(e.total() >= used);
    CHECK(e.total() <= 3 * used);
  }
}

TEST_CASE("training memory: a CUDA run is refused exactly when its estimate exceeds the free memory", "[model]") {
  TrainingShape sh;
  sh.config = chain_config(16, 3);
  sh.lengths = {{50}, {100}, {200}};
  const GpuMemoryEstimate e = estimate_gpu_training_memory(sh);
  CHECK_NOTHROW(check_gpu_memory(e, e.total(), "cuda:0", "m.skb"));
  const uint64_t mib = (e.total() + (1 << 20) - 1) >> 20;
  CHECK_THROWS_WITH(
      check_gpu_memory(e, e.total() - 1, "NVIDIA Test (cuda:0)", "m.skb"),
      Catch::StartsWith("[train] m.skb: this run needs about " + std::to_string(mib) + " MiB of GPU memory (") &&
          Catch::Contains("but NVIDIA Test (cuda:0) has " + std::to_string(mib) + " MiB free; nothing was trained") &&
          Catch::Contains("--device cpu"));
  CHECK_THROWS_WITH(check_gpu_memory(e, 0, "cuda:0", "m.skb"), Catch::Contains("has 0 MiB free"));
  // The device's free memory comes from the CUDA runtime; a build without it says so.
  size_t free_bytes = 0, total_bytes = 0;
  if (!cuda::compiled())
    CHECK_THROWS_WITH(cuda::memory_info(&free_bytes, &total_bytes), Catch::Contains("has no CUDA build"));
}
