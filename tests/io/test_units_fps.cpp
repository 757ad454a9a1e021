// Units (SPEC §2: family scale if the hip height is plausible, else the height rule; ganimator rule;
// explicit factor) and frame rates (auto strides and interpolation, ganimator halving, native), trimming.
#include <catch2/catch.hpp>
#include <sstream>

#include "io/bvh.h"
#include "io/clip.h"
#include "io/frame_rate.h"
#include "io/units.h"
#include "support/data.h"

using namespace sb::io;

TEST_CASE("io units: height rule thresholds and the plausibility check", "[io]") {
  CHECK(height_rule_scale(90) == 0.01);
  CHECK(height_rule_scale(20.0001) == 0.01);
  CHECK(height_rule_scale(20) == 0.056444);
  CHECK(height_rule_scale(5.0001) == 0.056444);
  CHECK(height_rule_scale(5) == 1.0);
  CHECK(height_rule_scale(0.9) == 1.0);
  // a Mixamo rig in metres (h = 0.95): the family's 0.01 would give 9.5 mm -> height rule, x1, warned
  const UnitDecision d = decide_unit_scale("auto", "mixamo24", 0.01, 0.95, 1.0);
  CHECK(d.scale == 1.0);
  CHECK_THAT(d.warning, Catch::Contains("outside 0.3-3 m"));
  CHECK(decide_unit_scale("auto", "mixamo24", 0.01, 95, 100).scale == 0.01);
  CHECK(decide_unit_scale("auto", "mixamo24", 0.01, 95, 100).warning.empty());
  CHECK(decide_unit_scale("ganimator", "mixamo24", 0.01, 95, 100).scale == 0.01);
  CHECK(decide_unit_scale("ganimator", "cmu31", 0.056444, 16, 0).scale == Approx(0.14));
  CHECK(decide_unit_scale("0.025", "generic", 0, 16, 0).scale == 0.025);
  CHECK_THROWS_WITH(decide_unit_scale("-1", "generic", 0, 16, 0), Catch::Contains("positive factor"));
  CHECK(median({3, 1, 2}) == 2);
  CHECK(median({4, 1, 2, 3}) == 2.5);
}

TEST_CASE("io units: a Mixamo file rescaled to metres stays in metres", "[io]") {
  SB_REQUIRE_DATA(dir);
  BvhData b = read_bvh(dir + "/ganimator-pr17/Walking/walking.bvh");
  const Clip cm = clip_from_bvh(b);
  // scale every length (offsets, End Sites, position channels) by 0.01: the same rig exported in metres
  for (auto& j : b.skeleton.joints) {
    j.offset *= 0.01;
    for (auto& e : j.end_sites) e *= 0.01;
  }
  for (int t = 0; t < b.frames; ++t)
    for (const auto& j : b.skeleton.joints)
      for (size_t k = 0; k < j.channels.size(); ++k)
        if (!is_rotation(j.channels[k])) b.frame(t)[j.first_channel + k] *= 0.01;
  const Clip m = clip_from_bvh(b);
  CHECK(m.skeleton.family == "mixamo24");
  CHECK(m.unit_scale == 1.0);
  CHECK(m.hip_height_m == Approx(cm.hip_height_m).epsilon(1e-9));
  bool warned = false;
  for (const auto& w : m.warnings) warned |= w.find("[units]") != std::string::npos;
  CHECK(warned);
  LoadOptions o;
  o.unit_scale = "0.5";
  CHECK(clip_from_bvh(b, o).unit_scale == 0.5);
}

TEST_CASE("io fps: plans for 30/60/120/100 fps under auto, ganimator and native", "[io]") {
  // auto: exact strides, ceil(N/n) frames
  FramePlan p = plan_frame_rate(326, 0.008333, FpsMode::automatic);
  CHECK(p.frames() == 82);
  CHECK(p.i0[1] == 4);
  CHECK(p.w[1] == 0.0);
  CHECK(p.frame_time == Approx(1.0 / 30));
  CHECK(plan_frame_rate(1295, 0.016667, FpsMode::automatic).frames() == 648);
  CHECK(plan_frame_rate(31, 0.033333, FpsMode::automatic).frames() == 31);
  // 100 fps: t_m = m/30, u = m * 10/3: frames floor(u), floor(u)+1
  p = plan_frame_rate(3069, 0.01, FpsMode::automatic);
  CHECK(p.frames() == 921);
  CHECK(p.i0[1] == 3);
  CHECK(p.w[1] == Approx(1.0 / 3));
  CHECK(p.i0[3] == 10);
  CHECK(p.w[3] == Approx(0.0).margin(1e-9));
  CHECK(p.i1.back() <= 3068);
  // ganimator: 120 -> 30 (two halvings), 100 -> 50, 60 -> 30, 30 unchanged
  p = plan_frame_rate(360, 0.008333, FpsMode::ganimator);
  CHECK(p.frames() == 90);
  CHECK(p.frame_time == Approx(0.033332));
  p = plan_frame_rate(3069, 0.01, FpsMode::ganimator);
  CHECK(p.frames() == 1535);
  CHECK(p.frame_time == Approx(0.02));
  CHECK(plan_frame_rate(100, 0.0333, FpsMode::ganimator).frames() == 100);
  p = plan_frame_rate(100, 0.01, FpsMode::native);
  CHECK(p.frames() == 100);
  CHECK(p.frame_time == 0.01);
}

TEST_CASE("io fps: interpolation is linear for the root and slerp for rotations", "[io]") {
  Motion m;
  m.frame_time = 0.01;
  m.frames = 4;
  for (int t = 0; t < 4; ++t) {
    m.rotations.push_back(axis_rotation(1, 0.3 * t));
    m.root_positions.push_back(Eigen::Vector3d(t, 2 * t, 0));
  }
  const Motion o = apply_frame_plan(m, 1, plan_frame_rate(4, 0.01, FpsMode::automatic));
  REQUIRE(o.frames == 1);                                             // floor(3 * 0.01 * 30) = 0 -> only t = 0
  const FramePlan p = plan_frame_rate(31, 0.01, FpsMode::automatic);  // 0.3 s -> m = 0..9
  CHECK(p.frames() == 10);
  Motion big;
  big.frame_time = 0.01;
  big.frames = 31;
  for (int t = 0; t < 31; ++t) {
    big.rotations.push_back(axis_rotation(1, 0.05 * t));
    big.root_positions.push_back(Eigen::Vector3d(0.1 * t, 1, 0));
  }
  const Motion r = apply_frame_plan(big, 1, p);
  for (int k = 0; k < r.frames; ++k) {
    const double u = k / 30.0 / 0.01;
    CHECK(r.root_positions[k].x() == Approx(0.1 * u));
    CHECK((r.rotations[k] - axis_rotation(1, 0.05 * u)).norm() < 1e-9);
  }
}

TEST_CASE("io fps: trimming by time", "[io]") {
  SB_REQUIRE_DATA(dir);
  LoadOptions o;
  o.from_s = 0.5;
  o.to_s = 1.5;
  const Clip c = load_clip(dir + "/ganimator/Xia/normal.bvh", o);  // 120 fps: frames 60..180 -> 121 -> /4
  CHECK(c.source_frames == 121);
  CHECK(c.motion.frames == 31);
  const Clip full = load_clip(dir + "/ganimator/Xia/normal.bvh");
  CHECK((c.motion.root_positions[0] - full.motion.root_positions[15]).norm() < 1e-12);
  o.from_s = 2.0;
  o.to_s = 1.0;
  CHECK_THROWS_WITH(load_clip(dir + "/ganimator/Xia/normal.bvh", o), Catch::Contains("leave no frame"));
  o.from_s = 100.0;
  o.to_s.reset();
  CHECK_THROWS_WITH(load_clip(dir + "/ganimator/Xia/normal.bvh", o), Catch::Contains("past the end"));
}
