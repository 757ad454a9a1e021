// The crossfade baseline (issue 9, docs/evaluation.md "Crossfade"): the classic animation-engine blend
// made fair to the model. B's root position and heading (yaw about +Y) are aligned to A's at the window
// start; inside the window [at, at + over) every local rotation (the root's global one included) is slerped
// from A to the aligned B with the map's ramp shape (linear u or smoothstep 3u^2 - 2u^3, u = (t - at +
// 0.5)/over); the root's horizontal velocity is blended the same way and integrated, its height blended
// directly. B plays on the output's clock by default (B's frame t at output frame t), so a crossfade of a
// clip with itself is the clip. Checked by tests/model/test_crossfade.cpp.
#pragma once
#include <cstdint>

#include "io/motion.h"
#include "model/infer/idmap.h"

namespace sb::model {

struct CrossfadeSpec {
  int64_t at = 0, over = 0;            // window start and width (frames); over = 0: a hard switch at `at`
  Transition ramp = Transition::ramp;  // ramp (linear) or smooth; hard when over = 0
  int64_t frames = 0;                  // output length
  int64_t b_start = -1;                // B's frame at the window start (-1: `at`, the output's clock)
};

// The spec of a two-segment map A -> B: `at` and `over` from its one transition (s, r; a hard switch at b
// gives at = b, over = 0), its ramp shape and its length; anything else is an error naming the map.
CrossfadeSpec crossfade_from_map(const IdMap& map);

// Heading (yaw about +Y, radians) of a root rotation: the angle of its forward axis R·(0,0,1) in the
// ground plane (its x axis when the forward axis is vertical).
double heading(const Eigen::Matrix3d& R);

// A and B must be motions of one skeleton with `joints` joints; errors say which clip is too short.
io::Motion crossfade(const io::Motion& a, const io::Motion& b, int joints, const CrossfadeSpec& spec);

}  // namespace sb::model
