// Contact labels from joint speeds, exactly SPEC §2 (frame 0 is never in contact). Checked by
// tests/io/test_fk_contacts.cpp.
#include "io/contacts.h"

#include <algorithm>
#include <utility>
#include <vector>

namespace sb::io {

Eigen::MatrixXd contact_labels(const Skeleton& sk, const FkResult& fk) {
  const int nc = sk.num_contacts();
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(nc, fk.frames);
  for (int c = 0; c < nc; ++c) {
    const int j = sk.contacts[c];
    for (int t = 1; t < fk.frames; ++t)
      L(c, t) = (fk.pos(t, j) - fk.pos(t - 1, j)).norm() < sk.contact_threshold ? 1.0 : 0.0;
  }
  return L;
}

Eigen::MatrixXd contact_labels(const Skeleton& sk, const Motion& m) {
  // Frame by frame, two frames of FK at a time: a long clip's labels need no whole-motion FK (96 bytes per
  // joint and frame, the largest allocation `inspect` and `convert` made). Same arithmetic, same labels.
  const int J = sk.num_joints(), nc = sk.num_contacts();
  check_fk_sizes(sk, m);
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(nc, m.frames);
  std::vector<Eigen::Matrix3d> G(J);
  std::vector<Eigen::Vector3d> P(J), prev(J);
  for (int t = 0; t < m.frames; ++t) {
    forward_kinematics_frame(sk, m.rotations.data() + static_cast<size_t>(t) * J, m.root_positions[t], G.data(),
                             P.data());
    if (t > 0)
      for (int c = 0; c < nc; ++c) {
        const int j = sk.contacts[c];
        L(c, t) = (P[j] - prev[j]).norm() < sk.contact_threshold ? 1.0 : 0.0;
      }
    std::swap(P, prev);
  }
  return L;
}

Eigen::MatrixXd contact_labels(const StreamedClip& c, int block) {
  const Skeleton& sk = c.clip.skeleton;
  const int T = c.frames();
  block = std::max(block, 1);
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(sk.num_contacts(), T);
  for (int t0 = 0; t0 < T; t0 += block) {
    const int n = std::min(block, T - t0), ext = t0 > 0 ? 1 : 0;
    const Eigen::MatrixXd b = contact_labels(sk, c.motion(t0 - ext, n + ext));
    L.middleCols(t0, n) = b.rightCols(n);
  }
  return L;
}

}  // namespace sb::io
