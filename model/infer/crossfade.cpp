// The crossfade baseline (model/infer/crossfade.h).
#include "model/infer/crossfade.h"

#include <cmath>

#include "base/check.h"
#include "io/rotations.h"

namespace sb::model {

CrossfadeSpec crossfade_from_map(const IdMap& map) {
  SB_CHECK(!map.from_weights() && map.motions >= 2 && map.switches.size() == 1 && map.switches[0].from == 0 &&
               map.switches[0].to == 1 && map.dominant(0) == 0,
           "[crossfade] the map '{}' must play motion 0 and then motion 1 with exactly one switch",
           map.from_weights() ? std::string("(weights)") : map.to_string());
  const MapSwitch& s = map.switches[0];
  CrossfadeSpec c;
  c.frames = map.frames;
  if (s.kind == Transition::ramp || s.kind == Transition::smooth) {
    c.at = s.start;
    c.over = s.frames;
    c.ramp = s.kind;
  } else {
    c.at = static_cast<int64_t>(std::llround(s.at));
    c.over = 0;
    c.ramp = Transition::hard;
  }
  return c;
}

double heading(const Eigen::Matrix3d& R) {
  const Eigen::Vector3d f = R * Eigen::Vector3d::UnitZ();
  if (std::hypot(f.x(), f.z()) > 1e-6) return std::atan2(f.x(), f.z());
  const Eigen::Vector3d x = R * Eigen::Vector3d::UnitX();  // R_y(psi) e_x = (cos psi, 0, -sin psi)
  return std::atan2(-x.z(), x.x());
}

io::Motion crossfade(const io::Motion& a, const io::Motion& b, int joints, const CrossfadeSpec& spec) {
  const int64_t s = spec.at, r = spec.over, T = spec.frames, b0 = spec.b_start < 0 ? s : spec.b_start;
  SB_CHECK(T >= 1 && s >= 0 && r >= 0 && s + r <= T, "[crossfade] window [{}, {}) does not fit an output of {} frames",
           s, s + r, T);
  SB_CHECK(static_cast<int64_t>(a.rotations.size()) == static_cast<int64_t>(a.frames) * joints &&
               static_cast<int64_t>(b.rotations.size()) == static_cast<int64_t>(b.frames) * joints,
           "[crossfade] the clips do not have {} joints", joints);
  SB_CHECK(a.frames > s && a.frames >= s + r, "[crossfade] A has {} frames; a window [{}, {}) needs {}", a.frames, s,
           s + r, std::max(s + 1, s + r));
  SB_CHECK(b0 >= 0 && b.frames >= b0 + (T - s),
           "[crossfade] B has {} frames; starting at B frame {} for the {} output frames from {} needs {}", b.frames,
           b0, T - s, s, b0 + (T - s));
  SB_CHECK(std::abs(a.frame_time - b.frame_time) < 1e-9, "[crossfade] frame times differ: {} vs {} s", a.frame_time,
           b.frame_time);
  // B aligned to A at the window start: heading about +Y and ground position.
  const double dpsi = heading(a.rot(static_cast<int>(s), 0, joints)) - heading(b.rot(static_cast<int>(b0), 0, joints));
  const Eigen::Matrix3d Ry = io::axis_rotation(1, dpsi);
  const Eigen::Vector3d pa = a.root_positions[s], pb = b.root_positions[b0];
  auto b_pos = [&](int64_t tau) {
    Eigen::Vector3d p = Ry * (b.root_positions[tau] - pb);
    return Eigen::Vector3d(p.x() + pa.x(), b.root_positions[tau].y(), p.z() + pa.z());
  };
  auto b_rot = [&](int64_t tau, int j) -> Eigen::Matrix3d {
    const Eigen::Matrix3d& R = b.rot(static_cast<int>(tau), j, joints);
    return j == 0 ? Eigen::Matrix3d(Ry * R) : R;
  };
  auto weight = [&](int64_t t) {
    if (t < s) return 0.0;
    if (t >= s + r) return 1.0;
    return transition_curve(spec.ramp, (static_cast<double>(t - s) + 0.5) / static_cast<double>(r));
  };
  // Per-frame ground velocity of each clip (the first frame takes the second's, as the features do).
  auto vel_a = [&](int64_t t) {
    if (a.frames < 2) return Eigen::Vector3d(Eigen::Vector3d::Zero());
    const int64_t u = std::max<int64_t>(t, 1);
    return Eigen::Vector3d(a.root_positions[u] - a.root_positions[u - 1]);
  };
  auto vel_b = [&](int64_t tau) {
    if (b.frames < 2) return Eigen::Vector3d(Eigen::Vector3d::Zero());
    const int64_t u = std::max<int64_t>(tau, 1);
    return Eigen::Vector3d(b_pos(u) - b_pos(u - 1));
  };
  io::Motion out;
  out.frame_time = a.frame_time;
  out.frames = static_cast<int>(T);
  out.rotations.resize(static_cast<size_t>(T) * joints);
  out.root_positions.resize(static_cast<size_t>(T));
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  for (int64_t t = 0; t < T; ++t) {
    const double w = weight(t);
    const int64_t tau = b0 + (t - s);  // B's frame (used where w > 0, so tau >= b0)
    for (int j = 0; j < joints; ++j) {
      Eigen::Matrix3d R;
      if (w <= 0)
        R = a.rot(static_cast<int>(t), j, joints);
      else if (w >= 1)
        R = b_rot(tau, j);
      else
        R = io::slerp_shortest(a.rot(static_cast<int>(t), j, joints), b_rot(tau, j), w);
      out.rot(static_cast<int>(t), j, joints) = R;
    }
    if (w <= 0) {
      x = a.root_positions[t];  // A as it is before the window
    } else {
      const Eigen::Vector3d v = w >= 1 ? vel_b(tau) : Eigen::Vector3d((1 - w) * vel_a(t) + w * vel_b(tau));
      const double y =
          w >= 1 ? b.root_positions[tau].y() : (1 - w) * a.root_positions[t].y() + w * b.root_positions[tau].y();
      x = t == 0 ? b_pos(tau) : Eigen::Vector3d(x + v);
      x.y() = y;
    }
    out.root_positions[t] = x;
  }
  return out;
}

}  // namespace sb::model
