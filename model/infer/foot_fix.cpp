// The foot-contact fix's entry point and GANimator's method, SPEC §9 (model/infer/foot_fix.h): contact pinning and
// blending in plain double on io's FK, then the IK by the engine's Adam on a loss whose gradient is a hand-written
// adjoint of the Gram-Schmidt decoding and the FK (no graph per step); the same loss built from engine ops is kept
// as its autograd oracle. Checked by tests/model/test_foot_fix.cpp (the adjoint against autograd, among others).
#include "model/infer/foot_fix.h"

#include <algorithm>
#include <cmath>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "base/check.h"
#include "engine/adam.h"
#include "engine/autograd.h"
#include "engine/ops.h"
#include "io/fk.h"
#include "io/rotations.h"
#include "model/config/settings.h"
#include "model/net/kinematics.h"

namespace sb::model {

FootFixMethod default_foot_fix_method() {
  static const FootFixMethod m = Settings().foot_fix.value_or(FootFixMethod{});
  return m;
}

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
    // its own position (the SPEC keeps the reference's "+ 1").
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

Tensor fk_from_6d(const std::vector<Tensor>& r6, const Tensor& root, const std::vector<int>& parents,
                  const Tensor& offsets) {
  const int J = static_cast<int>(parents.size());
  SB_CHECK(J >= 1 && parents[0] < 0, "[foot_fix] joint 0 must be the root");
  SB_CHECK(static_cast<int>(r6.size()) == J, "[foot_fix] expected {} per-joint 6D tensors, got {}", J, r6.size());
  SB_CHECK(root.dim() == 2 && root.size(1) == 3, "[foot_fix] expected root positions (T, 3), got {}", root.describe());
  const int64_t T = root.size(0);
  for (int j = 0; j < J; ++j)
    SB_CHECK(r6[j].shape() == Shape({T, 6}), "[foot_fix] expected joint {}'s 6D rotations ({}, 6), got {}", j, T,
             r6[j].describe());
  SB_CHECK(offsets.shape() == Shape({J, 3}), "[foot_fix] expected offsets ({}, 3), got {}", J, offsets.describe());
  std::vector<Tensor> G(J);
  G[0] = rotation_from_6d(r6[0], /*rows_layout=*/true);  // (T, 3, 3)
  for (int i = 1; i < J; ++i) {
    SB_CHECK(parents[i] >= 0 && parents[i] < i, "[foot_fix] joint {} has parent {}; expected a lower index", i,
             parents[i]);
    G[i] = matmul(G[parents[i]], rotation_from_6d(r6[i], true));
  }
  if (J == 1) return unsqueeze(root, 0);
  // Bone vectors in the world, w_i = G_p o_i (i >= 1), stacked joint-major: (J-1, T, 3).
  std::vector<Tensor> w;
  w.reserve(J - 1);
  for (int i = 1; i < J; ++i)
    w.push_back(unsqueeze(squeeze(matmul(G[parents[i]], reshape(slice(offsets, 0, i, i + 1), {3, 1})), -1), 0));
  Tensor W = reshape(concat(w, 0), {J - 1, 3 * T});
  // p_i = root + the sum of w_k over the joints k on the path root -> i: one (J x J-1) x (J-1 x 3T) product
  // with the 0/1 ancestor matrix instead of J dependent adds.
  std::vector<double> A(static_cast<size_t>(J) * (J - 1), 0.0);
  for (int i = 1; i < J; ++i)
    for (int k = i; k > 0; k = parents[k]) A[static_cast<size_t>(i) * (J - 1) + (k - 1)] = 1.0;
  Tensor anc = from_vector(A, {J, J - 1}, root.dtype());
  return add(reshape(matmul(anc, W), {J, T, 3}), unsqueeze(root, 0));  // (J, T, 3)
}

namespace {

using V3 = Eigen::Vector3d;
using M3 = Eigen::Matrix3d;

// x / max(|x|, eps), as the engine's normalize (and io's decoding) computes it.
inline V3 normalized(const V3& v, double* n_out) {
  const double n = std::max(v.norm(), 1e-8);
  *n_out = n;
  return v / n;
}
// Adjoint of normalized: g (w.r.t. the unit vector) -> gradient w.r.t. v.
inline V3 normalized_adjoint(const V3& unit, double n, const V3& g) {
  if (n <= 1e-8) return g / 1e-8;  // the clamped branch: v / eps, linear
  return (g - unit * unit.dot(g)) / n;
}

}  // namespace

double ik_loss_and_gradient(const IkProblem& p, const double* r6, const double* d, double* g_r6, double* g_d) {
  const int T = p.frames, J = static_cast<int>(p.parents.size());
  SB_CHECK(T >= 1 && J >= 1 && p.parents[0] < 0, "[foot_fix] IK problem: expected frames >= 1 and a root first");
  SB_CHECK(static_cast<int>(p.offsets.size()) == J && p.r6_init.size() == static_cast<size_t>(T) * J * 6 &&
               p.targets.size() == static_cast<size_t>(T) * J * 3 && p.quirk.size() == static_cast<size_t>(T) * 3,
           "[foot_fix] IK problem: sizes do not match {} frames x {} joints", T, J);
  // Weights of the three means: positions over (T, J, 3), rotations over (T, J, 6), root over (T, 3). The
  // last term is the reference's quirk, reproduced on purpose (SPEC §9): it compares the DIFFERENCE
  // parameters d with the initial ABSOLUTE root positions (p.quirk), pulling each d_t towards p_t.
  const double wp = 1.0 / (3.0 * T * J), wr = 0.1 / (6.0 * T * J), wq = 0.01 / (3.0 * T);
  double lp = 0, lr = 0, lq = 0;
  std::vector<M3> R(J), G(J), gG(J);
  std::vector<V3> P(J), gP(J), X(J), Y(J), Z(J);
  std::vector<double> na(J), nc(J);
  std::vector<V3> groot(T);
  V3 root = V3::Zero();
  for (int t = 0; t < T; ++t) {
    root += V3(d[t * 3], d[t * 3 + 1], d[t * 3 + 2]);
    const double* rt = r6 + static_cast<size_t>(t) * J * 6;
    // Forward: rows-layout Gram-Schmidt x = a/|a|, z = (x cross b)/|x cross b|, y = z cross x; then FK.
    for (int j = 0; j < J; ++j) {
      const V3 a(rt[j * 6], rt[j * 6 + 1], rt[j * 6 + 2]), b(rt[j * 6 + 3], rt[j * 6 + 4], rt[j * 6 + 5]);
      X[j] = normalized(a, &na[j]);
      Z[j] = normalized(X[j].cross(b), &nc[j]);
      Y[j] = Z[j].cross(X[j]);
      R[j].row(0) = X[j].transpose();
      R[j].row(1) = Y[j].transpose();
      R[j].row(2) = Z[j].transpose();
    }
    G[0] = R[0];
    P[0] = root;
    for (int i = 1; i < J; ++i) {
      const int q = p.parents[i];
      G[i] = G[q] * R[i];
      P[i] = P[q] + G[q] * p.offsets[i];
    }
    const double* tg = p.targets.data() + static_cast<size_t>(t) * J * 3;
    for (int j = 0; j < J; ++j) {
      const V3 e = P[j] - V3(tg[j * 3], tg[j * 3 + 1], tg[j * 3 + 2]);
      lp += e.squaredNorm();
      gP[j] = 2 * wp * e;
      gG[j].setZero();
    }
    // Backward through the FK, children before parents (they have higher indices).
    double* gt = g_r6 + static_cast<size_t>(t) * J * 6;
    for (int i = J - 1; i >= 0; --i) {
      M3 gR;
      if (i > 0) {
        const int q = p.parents[i];
        gP[q] += gP[i];
        gG[q] += gP[i] * p.offsets[i].transpose() + gG[i] * R[i].transpose();
        gR = G[q].transpose() * gG[i];
      } else {
        gR = gG[0];
      }
      // Backward through the decoding: y = z x x, z = n(c), c = x x b, x = n(a).
      V3 gx = gR.row(0).transpose(), gy = gR.row(1).transpose(), gz = gR.row(2).transpose();
      gz += X[i].cross(gy);
      gx += gy.cross(Z[i]);
      const V3 b(rt[i * 6 + 3], rt[i * 6 + 4], rt[i * 6 + 5]);
      const V3 gc = normalized_adjoint(Z[i], nc[i], gz);
      gx += b.cross(gc);
      const V3 gb = gc.cross(X[i]);
      const V3 ga = normalized_adjoint(X[i], na[i], gx);
      const double* r0 = p.r6_init.data() + (static_cast<size_t>(t) * J + i) * 6;
      for (int k = 0; k < 6; ++k) {
        const double dr = rt[i * 6 + k] - r0[k];
        lr += dr * dr;
        gt[i * 6 + k] = (k < 3 ? ga[k] : gb[k - 3]) + 2 * wr * dr;
      }
    }
    groot[t] = gP[0];
  }
  // Root: p_t = sum_{s <= t} d_s, so dL/dd_s = sum_{t >= s} dL/dp_t; plus the quirk term's own gradient.
  V3 acc = V3::Zero();
  for (int t = T - 1; t >= 0; --t) {
    acc += groot[t];
    for (int k = 0; k < 3; ++k) {
      const double e = d[t * 3 + k] - p.quirk[t * 3 + k];
      lq += e * e;
      g_d[t * 3 + k] = acc[k] + 2 * wq * e;
    }
  }
  return wp * lp + wr * lr + wq * lq;
}

Tensor ik_loss_autograd(const IkProblem& p, const Tensor& r6, const Tensor& d) {
  const int T = p.frames, J = static_cast<int>(p.parents.size());
  SB_CHECK(r6.shape() == Shape({T, J, 6}) && d.shape() == Shape({T, 3}),
           "[foot_fix] expected r6 ({}, {}, 6) and d ({}, 3), got {} and {}", T, J, T, r6.describe(), d.describe());
  const DType f64 = r6.dtype();
  std::vector<Tensor> per_joint(J);
  for (int j = 0; j < J; ++j) per_joint[j] = squeeze(slice(r6, 1, j, j + 1), 1);
  std::vector<double> ov;
  for (const auto& o : p.offsets) ov.insert(ov.end(), {o.x(), o.y(), o.z()});
  Tensor pos = fk_from_6d(per_joint, cumsum(d, 0), p.parents, from_vector(ov, {J, 3}, f64));  // (J, T, 3)
  Tensor target = permute(from_vector(p.targets, {T, J, 3}, f64), {1, 0, 2});
  // The reference's quirk, kept on purpose (SPEC §9): its position regulariser compares the DIFFERENCE
  // parameters with the initial ABSOLUTE root positions (its copy was taken before the positions were
  // turned into differences), so it pulls every d_t towards p_t instead of holding the trajectory.
  return add(
      add(mean(square(sub(pos, target))), mul(mean(square(sub(r6, from_vector(p.r6_init, {T, J, 6}, f64)))), 0.1)),
      mul(mean(square(sub(d, from_vector(p.quirk, {T, 3}, f64)))), 0.01));
}

namespace {

std::vector<bool> contact_mask(const Eigen::MatrixXd& contacts, int c) {
  std::vector<bool> m(static_cast<size_t>(contacts.cols()));
  for (int t = 0; t < contacts.cols(); ++t) m[t] = contacts(c, t) > 0.5;
  return m;
}

// Runs Adam's update on one thread: it touches at most a few hundred thousand numbers a step, and
// OpenMP's fork and join cost more than they save (500 steps at T = 377, J = 24: 3.5 s with 2 threads on
// a busy 2-core machine, 0.86 s with one). Restores the caller's thread count, also on an exception.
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

}  // namespace

void check_foot_fix_input(const io::Skeleton& sk, const io::Motion& motion, const Eigen::MatrixXd& contacts) {
  const int J = sk.num_joints(), nc = sk.num_contacts(), T = motion.frames;
  SB_CHECK(J >= 1, "[foot_fix] the skeleton has no joints");
  SB_CHECK(static_cast<int>(sk.parents.size()) == J && static_cast<int>(sk.offsets.size()) == J,
           "[foot_fix] the skeleton holds {} parents / {} offsets for {} joints", sk.parents.size(), sk.offsets.size(),
           J);
  for (int j = 0; j < J; ++j)
    SB_CHECK(j == 0 ? sk.parents[0] == -1 : sk.parents[j] >= 0 && sk.parents[j] < j,
             "[foot_fix] joint {} has parent {}; parents must be lower indices, the root's -1", j, sk.parents[j]);
  SB_CHECK(contacts.rows() == nc && contacts.cols() == T, "[foot_fix] expected contacts {} x {}, got {} x {}", nc, T,
           contacts.rows(), contacts.cols());
  SB_CHECK(contacts.allFinite(), "[foot_fix] the contact signal holds a non-finite value");
  for (int c = 0; c < nc; ++c)
    SB_CHECK(sk.contacts[c] >= 0 && sk.contacts[c] < J, "[foot_fix] contact {} names joint {} of {}", c, sk.contacts[c],
             J);
}

FootFixResult fix_foot_contacts(const io::Skeleton& sk, const io::Motion& motion, const Eigen::MatrixXd& contacts,
                                const FootFixOptions& opt) {
  check_foot_fix_input(sk, motion, contacts);
  return opt.method == FootFixMethod::robust ? fix_foot_contacts_robust(sk, motion, contacts, opt)
                                             : fix_foot_contacts_ganimator(sk, motion, contacts, opt);
}

FootFixResult fix_foot_contacts_ganimator(const io::Skeleton& sk, const io::Motion& motion,
                                          const Eigen::MatrixXd& contacts, const FootFixOptions& opt) {
  check_foot_fix_input(sk, motion, contacts);
  const int J = sk.num_joints(), nc = sk.num_contacts(), T = motion.frames;
  SB_CHECK(opt.iterations >= 0, "[foot_fix] expected iterations >= 0, got {}", opt.iterations);
  SB_CHECK(opt.window >= 0, "[foot_fix] expected a window >= 0, got {}", opt.window);
  SB_CHECK(std::isfinite(opt.lr) && opt.lr > 0, "[foot_fix] expected a learning rate > 0, got {}", opt.lr);
  SB_CHECK(std::isfinite(opt.unit) && opt.unit > 0, "[foot_fix] expected a length unit > 0, got {}", opt.unit);

  FootFixResult res;
  res.motion = motion;
  res.report.method = "ganimator";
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
    rc.pinned_frames = rc.contact_frames;
    any_contact += rc.contact_frames;
    const Eigen::MatrixXd track = io::joint_track(fk, j);
    std::tie(rc.slide_before, rc.step_before) = contact_slide(track, masks[c]);
    const Eigen::MatrixXd fixed = contact_targets(track, masks[c], opt.window);
    for (int t = 0; t < T; ++t) targets[static_cast<size_t>(t) * J + j] = fixed.row(t).transpose();
  }
  if (any_contact == 0 || T == 0) {  // nothing to pin: the input as it is
    for (auto& rc : res.report.contacts) rc.slide_after = rc.slide_before, rc.step_after = rc.step_before;
    return res;
  }

  // Step 4: IK over the 6D rotations (T, J, 6) and the root differences d (T, 3), d_0 = p_0,
  // d_t = p_t - p_{t-1}, so that cumsum(d) is the root trajectory; lengths in IK units (opt.unit metres).
  const double u = opt.unit;
  IkProblem ik;
  ik.frames = T;
  ik.parents = sk.parents;
  ik.offsets.resize(J);
  for (int j = 0; j < J; ++j) ik.offsets[j] = j == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(sk.offsets[j] / u);
  ik.r6_init.resize(static_cast<size_t>(T) * J * 6);
  ik.targets.resize(static_cast<size_t>(T) * J * 3);
  ik.quirk.resize(static_cast<size_t>(T) * 3);
  std::vector<double> dv(static_cast<size_t>(T) * 3);
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < J; ++j) {
      const size_t tj = static_cast<size_t>(t) * J + j;
      const Eigen::Matrix<double, 6, 1> r = io::matrix_to_6d(motion.rot(t, j, J), io::Rot6d::rows);
      for (int k = 0; k < 6; ++k) ik.r6_init[tj * 6 + k] = r[k];
      for (int k = 0; k < 3; ++k) ik.targets[tj * 3 + k] = targets[tj][k] / u;
    }
    for (int k = 0; k < 3; ++k) {
      ik.quirk[t * 3 + k] = motion.root_positions[t][k] / u;
      dv[t * 3 + k] = (motion.root_positions[t][k] - (t > 0 ? motion.root_positions[t - 1][k] : 0.0)) / u;
    }
  }
  // The parameters live in engine tensors so that the engine's Adam (PyTorch's update, betas 0.9/0.999,
  // eps 1e-8) steps them; the gradient comes from the hand-written adjoint, written into grad tensors.
  Tensor r6 = from_vector(ik.r6_init, {T, J, 6}, DType::F64);
  Tensor d = from_vector(dv, {T, 3}, DType::F64);
  r6.set_requires_grad(true);
  d.set_requires_grad(true);
  const Tensor g_r6 = zeros({T, J, 6}, DType::F64), g_d = zeros({T, 3}, DType::F64);
  Adam adam({r6, d}, AdamOptions{opt.lr, 0.9, 0.999, 1e-8});
  const SingleThreadGuard one_thread;
  for (int it = 0; it < opt.iterations; ++it) {
    const double lv =
        ik_loss_and_gradient(ik, r6.data<double>(), d.data<double>(), g_r6.data<double>(), g_d.data<double>());
    SB_CHECK(std::isfinite(lv), "[foot_fix] the IK loss became {} at step {}", lv, it);
    if (it == 0) res.report.loss_first = lv;
    res.report.loss_last = lv;
    r6.set_grad(g_r6);
    d.set_grad(g_d);
    adam.step();
  }
  res.report.iterations = opt.iterations;

  // Decode: 6D -> rotations by row-wise Gram-Schmidt (SPEC §2), the root by cumsum of the differences.
  const double* r6o = r6.data<double>();
  const double* dout = d.data<double>();
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
  for (int t = 0; t < T; ++t) {
    for (int j = 0; j < J; ++j)
      res.motion.rot(t, j, J) = io::sixd_to_matrix(
          Eigen::Map<const Eigen::Matrix<double, 6, 1>>(r6o + (static_cast<size_t>(t) * J + j) * 6), io::Rot6d::rows);
    for (int k = 0; k < 3; ++k) acc[k] += dout[t * 3 + k];
    res.motion.root_positions[t] = acc * u;
  }

  const io::FkResult fk_after = io::forward_kinematics(sk, res.motion);
  for (int c = 0; c < nc; ++c)
    std::tie(res.report.contacts[c].slide_after, res.report.contacts[c].step_after) =
        contact_slide(io::joint_track(fk_after, sk.contacts[c]), masks[c]);
  return res;
}

}  // namespace sb::model
