// GPU inference through the embedding API (docs/api.md "GPU"): a handle opened on SB_DEVICE_CUDA gives the
// CPU handle's motion for the same model, map and seed within float32 rounding, and its own bytes again
// for the same request, serial or from 4 threads at once on the one handle. Two synthetic models (no
// shared data needed): the trust tests' tiny model (SPADE on stage 1) and one with batch-normalised FiLM
// before the block on every stage (the running statistics path), each with stage-1 and all-stage noise.
//
// Tolerances: the generator's float32 sums run in another order on the GPU (a relative 1e-6 per conv,
// growing through the stages): its raw output (the features) within 1e-4 relative, norm-wise (rel_error
// in tests/support/cuda.h). The rotations are the features' 6D pairs orthonormalised, which amplifies an
// error where a pair is nearly parallel (an untrained network makes a few such): the angle between the
// CPU and the GPU rotation of each joint and frame is at most 1e-4 rad in the median and 1e-3 rad at the
// 99th percentile; the root trajectory and the contact channel within 1e-3 relative (norm-wise).
// Tag [cuda]: skipped without a GPU (SKELBLEND_REQUIRE_GPU=1 on the GPU machine makes that a failure).
#include <algorithm>
#include <thread>

#include "api/session.h"
#include "skelblend/skelblend.h"
#include "skelblend/skelblend.hpp"
#include "support/cuda.h"
#include "support/model_edit.h"

using namespace sb;

namespace {

// The tiny model with every conditioned-stage option changed: FiLM, batch statistics, before the block.
const std::string& batch_film_model() {
  static const std::string path = [] {
    const test::TinyModelFile& f = test::tiny_model_file();
    model::Options o = test::tiny_options();
    o.set("cond_stages", "all");
    o.set("cond_type", "film");
    o.set("cond_norm", "batch");
    o.set("cond_position", "before_block");
    model::Trainer tr(test::tiny_motions(f, o), o);
    tr.train({}, {}, {});  // updates the running statistics, so they are not the initial 0 / 1
    const std::string p = f.dir + "/batch_film.skb";
    model::save_model(p, tr);
    return p;
  }();
  return path;
}

// The angle (rad) between the rotations of each pair of unit quaternions (w, x, y, z), sorted.
std::vector<double> rotation_angles(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  std::vector<double> out;
  for (size_t i = 0; i + 3 < a.size(); i += 4) {
    double dot = 0;
    for (size_t c = 0; c < 4; ++c) dot += a[i + c] * b[i + c];
    // |dot|: q and -q are the same rotation; a NaN stays NaN and sorts to no bound.
    out.push_back(std::isfinite(dot) ? 2.0 * std::acos(std::min(1.0, std::abs(dot))) : 1e9);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// The raw generator motion of a GPU result against the CPU one.
void check_parity(const skelblend::Result& gpu, const skelblend::Result& cpu) {
  REQUIRE(gpu.frames() == cpu.frames());
  REQUIRE(gpu.joints() == cpu.joints());
  CHECK(gpu.skeleton_motion() == cpu.skeleton_motion());
  const std::vector<double> ang =
      rotation_angles(gpu.quaternions(skelblend::Pose::raw), cpu.quaternions(skelblend::Pose::raw));
  REQUIRE(!ang.empty());
  const double median = ang[ang.size() / 2], p99 = ang[ang.size() * 99 / 100];
  INFO("rotation angle CPU vs GPU: median " << median << " rad, 99th percentile " << p99 << ", largest " << ang.back()
                                            << " (tolerances 1e-4, 1e-3)");
  CHECK(median <= 1e-4);
  CHECK(p99 <= 1e-3);
  SB_REQUIRE_PARITY(gpu.root_positions(skelblend::Pose::raw), cpu.root_positions(skelblend::Pose::raw), 1e-3);
  if (!cpu.contacts().empty()) SB_REQUIRE_PARITY(gpu.contacts(), cpu.contacts(), 1e-3);
}

std::vector<double> flat(const Eigen::MatrixXd& m) { return std::vector<double>(m.data(), m.data() + m.size()); }

skelblend::Model open_on(const std::string& path, skelblend::Device d, const std::vector<std::string>& settings) {
  skelblend::OpenOptions o;
  o.device = d;
  o.settings = settings;
  return skelblend::Model::open(path, o);
}

std::string blend_bvh(const sb_model* m, const std::string& map, uint64_t seed, sb_status* status) {
  sb_result* r = nullptr;
  *status = sb_blend(m, map.c_str(), seed, &r);
  if (*status != SB_OK) return sb_last_error();
  size_t n = 0;
  sb_result_text(r, SB_TEXT_BVH, nullptr, 0, &n);
  std::string text(n + 1, '\0');
  *status = sb_result_text(r, SB_TEXT_BVH, &text[0], text.size(), &n);
  text.resize(n);
  sb_result_free(r);
  return text;
}

}  // namespace

TEST_CASE("cuda api: a CUDA handle gives the CPU handle's motion within float32 rounding", "[cuda][api]") {
  SB_REQUIRE_CUDA();
  for (const std::string& path : {test::tiny_model_file().path, batch_film_model()}) {
    for (const char* noise : {"infer_noise=stage1", "infer_noise=all_stages"}) {
      INFO(path << ", " << noise);
      const std::vector<std::string> settings{noise, "foot_fix_iters=10"};
      const skelblend::Model cpu = open_on(path, skelblend::Device::cpu, settings);
      const skelblend::Model gpu = open_on(path, skelblend::Device::cuda, settings);
      CHECK(gpu.device() == skelblend::Device::cuda);
      CHECK(gpu.id() == cpu.id());
      {
        INFO("blend");
        check_parity(gpu.blend("0:40,smooth:12,1:30", 9), cpu.blend("0:40,smooth:12,1:30", 9));
      }
      {
        INFO("generate");
        check_parity(gpu.generate(1, 50, 4), cpu.generate(1, 50, 4));
      }
      {
        INFO("reconstruct");
        check_parity(gpu.reconstruct(0), cpu.reconstruct(0));
      }
      {
        INFO("blend_weights");
        std::vector<double> w;
        for (int t = 0; t < 45; ++t) w.insert(w.end(), {1.0 - t / 44.0, t / 44.0});
        check_parity(gpu.blend_weights(w, 45, 2), cpu.blend_weights(w, 45, 2));
      }
      // The generator's own output, below the public API.
      const auto om_cpu = api::open_model("test", path, settings, Device::CPU);
      const auto om_gpu = api::open_model("test", path, settings, Device::CUDA);
      CHECK(om_gpu->model.gan.device() == Device::CUDA);
      SB_REQUIRE_PARITY(flat(api::blend(*om_gpu, "0:40,smooth:12,1:30", 9)->sample.features),
                        flat(api::blend(*om_cpu, "0:40,smooth:12,1:30", 9)->sample.features), 1e-4);
      SB_REQUIRE_PARITY(flat(api::reconstruct(*om_gpu, 1)->sample.features),
                        flat(api::reconstruct(*om_cpu, 1)->sample.features), 1e-4);
      // The same request twice on the GPU: the same bytes (the foot-fixed BVH included).
      CHECK(gpu.blend("1:30,ramp:8,0:30", 5).bvh() == gpu.blend("1:30,ramp:8,0:30", 5).bvh());
    }
  }
}

TEST_CASE("cuda api: 4 threads on one CUDA handle = 4 serial requests", "[cuda][api]") {
  SB_REQUIRE_CUDA();
  const char* settings[] = {"foot_fix_iters=10", "infer_noise=all_stages"};
  sb_model* m = nullptr;
  REQUIRE(sb_model_open(batch_film_model().c_str(), SB_DEVICE_CUDA, settings, 2, &m) == SB_OK);
  sb_device dev = SB_DEVICE_CPU;
  REQUIRE(sb_model_device(m, &dev) == SB_OK);
  CHECK(dev == SB_DEVICE_CUDA);
  constexpr int kThreads = 4, kRounds = 3;  // each thread several requests, so they overlap
  auto map_of = [](int i) {
    return std::to_string(i % 2) + ":" + std::to_string(20 + 3 * i) + ",smooth:6," + std::to_string(1 - i % 2) + ":25";
  };
  std::vector<std::string> serial(kThreads);
  std::vector<sb_status> ss(kThreads);
  for (int i = 0; i < kThreads; ++i) serial[i] = blend_bvh(m, map_of(i), 40 + i, &ss[i]);
  std::vector<std::vector<std::string>> parallel(kThreads, std::vector<std::string>(kRounds));
  std::vector<std::vector<sb_status>> ps(kThreads, std::vector<sb_status>(kRounds, SB_ERR_INTERNAL));
  std::vector<std::thread> threads;
  for (int i = 0; i < kThreads; ++i)
    threads.emplace_back([&, i] {
      for (int r = 0; r < kRounds; ++r) parallel[i][r] = blend_bvh(m, map_of(i), 40 + i, &ps[i][r]);
    });
  for (auto& t : threads) t.join();
  for (int i = 0; i < kThreads; ++i)
    for (int r = 0; r < kRounds; ++r) {
      INFO("thread " << i << ", round " << r << ": " << map_of(i));
      REQUIRE(ss[i] == SB_OK);
      CHECK(ps[i][r] == SB_OK);
      CHECK(parallel[i][r] == serial[i]);
    }
  CHECK(serial[0] != serial[2]);  // different seeds: the comparison is not between identical texts
  sb_model_close(m);
}
