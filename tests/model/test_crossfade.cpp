// The crossfade baseline (model/infer/crossfade.h): a crossfade of a clip with itself is the clip; the root
// path has no jump at the window (its steps stay within the clips' own); a copy of A turned about +Y and
// moved is aligned back onto A (heading and ground position); the spec taken from a map; clear errors.
#include <catch2/catch.hpp>

#include <cmath>

#include "io/clip.h"
#include "io/rotations.h"
#include "model/infer/crossfade.h"
#include "tests/support/data.h"

using namespace sb;
using namespace sb::model;

namespace {
double max_rot_diff(const io::Motion& a, const io::Motion& b, int J, int T) {
  double m = 0;
  for (int t = 0; t < T; ++t)
    for (int j = 0; j < J; ++j) m = std::max(m, (a.rot(t, j, J) - b.rot(t, j, J)).cwiseAbs().maxCoeff());
  return m;
}
double max_pos_diff(const io::Motion& a, const io::Motion& b, int T) {
  double m = 0;
  for (int t = 0; t < T; ++t) m = std::max(m, (a.root_positions[t] - b.root_positions[t]).cwiseAbs().maxCoeff());
  return m;
}
double max_step(const io::Motion& m) {
  double s = 0;
  for (int t = 1; t < m.frames; ++t) {
    const Eigen::Vector3d d = m.root_positions[t] - m.root_positions[t - 1];
    s = std::max(s, std::hypot(d.x(), d.z()));
  }
  return s;
}
}  // namespace

TEST_CASE("crossfade: spec from a map", "[crossfade]") {
  MapContext ctx;
  ctx.motions = 2;
  CrossfadeSpec s = crossfade_from_map(parse_map("0:60,smooth:15,1:60", ctx));
  CHECK(s.at == 60);
  CHECK(s.over == 15);
  CHECK(s.ramp == Transition::smooth);
  CHECK(s.frames == 135);
  s = crossfade_from_map(parse_map("0:40,1:20", ctx));
  CHECK(s.at == 40);
  CHECK(s.over == 0);
  CHECK(s.ramp == Transition::hard);
  CHECK_THROWS_WITH(crossfade_from_map(parse_map("0:40,1:20,0:10", ctx)), Catch::Contains("exactly one switch"));
  CHECK_THROWS_WITH(crossfade_from_map(parse_map("1:40,0:20", ctx)), Catch::Contains("motion 0 and then motion 1"));
  CHECK(std::abs(heading(io::axis_rotation(1, 0.7)) - 0.7) < 1e-12);
}

TEST_CASE("crossfade: of a clip with itself, of a turned copy, and root continuity", "[crossfade][slow]") {
  SB_REQUIRE_DATA(dir);
  const io::Clip a = io::load_clip(dir + "/ganimator/Xia/normal.bvh");
  const io::Clip b = io::load_clip(dir + "/ganimator/Xia/proud.bvh");
  const int J = a.skeleton.num_joints(), T = a.motion.frames;
  CrossfadeSpec spec;
  spec.at = 30;
  spec.over = 20;
  spec.ramp = Transition::smooth;
  spec.frames = T;
  const io::Motion self = crossfade(a.motion, a.motion, J, spec);
  REQUIRE(self.frames == T);
  CHECK(max_rot_diff(self, a.motion, J, T) < 1e-9);
  CHECK(max_pos_diff(self, a.motion, T) < 1e-9);

  // B = A turned by 1.2 rad about +Y and moved 3 m: aligned back onto A at the window start, so the
  // crossfade is A again (heading and ground position both restored).
  io::Motion turned = a.motion;
  const Eigen::Matrix3d Ry = io::axis_rotation(1, 1.2);
  for (int t = 0; t < T; ++t) {
    turned.rot(t, 0, J) = Ry * a.motion.rot(t, 0, J);
    turned.root_positions[t] = Ry * a.motion.root_positions[t] + Eigen::Vector3d(3, 0, -1);
  }
  const io::Motion back = crossfade(a.motion, turned, J, spec);
  CHECK(max_rot_diff(back, a.motion, J, T) < 1e-9);
  CHECK(max_pos_diff(back, a.motion, T) < 1e-9);

  // Two different clips, B from its first frame: no jump, and B's heading carried on from A's.
  spec.b_start = 0;
  spec.frames = 30 + b.motion.frames;
  const io::Motion ab = crossfade(a.motion, b.motion, J, spec);
  CHECK(max_step(ab) <= std::max(max_step(a.motion), max_step(b.motion)) + 1e-9);
  CHECK(std::abs(std::remainder(heading(ab.rot(30 + 20, 0, J)) - heading(a.motion.rot(30, 0, J)) -
                                    (heading(b.motion.rot(20, 0, J)) - heading(b.motion.rot(0, 0, J))),
                                2 * M_PI)) < 1e-9);
  CHECK_THROWS_WITH(crossfade(a.motion, b.motion, J, CrossfadeSpec{30, 20, Transition::ramp, 200, -1}),
                    Catch::Contains("[crossfade] B has 82 frames"));
}
