// Plain double-precision FK over the kept joints (parents precede children, so one pass suffices).
// Checked by tests/io/test_fk_contacts.cpp.
#include "io/fk.h"

#include "kernels/check.h"

namespace sb::io {

namespace {

void check_sizes(const Skeleton& sk, const Motion& m) {
  const int J = sk.num_joints();
  SB_CHECK(m.rotations.size() == static_cast<size_t>(m.frames) * J &&
               m.root_positions.size() == static_cast<size_t>(m.frames),
           "[fk] motion holds {} rotations / {} root positions for {} frames x {} joints", m.rotations.size(),
           m.root_positions.size(), m.frames, J);
}

void frame_into(const Skeleton& sk, const Motion& m, int t, Eigen::Matrix3d* G, Eigen::Vector3d* P) {
  const int J = sk.num_joints();
  const size_t b = static_cast<size_t>(t) * J;
  G[0] = m.rotations[b];
  P[0] = m.root_positions[t];
  for (int j = 1; j < J; ++j) {
    const int p = sk.parents[j];
    G[j] = G[p] * m.rotations[b + j];
    P[j] = P[p] + G[p] * sk.offsets[j];
  }
}

}  // namespace

FkResult forward_kinematics(const Skeleton& sk, const Motion& m) {
  check_sizes(sk, m);
  const int J = sk.num_joints();
  FkResult r;
  r.frames = m.frames;
  r.joints = J;
  r.positions.resize(static_cast<size_t>(m.frames) * J);
  r.globals.resize(static_cast<size_t>(m.frames) * J);
  for (int t = 0; t < m.frames; ++t) {
    const size_t b = static_cast<size_t>(t) * J;
    frame_into(sk, m, t, r.globals.data() + b, r.positions.data() + b);
  }
  return r;
}

void forward_kinematics_frame(const Skeleton& sk, const Motion& m, int t, Eigen::Matrix3d* globals,
                              Eigen::Vector3d* positions) {
  check_sizes(sk, m);
  SB_CHECK(t >= 0 && t < m.frames, "[fk] frame {} of {}", t, m.frames);
  frame_into(sk, m, t, globals, positions);
}

}  // namespace sb::io
