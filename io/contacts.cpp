// Contact labels from joint speeds, exactly SPEC §2 (frame 0 is never in contact). Checked by
// tests/io/test_fk_contacts.cpp.
#include "io/contacts.h"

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
  return contact_labels(sk, forward_kinematics(sk, m));
}

}  // namespace sb::io
