// Plain double-precision FK over the kept joints (parents precede children, so one pass suffices).
// Checked by tests/io/test_fk_contacts.cpp.
#include "io/fk.h"

#include "base/check.h"

namespace sb::io {

void forward_kinematics_frame(const Skeleton& sk, const Eigen::Matrix3d* rot, const Eigen::Vector3d& root,
                              Eigen::Matrix3d* G, Eigen::Vector3d* P) {
  const int J = sk.num_joints();
  G[0] = rot[0];
  P[0] = root;
  for (int j = 1; j < J; ++j) {
    const int p = sk.parents[j];
    G[j] = G[p] * rot[j];
    P[j] = P[p] + G[p] * sk.offsets[j];
  }
}

void check_fk_sizes(const Skeleton& sk, const Motion& m) {
  const int J = sk.num_joints();
  SB_CHECK(m.rotations.size() == static_cast<size_t>(m.frames) * J &&
               m.root_positions.size() == static_cast<size_t>(m.frames),
           "[fk] motion holds {} rotations / {} root positions for {} frames x {} joints", m.rotations.size(),
           m.root_positions.size(), m.frames, J);
}

FkResult forward_kinematics(const Skeleton& sk, const Motion& m) {
  check_fk_sizes(sk, m);
  const int J = sk.num_joints();
  FkResult r;
  r.frames = m.frames;
  r.joints = J;
  r.positions.resize(static_cast<size_t>(m.frames) * J);
  r.globals.resize(static_cast<size_t>(m.frames) * J);
  for (int t = 0; t < m.frames; ++t) {
    const size_t b = static_cast<size_t>(t) * J;
    forward_kinematics_frame(sk, m.rotations.data() + b, m.root_positions[t], r.globals.data() + b,
                             r.positions.data() + b);
  }
  return r;
}

Eigen::MatrixXd joint_track(const FkResult& fk, int j) {
  Eigen::MatrixXd p(fk.frames, 3);
  for (int t = 0; t < fk.frames; ++t) p.row(t) = fk.pos(t, j).transpose();
  return p;
}

}  // namespace sb::io
