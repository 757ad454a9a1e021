// The foot-contact fix of SPEC §9 (model/foot_fix.h): contact pinning and blending in plain double on
// io's FK, then the IK as a small float64 autograd graph (one matmul per joint over all frames, one
// ancestor matmul for the positions) optimised by the engine's Adam. Checked by tests/model/test_foot_fix.cpp.
#include "model/foot_fix.h"

#include <algorithm>
#include <cmath>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "engine/adam.h"
#include "engine/autograd.h"
#include "engine/ops.h"
#include "io/fk.h"
#include "io/rotations.h"
#include "kernels/check.h"
#include "model/kinematics.h"

namespace sb::model {

using namespace sb::ops;

double blend_alpha(double u) { return 2.0 * u * u * u - 3.0 * u * u + 1.0; }

std::vector<std::pair<int, int>> contact_runs(const std::vector<bool>& contact) {
  std::vector<std::pair<int, int>> runs;
  const int T = static_cast<int>(contact.size());
  for (int s = 0; s < T;) {
    if (!contact[s]) {
      ++s;
      continue;
    }
    int t = s;
    while (t + 1 < T && contact[t + 1]) ++t;
    runs.emplace_back(s, t);
    s = t + 1;
  }
  return runs;
}

std::vector<BlendWeight> blend_weights(const std::vector<bool>& contact, int window) {
  SB_CHECK(window >= 0, "[foot_fix] expected a window >= 0, got {}", window);
  const int T = static_cast<int>(contact.size());
  const double L = window;
  std::vector<BlendWeight> w(T);
  for (int s = 0; s < T; ++s) {
    BlendWeight& b = w[s];
    if (contact[s]) {  // pinned: the run's mean position itself
      b.l = s;
      b.self = 0;
      b.left = 1;
      continue;
    }
    // Nearest contact frames at distance 1..L on each side (the reference looks L frames each way).
    for (int k = 1; k <= window && s - k >= 0; ++k)
      if (contact[s - k]) {
        b.l = s - k;
        break;
      }
    for (int k = 1; k <= window && s + k < T; ++k)
      if (contact[s + k]) {
        b.r = s + k;
        break;
      }
    // lerp(a, x, y) = (1 - a) x + a y, as the reference blends: left-only (1 - a_l) p_s + a_l p_l.
    // Note u = (s - l + 1)/(L + 1) is at least 2/(L + 1), so even the frame next to a run keeps part of
    // its own position (SPEC §9 reproduces the reference's offsets exactly).
    const double al = b.l >= 0 ? blend_alpha((s - b.l + 1) / (L + 1)) : 0;
    const double ar = b.r >= 0 ? blend_alpha((b.r - s + 1) / (L + 1)) : 0;
    if (b.l >= 0 && b.r >= 0) {
      // (1 - a_b) * right-only + a_b * left-only, a_b = alpha((s - l + 1)/(r - l + 1)).
      const double ab = blend_alpha(static_cast<double>(s - b.l + 1) / (b.r - b.l + 1));
      b.self = (1 - ab) * (1 - ar) + ab * (1 - al);
      b.left = ab * al;
      b.right = (1 - ab) * ar;
    } else if (b.l >= 0) {
      b.self = 1 - al;
      b.left = al;
    } else if (b.r >= 0) {
      b.self = 1 - ar;
      b.right = ar;
    }
  }
  return w;
}

Eigen::MatrixXd contact_targets(const Eigen::MatrixXd& positions, const std::vector<bool>& contact, int window) {
  const int T = static_cast<int>(contact.size());
  SB_CHECK(positions.rows() == T && positions.cols() == 3, "[foot_fix] expected positions ({}, 3), got ({}, {})", T,
           positions.rows(), positions.cols());
  // Step 1: every maximal run pinned to its mean position.
  Eigen::MatrixXd pinned = positions;
  for (const auto& [a, b] : contact_runs(contact)) {
    const Eigen::RowVector3d mean = positions.middleRows(a, b - a + 1).colwise().mean();
    for (int t = a; t <= b; ++t) pinned.row(t) = mean;
  }
  // Step 2: non-contact frames blended towards the pins of their nearest contact frames. The pins are
  // contact frames, never rewritten here, so the reference's in-place loop equals this one.
  Eigen::MatrixXd out = pinned;
  const std::vector<BlendWeight> w = blend_weights(contact, window);
  for (int s = 0; s < T; ++s) {
    if (contact[s]) continue;
    Eigen::RowVector3d v = w[s].self * positions.row(s);
    if (w[s].l >= 0) v += w[s].left * pinned.row(w[s].l);
    if (w[s].r >= 0) v += w[s].right * pinned.row(w[s].r);
    out.row(s) = v;
  }
  return out;
}

std::pair<double, double> contact_slide(const Eigen::MatrixXd& positions, const std::vector<bool>& contact) {
  double slide = 0, step = 0;
  for (const auto& [a, b] : contact_runs(contact)) {
    const Eigen::RowVector3d mean = positions.middleRows(a, b - a + 1).colwise().mean();
    for (int t = a; t <= b; ++t) {
      slide = std::max(slide, (positions.row(t) - mean).norm());
      if (t > a) step = std::max(step, (positions.row(t) - positions.row(t - 1)).norm());
    }
  }
  return {slide, step};
}

Tensor fk_from_6d(const Tensor& r6, const Tensor& root, const std::vector<int>& parents, const Tensor& offsets) {
  const int J = static_cast<int>(parents.size());
  SB_CHECK(r6.dim() == 3 && r6.size(1) == J && r6.size(2) == 6, "[foot_fix] expected 6D rotations (T, {}, 6), got {}", J,
           r6.describe());
  const int64_t T = r6.size(0);
  SB_CHECK(root.shape() == Shape({T, 3}), "[foot_fix] expected root positions ({}, 3), got {}", T, root.describe());
  SB_CHECK(offsets.shape() == Shape({J, 3}), "[foot_fix] expected offsets ({}, 3), got {}", J, offsets.describe());
  SB_CHECK(J >= 1 && parents[0] < 0, "[foot_fix] joint 0 must be the root");
  Tensor R = rotation_from_6d(r6, /*rows_layout=*/true);  // (T, J, 3, 3)
  std::vector<Tensor> G(J);
  G[0] = squeeze(slice(R, 1, 0, 1), 1);
  for (int i = 1; i < J; ++i) {
    SB_CHECK(parents[i] >= 0 && parents[i] < i, "[foot_fix] joint {} has parent {}; expected a lower index", i,
             parents[i]);
    G[i] = matmul(G[parents[i]], squeeze(slice(R, 1, i, i + 1), 1));
  }
  if (J == 1) return unsqueeze(root, 1);
  // Bone vectors in the world, w_i = G_p o_i for i >= 1, as one batched matmul: (T, J-1, 3, 3) x (J-1, 3, 1).
  std::vector<Tensor> gp;
  gp.reserve(J - 1);
  for (int i = 1; i < J; ++i) gp.push_back(unsqueeze(G[parents[i]], 1));
  Tensor o = reshape(slice(offsets, 0, 1, J), {J - 1, 3, 1});
  Tensor w = squeeze(matmul(concat(gp, 1), o), -1);  // (T, J-1, 3)
  // p_i = root + sum of w_k over the joints k on the path root -> i: one matmul with the 0/1 ancestor
  // matrix A (J x (J-1)) instead of J dependent adds.
  std::vector<double> A(static_cast<size_t>(J) * (J - 1), 0.0);
  for (int i = 1; i < J; ++i)
    for (int k = i; k > 0; k = parents[k]) A[static_cast<size_t>(i) * (J - 1) + (k - 1)] = 1.0;
  Tensor anc = from_vector(A, {J, J - 1}, r6.dtype());
  return add(matmul(anc, w), unsqueeze(root, 1));  // (T, J, 3)
}

namespace {

std::vector<bool> contact_mask(const Eigen::MatrixXd& contacts, int c) {
  std::vector<bool> m(static_cast<size_t>(contacts.cols()));
  for (int t = 0; t < contacts.cols(); ++t) m[t] = contacts(c, t) > 0.5;
  return m;
}

// Runs the IK on one thread: its ops touch at most a few ten thousand numbers each, so OpenMP's fork and
// join cost more than they save (measured 10x slower with 2 threads on a busy 2-core machine). Restores
// the caller's thread count, also when an exception leaves.
class SingleThreadGuard {
 public:
  SingleThreadGuard() {
#ifdef _OPENMP
    prev_ = omp_get_max_threads();
    omp_set_num_threads(1);
#endif
  }
  ~SingleThreadGuard() {
#ifdef _OPENMP
    omp_set_num_threads(prev_);
#endif
  }
  SingleThreadGuard(const SingleThreadGuard&) = delete;
  SingleThreadGuard& operator=(const SingleThreadGuard&) = delete;

 private:
  int prev_ = 1;
};

Eigen::MatrixXd joint_track(const io::FkResult& fk, int j) {
  Eigen::MatrixXd p(fk.frames, 3);
  for (int t = 0; t < fk.frames; ++t) p.row(t) = fk.pos(t, j).transpose();
  return p;
}

}  // namespace

FootFixResult fix_foot_contacts(const io::Skeleton& sk, const io::Motion& motion, const Eigen::MatrixXd& contacts,
                                const FootFixOptions& opt) {
  const int J = sk.num_joints(), nc = sk.num_contacts(), T = motion.frames;
  SB_CHECK(J >= 1, "[foot_fix] the skeleton has no joints");
  SB_CHECK(static_cast<int>(sk.parents.size()) == J && static_cast<int>(sk.offsets.size()) == J,
           "[foot_fix] the skeleton holds {} parents / {} offsets for {} joints", sk.parents.size(), sk.offsets.size(), J);
  SB_CHECK(contacts.rows() == nc && contacts.cols() == T, "[foot_fix] expected contacts {} x {}, got {} x {}", nc, T,
           contacts.rows(), contacts.cols());
  SB_CHECK(opt.iterations >= 0, "[foot_fix] expected iterations >= 0, got {}", opt.iterations);
  SB_CHECK(opt.window >= 0, "[foot_fix] expected a window >= 0, got {}", opt.window);
  SB_CHECK(std::isfinite(opt.lr) && opt.lr > 0, "[foot_fix] expected a learning rate > 0, got {}", opt.lr);
  for (int c = 0; c < nc; ++c)
    SB_CHECK(sk.contacts[c] >= 0 && sk.contacts[c] < J, "[foot_fix] contact {} names joint {} of {}", c, sk.contacts[c], J);

  FootFixResult res;
  res.motion = motion;
  const io::FkResult fk = io::forward_kinematics(sk, motion);  // also checks the motion's sizes

  // Steps 1-2 per contact; targets = FK of all joints with the contact joints replaced.
  std::vector<Eigen::Vector3d> targets = fk.positions;
  std::vector<std::vector<bool>> masks(nc);
  int any_contact = 0;
  res.report.contacts.resize(nc);
  for (int c = 0; c < nc; ++c) {
    const int j = sk.contacts[c];
    masks[c] = contact_mask(contacts, c);
    ContactFixReport& rc = res.report.contacts[c];
    rc.joint = j;
    rc.name = j < static_cast<int>(sk.names.size()) ? sk.names[j] : std::string();
    rc.runs = static_cast<int>(contact_runs(masks[c]).size());
    rc.contact_frames = static_cast<int>(std::count(masks[c].begin(), masks[c].end(), true));
    any_contact += rc.contact_frames;
    const Eigen::MatrixXd track = joint_track(fk, j);
    std::tie(rc.slide_before, rc.step_before) = contact_slide(track, masks[c]);
    const Eigen::MatrixXd fixed = contact_targets(track, masks[c], opt.window);
    for (int t = 0; t < T; ++t) targets[static_cast<size_t>(t) * J + j] = fixed.row(t).transpose();
  }
  if (any_contact == 0 || T == 0) {  // nothing to pin: the input as it is
    for (auto& rc : res.report.contacts) rc.slide_after = rc.slide_before, rc.step_after = rc.step_before;
    return res;
  }

  // Step 4: IK. Parameters: 6D rotations (T, J, 6) and root differences d (T, 3), d_0 = p_0,
  // d_t = p_t - p_{t-1}, so cumsum(d) is the root trajectory. float64 throughout: the sizes are small and
  // the targets are millimetre-exact.
  const DType f64 = DType::F64;
  std::vector<double> r6v(static_cast<size_t>(T) * J * 6), dv(static_cast<size_t>(T) * 3), pv(dv.size()),
      tv(static_cast<size_t>(T) * J * 3), ov(static_cast<size_t>(J) * 3);
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < J; ++j) {
      const Eigen::Matrix<double, 6, 1> r = io::matrix_to_6d(motion.rot(t, j, J), io::Rot6d::rows);
      for (int k = 0; k < 6; ++k) r6v[(static_cast<size_t>(t) * J + j) * 6 + k] = r[k];
      for (int k = 0; k < 3; ++k) tv[(static_cast<size_t>(t) * J + j) * 3 + k] = targets[static_cast<size_t>(t) * J + j][k];
    }
    for (int k = 0; k < 3; ++k) {
      pv[t * 3 + k] = motion.root_positions[t][k];
      dv[t * 3 + k] = motion.root_positions[t][k] - (t > 0 ? motion.root_positions[t - 1][k] : 0.0);
    }
  }
  for (int j = 0; j < J; ++j)
    for (int k = 0; k < 3; ++k) ov[j * 3 + k] = j == 0 ? 0.0 : sk.offsets[j][k];

  Tensor r6 = from_vector(r6v, {T, J, 6}, f64);
  Tensor d = from_vector(dv, {T, 3}, f64);
  r6.set_requires_grad(true);
  d.set_requires_grad(true);
  const Tensor r6_init = from_vector(r6v, {T, J, 6}, f64);
  // The reference's quirk, kept on purpose (SPEC §9): its position regulariser compares the DIFFERENCE
  // parameters with the initial ABSOLUTE root positions (the parameters were turned into differences
  // after the copy was taken), so it pulls every d_t towards p_t rather than holding the trajectory.
  const Tensor quirk_target = from_vector(pv, {T, 3}, f64);
  const Tensor target = from_vector(tv, {T, J, 3}, f64);
  const Tensor offsets = from_vector(ov, {J, 3}, f64);

  Adam adam({r6, d}, AdamOptions{opt.lr, 0.9, 0.999, 1e-8});
  const SingleThreadGuard one_thread;
  for (int it = 0; it < opt.iterations; ++it) {
    adam.zero_grad();
    Tensor pos = fk_from_6d(r6, cumsum(d, 0), sk.parents, offsets);
    Tensor loss = add(add(mean(square(sub(pos, target))), mul(mean(square(sub(r6, r6_init))), 0.1)),
                      mul(mean(square(sub(d, quirk_target))), 0.01));
    loss.backward();
    adam.step();
    const double lv = loss.item();
    SB_CHECK(std::isfinite(lv), "[foot_fix] the IK loss became {} at step {}", lv, it);
    if (it == 0) res.report.loss_first = lv;
    res.report.loss_last = lv;
  }
  res.report.iterations = opt.iterations;

  // Decode: 6D -> rotations by row-wise Gram-Schmidt (SPEC §2), the root by cumsum of the differences.
  const std::vector<double> r6o = r6.to_vector(), dout = d.to_vector();
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < J; ++j) {
      Eigen::Matrix<double, 6, 1> r;
      for (int k = 0; k < 6; ++k) r[k] = r6o[(static_cast<size_t>(t) * J + j) * 6 + k];
      res.motion.rot(t, j, J) = io::sixd_to_matrix(r, io::Rot6d::rows);
    }
    for (int k = 0; k < 3; ++k) acc[k] += dout[t * 3 + k];
    res.motion.root_positions[t] = acc;
  }

  const io::FkResult fk_after = io::forward_kinematics(sk, res.motion);
  for (int c = 0; c < nc; ++c)
    std::tie(res.report.contacts[c].slide_after, res.report.contacts[c].step_after) =
        contact_slide(joint_track(fk_after, sk.contacts[c]), masks[c]);
  return res;
}

}  // namespace sb::model
