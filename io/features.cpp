// Feature encoding/decoding of SPEC §2; the decode is the exact inverse of the encode up to rounding.
// Checked by tests/io/test_features.cpp.
#include "io/features.h"

#include "base/check.h"

namespace sb::io {

Eigen::MatrixXd encode_features(const Skeleton& sk, const Motion& m, const Eigen::MatrixXd& contacts, Rot6d layout) {
  const int J = sk.num_joints(), nc = sk.num_contacts(), T = m.frames;
  SB_CHECK(contacts.rows() == nc && contacts.cols() == T, "[features] contacts are {}x{}, expected {}x{}",
           contacts.rows(), contacts.cols(), nc, T);
  Eigen::MatrixXd F = Eigen::MatrixXd::Zero(sk.num_channels(), T);
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < J; ++j) F.block<6, 1>(6 * j, t) = matrix_to_6d(m.rot(t, j, J), layout);
    for (int c = 0; c < nc; ++c) F(6 * (J + c), t) = contacts(c, t);
    const int r = 6 * (J + nc);
    const Eigen::Vector3d& p = m.root_positions[t];
    if (t > 0) {
      F(r, t) = p.x() - m.root_positions[t - 1].x();
      F(r + 2, t) = p.z() - m.root_positions[t - 1].z();
    }
    F(r + 1, t) = p.y();
  }
  const int r = 6 * (J + nc);
  if (T > 1) {  // dx_0 := dx_1 (a one-frame clip has no velocity)
    F(r, 0) = F(r, 1);
    F(r + 2, 0) = F(r + 2, 1);
  }
  return F;
}

Eigen::Vector2d begin_position(const Motion& m) {
  SB_CHECK(m.frames > 0, "[features] empty motion has no begin position");
  return {m.root_positions[0].x(), m.root_positions[0].z()};
}

DecodedMotion decode_features(const Skeleton& sk, const Eigen::MatrixXd& F, const Eigen::Vector2d& begin,
                              double frame_time, Rot6d layout) {
  const int J = sk.num_joints(), nc = sk.num_contacts(), T = static_cast<int>(F.cols());
  SB_CHECK(F.rows() == sk.num_channels(), "[features] {} channels, the skeleton needs C = 6 x {} = {}", F.rows(),
           sk.num_entities(), sk.num_channels());
  DecodedMotion d;
  Motion& m = d.motion;
  m.frame_time = frame_time;
  m.frames = T;
  m.rotations.resize(static_cast<size_t>(T) * J);
  m.root_positions.resize(T);
  d.contacts.resize(nc, T);
  const int r = 6 * (J + nc);
  double x = begin.x(), z = begin.y();
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < J; ++j) m.rot(t, j, J) = sixd_to_matrix(F.block<6, 1>(6 * j, t), layout);
    for (int c = 0; c < nc; ++c) d.contacts(c, t) = F(6 * (J + c), t);
    if (t > 0) {
      x += F(r, t);
      z += F(r + 2, t);
    }
    m.root_positions[t] = Eigen::Vector3d(x, F(r + 1, t), z);
  }
  return d;
}

}  // namespace sb::io
