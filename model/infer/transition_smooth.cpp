// Transition smoothing (model/infer/transition_smooth.h): a penalised least-squares smoother over the frames
// around each switch, its strength chosen on a grid from weak to strong. Rotations are smoothed as
// quaternions made sign-continuous along time and renormalised after, which for the small changes it makes
// equals smoothing on the rotation group to first order. Checked by tests/model/test_transition_smooth.cpp.
#include "model/infer/transition_smooth.h"

#include <algorithm>
#include <cmath>

#include "base/check.h"
#include "io/fk.h"
#include "model/eval/pose_distance.h"

namespace sb::model {

namespace {

// Frames [s, e] free, the others fixed at their values: the minimiser of the third differences' squares
// that touch the free frames plus mu |x - raw|^2 on them, for every column of X (T x C) at once.
void smooth_block(Eigen::MatrixXd& X, const Eigen::MatrixXd& raw, int s, int e, double mu) {
  const int T = static_cast<int>(raw.rows()), n = e - s + 1;
  const int t0 = std::max(0, s - 3), t1 = std::min(T - 4, e);
  const double w[4] = {-1.0, 3.0, -3.0, 1.0};
  Eigen::MatrixXd N = mu * Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd rhs = mu * raw.middleRows(s, n);
  for (int t = t0; t <= t1; ++t) {
    // One term: sum_k w_k x_{t+k}; its free part a . x and its fixed part c (per column).
    Eigen::VectorXd a = Eigen::VectorXd::Zero(n);
    Eigen::RowVectorXd c = Eigen::RowVectorXd::Zero(raw.cols());
    for (int k = 0; k < 4; ++k) {
      const int i = t + k;
      if (i >= s && i <= e)
        a[i - s] += w[k];
      else
        c += w[k] * raw.row(i);
    }
    N += a * a.transpose();
    rhs -= a * c;
  }
  X.middleRows(s, n) = N.ldlt().solve(rhs);
}

// Channels of a motion: per frame, 4 quaternion components per joint (sign-continuous in time), then the
// root position.
Eigen::MatrixXd channels(const io::Motion& m, int J) {
  Eigen::MatrixXd X(m.frames, 4 * J + 3);
  for (int j = 0; j < J; ++j) {
    Eigen::Quaterniond prev = Eigen::Quaterniond::Identity();
    for (int t = 0; t < m.frames; ++t) {
      Eigen::Quaterniond q(m.rot(t, j, J));
      if (t > 0 && q.dot(prev) < 0) q.coeffs() = -q.coeffs();
      prev = q;
      X.block<1, 4>(t, 4 * j) = q.coeffs().transpose();
    }
  }
  for (int t = 0; t < m.frames; ++t) X.block<1, 3>(t, 4 * J) = m.root_positions[t].transpose();
  return X;
}

void write_back(io::Motion& m, const Eigen::MatrixXd& X, int J, int s, int e) {
  for (int t = s; t <= e; ++t) {
    for (int j = 0; j < J; ++j) {
      Eigen::Quaterniond q;
      q.coeffs() = X.block<1, 4>(t, 4 * j).transpose();
      m.rot(t, j, J) = q.normalized().toRotationMatrix();
    }
    m.root_positions[t] = X.block<1, 3>(t, 4 * J).transpose();
  }
}

// The joint whose position has the largest jerk in window w (eval's peak_jerk, joint by joint).
int peak_jerk_joint(const io::FkResult& fk, FrameWindow w) {
  int best = 0;
  double peak = -1;
  for (int j = 0; j < fk.joints; ++j) {
    const double v = peak_jerk(fk, w, {j});
    if (v > peak) peak = v, best = j;
  }
  return best;
}

// The rotations that place joint j, from its parent up the limb: up to and including the limb's first joint,
// whose parent is a body hub with three or more children (the chest for an arm: neck and two shoulders; the
// pelvis for a leg), never the root. A hand's fingers and thumb do not end the walk at the hand.
std::vector<int> limb_of(const io::Skeleton& sk, int j) {
  std::vector<int> children(sk.parents.size(), 0);
  for (int p : sk.parents)
    if (p >= 0) children[p] += 1;
  std::vector<int> limb;
  for (int a = sk.parents[j]; a > 0; a = sk.parents[a]) {
    limb.push_back(a);
    if (children[sk.parents[a]] > 2) break;
  }
  return limb;
}

// Mean joint displacement of frames [s, e] between two FK results, in body heights.
double pose_change(const io::FkResult& a, const io::FkResult& b, int s, int e, double height) {
  double pose = 0;
  for (int t = s; t <= e; ++t) {
    double sum = 0;
    for (int j = 0; j < a.joints; ++j) sum += (b.pos(t, j) - a.pos(t, j)).norm();
    pose += sum / a.joints / height;
  }
  return pose / (e - s + 1);
}

}  // namespace

TransitionSmoothResult smooth_transitions(const io::Skeleton& sk, const io::Motion& motion,
                                          const std::vector<double>& switches, const TransitionSmoothOptions& opt) {
  SB_CHECK(std::isfinite(opt.target_jerk) && opt.target_jerk >= 0,
           "[transition_smooth] expected a target jerk >= 0, got {}", opt.target_jerk);
  SB_CHECK(std::isfinite(opt.pose_margin) && opt.pose_margin >= 0,
           "[transition_smooth] expected a pose margin >= 0, got {}", opt.pose_margin);
  SB_CHECK(opt.pad >= 0, "[transition_smooth] expected a pad >= 0 frames, got {}", opt.pad);
  const int J = sk.num_joints(), T = motion.frames;
  TransitionSmoothResult res;
  res.motion = motion;
  const double height = body_height(sk);
  for (double at : switches) {
    TransitionSmoothWindow w;
    w.at = at;
    w.window = switch_window(at, T - 3);
    const io::FkResult fk = io::forward_kinematics(sk, res.motion);
    w.jerk_before = w.jerk_after = peak_jerk(fk, w.window);
    // The free frames: the window's third differences touch frames [begin, end + 2]; three fixed frames
    // must stay at each end of the motion for the smoother's boundary.
    const int s = static_cast<int>(std::max<int64_t>(3, w.window.begin - opt.pad));
    const int e = static_cast<int>(std::min<int64_t>(T - 4, w.window.end + 2 + opt.pad));
    if (w.jerk_before <= opt.target_jerk || e - s < 3) {
      res.windows.push_back(w);
      continue;
    }
    io::Motion best = res.motion;
    bool found = false;
    // Smooths the channels `cols` of `base` (the others kept) from weak (mu = 10^3: the data term dominates)
    // to strong (10^-4): the first strength that reaches the target wins, else the strongest that keeps the
    // pose (all joints, against the frames before smoothing) within the margin and lowers the jerk. True when
    // it lowered the jerk.
    auto search = [&](const io::Motion& base, const std::vector<int>& cols, bool whole_body) {
      const Eigen::MatrixXd from = channels(base, J);
      Eigen::MatrixXd sub(from.rows(), static_cast<Eigen::Index>(cols.size()));
      for (size_t i = 0; i < cols.size(); ++i) sub.col(static_cast<Eigen::Index>(i)) = from.col(cols[i]);
      bool better = false;
      for (int k = 0; k <= 28; ++k) {
        const double strength = -3.0 + 0.25 * k;
        Eigen::MatrixXd Y = sub;
        smooth_block(Y, sub, s, e, std::pow(10.0, -strength));
        Eigen::MatrixXd X = from;
        for (size_t i = 0; i < cols.size(); ++i) X.col(cols[i]) = Y.col(static_cast<Eigen::Index>(i));
        io::Motion cand = base;
        write_back(cand, X, J, s, e);
        const io::FkResult f2 = io::forward_kinematics(sk, cand);
        const double pose = pose_change(fk, f2, s, e, height);
        if (pose > opt.pose_margin) break;  // stronger smoothing only moves the pose further
        const double jerk = peak_jerk(f2, w.window);
        if (jerk < w.jerk_after) {
          best = std::move(cand);
          w.jerk_after = jerk;
          w.pose_change = pose;
          if (whole_body) w.strength = strength;
          found = better = true;
        }
        if (jerk <= opt.target_jerk) break;
      }
      return better;
    };
    std::vector<int> all(static_cast<size_t>(4 * J + 3));
    for (size_t c = 0; c < all.size(); ++c) all[c] = static_cast<int>(c);
    search(res.motion, all, true);
    // Short of the target within the margin: the jerk left is usually one limb's (a hand's jitter at the
    // switch), and smoothing every joint spends the margin on joints that jitter a little everywhere. So the
    // limb that places the worst joint is smoothed further on its own, from the motion so far; a few limbs
    // at most.
    for (int round = 0; round < opt.limb_rounds && w.jerk_after > opt.target_jerk; ++round) {
      const io::Motion base = best;
      const std::vector<int> limb = limb_of(sk, peak_jerk_joint(io::forward_kinematics(sk, base), w.window));
      std::vector<int> cols;
      for (int j : limb)
        for (int q = 0; q < 4; ++q) cols.push_back(4 * j + q);
      if (cols.empty() || !search(base, cols, false)) break;
      w.limbs += 1;
    }
    if (found) {
      w.smoothed = true;
      res.motion = std::move(best);
    }
    res.windows.push_back(w);
  }
  return res;
}

}  // namespace sb::model
