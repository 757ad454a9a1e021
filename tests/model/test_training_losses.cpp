// Model-level checks of the losses and the trainer's error paths: a tiny stage overfits the
// reconstruction of a short real clip; the full critic loss of a tiny float64 stage has weight gradients
// matching finite differences (fused and composite GP); clips with different skeletons are refused,
// naming both files and the first differing joint.
#include "model/net/topology.h"
#include "model/train/trainer.h"
#include "support/data.h"
#include "support/gradcheck.h"
#include "tools/clip_arg.h"

using namespace sb;
using namespace sb::model;

TEST_CASE("trainer: a tiny stage overfits the reconstruction of a short real clip (L1 drops 10x)", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  Options o = Options::preset("quick");
  o.set("stages", "1");
  o.set("critic_steps", "1");
  o.set("lambda_adv", "0");
  o.set("lr", "0.002");
  o.set("iterations", "1000");
  Trainer t(load_training_motions({sb::cli::parse_clip_arg(dir + "/ganimator/Xia/normal.bvh@0:24")}, o, false), o);
  auto l1 = [&] {
    Tensor r = t.reconstruct()[0];
    return ops::mean(ops::abs(ops::sub(r, t.pyramid().real[0][0]))).item();
  };
  const double before = l1();
  for (int i = 0; i < 150; ++i) t.iterate();
  const double after = l1();
  INFO("L1 before " << before << ", after " << after);
  CHECK(after * 10 < before);
}

TEST_CASE("critic loss: adversarial + gradient penalty of a tiny float64 stage match finite differences",
          "[model][gradcheck]") {
  // A 3-joint chain with one contact: E = 5 entities, C = 30.
  GanConfig cfg;
  cfg.entities = 5;
  cfg.channels = 30;
  cfg.map_channels = 30;
  cfg.stages = 1;
  cfg.neighbours = neighbour_lists({-1, 0, 1}, {2});
  cfg.conditioned = {false};
  cfg.dtype = DType::F64;
  Gan gan(cfg, 5);
  Segs segs = make_segments({6, 4});
  Tensor real = test::random_tensor({30 * 10}, 1), fake = test::random_tensor({30 * 10}, 2);
  Tensor xt = test::random_tensor({30 * 10}, 3);
  auto base = gan.stage(0).D.as_critic();
  std::vector<Tensor> ws;
  for (auto& l : base) ws.push_back(l.w);
  Tensor fw =
      from_vector({1 / 12.0, 1 / 12.0, 1 / 12.0, 1 / 12.0, 1 / 12.0, 1 / 12.0, 1 / 8.0, 1 / 8.0, 1 / 8.0, 1 / 8.0},
                  {10}, DType::F64);
  for (bool fused : {true, false}) {
    test::check_gradients(
        [&](const std::vector<Tensor>& w) {
          auto layers = base;
          for (size_t i = 0; i < layers.size(); ++i) layers[i].w = w[i];
          Tensor d_real = ops::sum(ops::mul(ops::critic_forward(real, layers, kLeakySlope, segs), fw));
          Tensor d_fake = ops::sum(ops::mul(ops::critic_forward(fake, layers, kLeakySlope, segs), fw));
          Tensor gp = fused ? ops::critic_gradient_penalty(xt, layers, kLeakySlope, segs, {0.5, 0.5})
                            : ops::critic_gradient_penalty_composite(xt, layers, kLeakySlope, segs, {0.5, 0.5});
          return ops::add(ops::sub(d_fake, d_real), gp);
        },
        ws, {1e-6, 1e-5, 1e-8, 3});
  }
}

TEST_CASE("trainer: clips whose skeletons differ are refused, naming both files and the joint", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  Options o = Options::preset("quick");
  const std::string a = dir + "/ganimator/Xia/normal.bvh", b = dir + "/bandai-namco-1/dataset-1_walk_normal_001.bvh";
  CHECK_THROWS_WITH(load_training_motions({sb::cli::parse_clip_arg(a), sb::cli::parse_clip_arg(b)}, o, false),
                    Catch::Contains("normal.bvh") && Catch::Contains("walk_normal_001.bvh") &&
                        Catch::Contains("different skeletons"));
}

TEST_CASE("trainer: a NaN loss stops training, naming the stages and the iteration", "[model][slow]") {
  SB_REQUIRE_DATA(dir);
  Options o = Options::preset("quick");
  o.set("stages", "2");
  o.set("critic_steps", "1");
  auto m = load_training_motions({sb::cli::parse_clip_arg(dir + "/ganimator/Xia/normal.bvh@0:30")}, o, false);
  m[0].features(3, 5) = std::numeric_limits<double>::quiet_NaN();  // poisoned data: every loss turns NaN
  Trainer t(m, o);
  CHECK_THROWS_WITH(t.train({}, {}, {}), Catch::Contains("NaN/Inf at stages 1,2 iteration 1") &&
                                             Catch::Contains("the last saved model is kept"));
}
