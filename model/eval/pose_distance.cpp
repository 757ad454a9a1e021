// Pose distance in body heights (model/eval/pose_distance.h).
#include "model/eval/pose_distance.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "base/check.h"
#include "model/infer/crossfade.h"

namespace sb::model {

double body_height(const io::Skeleton& sk) {
  const int J = sk.num_joints();
  SB_CHECK(J >= 1 && static_cast<int>(sk.offsets.size()) == J && static_cast<int>(sk.parents.size()) == J,
           "[pose] the skeleton holds {} offsets and {} parents for {} joints", sk.offsets.size(), sk.parents.size(),
           J);
  std::vector<Eigen::Vector3d> p(J, Eigen::Vector3d::Zero());
  for (int j = 1; j < J; ++j) {
    SB_CHECK(sk.parents[j] >= 0 && sk.parents[j] < j, "[pose] joint {} has parent {}; expected a lower index", j,
             sk.parents[j]);
    p[j] = p[sk.parents[j]] + sk.offsets[j];
  }
  Eigen::Vector3d lo = p[0], hi = p[0];
  for (const auto& q : p) lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
  const Eigen::Vector3d ext = hi - lo;
  // A rest pose much flatter than it is long (an animal lying along its body) is measured by its length.
  const double h = ext.y() >= 0.25 * ext.maxCoeff() ? ext.y() : ext.maxCoeff();
  return std::max(h, 1e-3);
}

Eigen::MatrixXd pose_frames(const io::FkResult& fk, double height) {
  SB_CHECK(height > 0 && std::isfinite(height), "[pose] expected a body height > 0, got {}", height);
  const int J = fk.joints, T = fk.frames;
  Eigen::MatrixXd out(3 * J, T);
  for (int t = 0; t < T; ++t) {
    const size_t r = static_cast<size_t>(t) * J;
    const double psi = heading(fk.globals[r]);
    // R_y(-psi): the root's forward axis onto +Z.
    const double c = std::cos(psi), s = std::sin(psi);
    const Eigen::Vector3d root = fk.positions[r];
    for (int j = 0; j < J; ++j) {
      const Eigen::Vector3d d = fk.positions[r + j] - root;
      out(3 * j, t) = (c * d.x() - s * d.z()) / height;
      out(3 * j + 1, t) = d.y() / height;
      out(3 * j + 2, t) = (s * d.x() + c * d.z()) / height;
    }
  }
  return out;
}

double pose_distance(const Eigen::MatrixXd& a, int i, const Eigen::MatrixXd& b, int u) {
  const int J = static_cast<int>(a.rows() / 3);
  double sum = 0;
  for (int j = 0; j < J; ++j) sum += (a.block<3, 1>(3 * j, i) - b.block<3, 1>(3 * j, u)).norm();
  return J > 0 ? sum / J : 0.0;
}

NearestPoses nearest_poses(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  SB_CHECK(a.rows() == b.rows() && a.rows() % 3 == 0, "[pose] expected pose frames of one skeleton, got {} and {} rows",
           a.rows(), b.rows());
  const int La = static_cast<int>(a.cols()), Lb = static_cast<int>(b.cols());
  constexpr double inf = std::numeric_limits<double>::infinity();
  NearestPoses out;
  out.a_to_b.assign(La, inf);
  out.b_to_a.assign(Lb, inf);
  if (La == 0 || Lb == 0) return out;
    // Rows on the threads; each thread keeps its own column minima, merged afterwards. A minimum does not
    // depend on the order it is taken in, so the result is the same for any thread count, and no La x Lb
    // matrix is ever held (a long blend against a long clip stays in O(La + Lb) memory).
#pragma omp parallel
  {
    std::vector<double> col(Lb, inf);
#pragma omp for schedule(static)
    for (int i = 0; i < La; ++i) {
      double best = inf;
      for (int u = 0; u < Lb; ++u) {
        const double v = pose_distance(a, i, b, u);
        best = std::min(best, v);
        col[u] = std::min(col[u], v);
      }
      out.a_to_b[i] = best;
    }
#pragma omp critical(sb_nearest_poses)
    for (int u = 0; u < Lb; ++u) out.b_to_a[u] = std::min(out.b_to_a[u], col[u]);
  }
  return out;
}

}  // namespace sb::model
