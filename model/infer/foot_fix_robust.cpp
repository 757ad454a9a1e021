// The robust foot-contact fix (model/infer/foot_fix.h, docs/foot-fix.md), in plain double on io's FK:
//   0. the root glide (model/infer/root_glide.cpp): the root's horizontal path cancels the planted feet's
//      drift; the steps below start from that motion;
//   1. contacts: the generator's label AND a foot slower than gate x threshold, runs trimmed to frames
//      slower than the threshold, short runs dropped (pinnable_frames);
//   2. each pinned run held at its mean horizontal position; the displacement pin - p_t eases in and out over windows
//      sized to it, as the minimiser of squared second differences (smooth_fill), so the foot's velocity
//      stays continuous where a pin starts and ends;
//   3. targets kept within the leg's reach (a smooth clamp towards reach x the chain's length);
//   4. per frame and leg, a damped Gauss-Newton IK over the leg chain's local rotations only (root and the
//      rest of the body untouched), regularised towards the raw pose so the answer moves smoothly with
//      the targets;
//   5. a final check per pinned run: if the fixed leg's peak jerk or its pose distance to the raw frames
//      is worse than the raw motion's beyond the stated margins, the run is dropped and 2-4 rerun, until
//      every pinned run passes (a stretch with no pinned run keeps the glided motion's poses).
// Checked by tests/model/test_foot_fix_robust.cpp.
#include <algorithm>
#include <cmath>
#include <numeric>

#include "base/check.h"
#include "io/fk.h"
#include "model/eval/kinematic_metrics.h"
#include "model/eval/pose_distance.h"
#include "model/infer/foot_fix.h"

namespace sb::model {

namespace {

using V3 = Eigen::Vector3d;
using M3 = Eigen::Matrix3d;

M3 rotation_from_vector(const V3& w) {
  const double a = w.norm();
  if (a < 1e-12) return M3::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

V3 rotation_vector(const M3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

}  // namespace

int ease_frames(double distance, double threshold, const FootFixOptions& opt) {
  // Moving by d from rest to rest over n frames along the minimum-jerk (quintic) curve peaks at a jerk of
  // about 60 d / n^3 per frame^3 and a speed of 1.875 d / n: n is the least that keeps both within target.
  const double jerk = opt.ease_jerk * threshold, speed = opt.ease_speed * threshold;
  const double n = std::max(std::cbrt(60.0 * distance / jerk), 1.875 * distance / speed);
  if (!(n < opt.max_window)) return opt.max_window;
  return std::max(opt.min_window, static_cast<int>(std::ceil(n)));
}

std::vector<bool> pinnable_frames(const std::vector<bool>& labelled, const Eigen::MatrixXd& positions, double threshold,
                                  const FootFixOptions& opt, int* dropped) {
  const int T = static_cast<int>(labelled.size());
  SB_CHECK(positions.rows() == T && positions.cols() == 3, "[foot_fix] expected positions ({}, 3), got ({}, {})", T,
           positions.rows(), positions.cols());
  std::vector<double> speed(T, 0.0);
  for (int t = 1; t < T; ++t) speed[t] = (positions.row(t) - positions.row(t - 1)).norm();
  if (T > 1) speed[0] = speed[1];
  // A gate below the entry speed lowers the entry speed with it (a run must start below both).
  const double gate = opt.gate * threshold, enter = std::min(opt.enter, opt.gate) * threshold;
  const double drift = opt.max_drift * threshold;
  std::vector<bool> out(T, false);
  int lost = 0;
  auto keep = [&](int first, int last) {
    if (last - first + 1 < opt.min_run) return false;
    for (int t = first; t <= last; ++t) out[t] = true;
    return true;
  };
  for (const auto& [a, b] : contact_runs(labelled)) {
    bool any = false;
    // Inside one labelled run: the sub-runs that stay below the gate, trimmed to their slow frames.
    for (int s = a; s <= b;) {
      if (!(speed[s] < gate)) {
        ++s;
        continue;
      }
      int e = s;
      while (e + 1 <= b && speed[e + 1] < gate) ++e;
      int first = s, last = e;
      while (first <= e && !(speed[first] < enter)) ++first;
      while (last >= first && !(speed[last] < enter)) --last;
      // A foot that drifts further than the drift budget is re-planted: the run is cut where it leaves the
      // budget around the run's first frame, and the next one starts a gap of min_window frames later (the
      // frames between are eased, so the foot glides to its next pin instead of jumping).
      for (int r = first; r <= last;) {
        int t = r;
        while (t + 1 <= last && (positions.row(t + 1) - positions.row(r)).norm() <= drift) ++t;
        any = keep(r, t) || any;
        r = t + 1 + ease_frames(drift, threshold, opt);
      }
      s = e + 1;
    }
    if (!any) ++lost;
  }
  if (dropped) *dropped = lost;
  return out;
}

std::vector<double> smooth_fill(const std::vector<double>& value, const std::vector<bool>& fixed) {
  const int T = static_cast<int>(value.size());
  SB_CHECK(static_cast<int>(fixed.size()) == T, "[foot_fix] expected {} fixed flags, got {}", T, fixed.size());
  std::vector<double> out(T);
  for (int t = 0; t < T; ++t) out[t] = fixed[t] ? value[t] : 0.0;
  // Each maximal run of free frames is its own least-squares problem: the terms (x_{t+3} - 3x_{t+2} +
  // 3x_{t+1} - x_t)^2 that touch it, with the fixed neighbours as constants. A free run touching an end of
  // the sequence has fewer terms there (a natural end).
  for (int s = 0; s < T;) {
    if (fixed[s]) {
      ++s;
      continue;
    }
    int e = s;
    while (e + 1 < T && !fixed[e + 1]) ++e;
    const int n = e - s + 1;
    const int t0 = std::max(0, s - 3), t1 = std::min(T - 4, e);
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(std::max(0, t1 - t0 + 1), n);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(A.rows());
    for (int t = t0; t <= t1; ++t) {
      const int r = t - t0;
      const double w[4] = {-1.0, 3.0, -3.0, 1.0};
      for (int k = 0; k < 4; ++k) {
        const int i = t + k;
        if (i >= s && i <= e)
          A(r, i - s) += w[k];
        else
          rhs[r] -= w[k] * value[i];
      }
    }
    // A tiny ridge keeps a free run with no constraint at all (no fixed frame anywhere) at zero.
    Eigen::MatrixXd N = A.transpose() * A;
    N.diagonal().array() += 1e-12;
    const Eigen::VectorXd x = N.ldlt().solve(A.transpose() * rhs);
    for (int i = 0; i < n; ++i) out[s + i] = x[i];
    s = e + 1;
  }
  return out;
}

std::vector<LegChain> leg_chains(const io::Skeleton& sk) {
  const int J = sk.num_joints(), nc = sk.num_contacts();
  std::vector<int> children(J, 0);
  for (int j = 1; j < J; ++j) ++children[sk.parents[j]];
  // Each contact's own chain: up to three ancestors (hip, knee, ankle), never the root or a branching joint.
  std::vector<std::vector<int>> own(nc);
  for (int c = 0; c < nc; ++c)
    for (int a = sk.parents[sk.contacts[c]]; a > 0 && children[a] < 2 && own[c].size() < 3; a = sk.parents[a])
      own[c].push_back(a);
  // Union of contacts whose chains share a joint (mixamo24's toe base and toe end are one leg).
  std::vector<int> leg(nc);
  std::iota(leg.begin(), leg.end(), 0);
  auto find = [&](int x) {
    while (leg[x] != x) x = leg[x] = leg[leg[x]];
    return x;
  };
  for (int c = 0; c < nc; ++c)
    for (int d = 0; d < c; ++d)
      for (int j : own[c])
        if (std::find(own[d].begin(), own[d].end(), j) != own[d].end()) leg[find(c)] = find(d);
  std::vector<LegChain> out;
  std::vector<int> slot(nc, -1);
  for (int c = 0; c < nc; ++c) {
    if (own[c].empty()) continue;  // a contact right below the root or a branch: no chain to turn
    const int r = find(c);
    if (slot[r] < 0) {
      slot[r] = static_cast<int>(out.size());
      out.emplace_back();
    }
    LegChain& g = out[slot[r]];
    g.contacts.push_back(c);
    for (int j : own[c])
      if (std::find(g.joints.begin(), g.joints.end(), j) == g.joints.end()) g.joints.push_back(j);
  }
  for (LegChain& g : out) {
    std::sort(g.joints.begin(), g.joints.end());
    // The top: the chain joint none of whose ancestors is in the chain (the lowest index is such a one).
    g.top = g.joints.front();
  }
  return out;
}

namespace {

bool descends(const io::Skeleton& sk, int j, int ancestor) {
  for (int a = j; a >= 0; a = sk.parents[a])
    if (a == ancestor) return true;
  return false;
}

// Soft reach limit: |r| beyond r0 approaches rmax smoothly (C1), never exceeding it.
V3 clamp_reach(const V3& r, double r0, double rmax) {
  const double n = r.norm();
  if (n <= r0 || n < 1e-12) return r;
  if (rmax - r0 < 1e-9) return r * (std::min(n, rmax) / n);
  return r * ((r0 + (rmax - r0) * std::tanh((n - r0) / (rmax - r0))) / n);
}

struct LegSolve {
  double residual_max = 0;
};

// Damped Gauss-Newton for one frame and one leg: local rotations of g.joints in `rot` (the frame's,
// modified in place) so that the leg's contacts reach `targets` (one per g.contacts entry), with
// lambda |log(R_raw^T R)|^2 per joint pulling towards the raw pose.
double solve_leg_frame(const io::Skeleton& sk, const LegChain& g, const M3* raw, M3* rot, const V3& root,
                       const std::vector<V3>& targets, const std::vector<double>& weights, double lambda,
                       std::vector<M3>& G, std::vector<V3>& P) {
  const int n = static_cast<int>(g.joints.size()), m = static_cast<int>(g.contacts.size());
  Eigen::MatrixXd Jac(3 * m, 3 * n);
  Eigen::VectorXd res(3 * m), reg(3 * n);
  double err = 0;
  for (int it = 0; it < 20; ++it) {
    io::forward_kinematics_frame(sk, rot, root, G.data(), P.data());
    err = 0;
    for (int i = 0; i < m; ++i) {
      const int cj = sk.contacts[g.contacts[i]];
      const V3 e = targets[i] - P[cj];
      const double w = std::sqrt(weights[i]);
      res.segment<3>(3 * i) = w * e;
      err = std::max(err, e.norm());
      for (int f = 0; f < n; ++f) {
        const int jf = g.joints[f];
        for (int k = 0; k < 3; ++k) {
          // R_f <- R_f exp(eps [e_k]x) turns every descendant about the world axis G_f e_k through p_f.
          Jac.block<3, 1>(3 * i, 3 * f + k) =
              descends(sk, cj, jf) ? V3(w * G[jf].col(k).cross(P[cj] - P[jf])) : V3::Zero();
        }
      }
    }
    for (int f = 0; f < n; ++f)
      reg.segment<3>(3 * f) = rotation_vector(raw[g.joints[f]].transpose() * rot[g.joints[f]]);
    Eigen::MatrixXd N = Jac.transpose() * Jac;
    N.diagonal().array() += lambda;
    const Eigen::VectorXd step = N.ldlt().solve(Jac.transpose() * res - lambda * reg);
    if (!step.allFinite()) break;
    // Steps of at most 0.3 rad per joint keep the linearisation honest far from the raw pose.
    const double biggest = step.cwiseAbs().maxCoeff();
    const double scale = biggest > 0.3 ? 0.3 / biggest : 1.0;
    for (int f = 0; f < n; ++f)
      rot[g.joints[f]] = rot[g.joints[f]] * rotation_from_vector(scale * step.segment<3>(3 * f));
    if (biggest * scale < 1e-10) break;
  }
  io::forward_kinematics_frame(sk, rot, root, G.data(), P.data());
  // The error that counts is that of the pinned and easing contacts (weight above the floor).
  err = 0;
  for (int i = 0; i < m; ++i)
    if (weights[i] > 0.5) err = std::max(err, (targets[i] - P[sk.contacts[g.contacts[i]]]).norm());
  return err;
}

}  // namespace

FootFixResult fix_foot_contacts_robust(const io::Skeleton& sk, const io::Motion& motion,
                                       const Eigen::MatrixXd& contacts, const FootFixOptions& opt) {
  check_foot_fix_input(sk, motion, contacts);
  SB_CHECK(std::isfinite(opt.gate) && opt.gate > 0, "[foot_fix] expected a speed gate > 0, got {}", opt.gate);
  SB_CHECK(std::isfinite(opt.enter) && opt.enter > 0, "[foot_fix] expected an entry speed > 0, got {}", opt.enter);
  SB_CHECK(std::isfinite(opt.max_drift) && opt.max_drift > 0, "[foot_fix] expected a drift budget > 0, got {}",
           opt.max_drift);
  SB_CHECK(opt.min_run >= 1, "[foot_fix] expected a minimum run >= 1 frame, got {}", opt.min_run);
  SB_CHECK(std::isfinite(opt.ease_speed) && opt.ease_speed > 0, "[foot_fix] expected an ease speed > 0, got {}",
           opt.ease_speed);
  SB_CHECK(opt.min_window >= 1 && opt.max_window >= opt.min_window,
           "[foot_fix] expected 1 <= min_window <= max_window, got {} and {}", opt.min_window, opt.max_window);
  SB_CHECK(std::isfinite(opt.reach) && opt.reach > 0 && opt.reach <= 1, "[foot_fix] expected a reach in (0, 1], got {}",
           opt.reach);
  SB_CHECK(opt.jerk_rel >= 0 && opt.jerk_abs >= 0 && opt.pose_margin >= 0 && opt.jerk_floor >= 0 &&
               std::isfinite(opt.jerk_rel) && std::isfinite(opt.jerk_abs) && std::isfinite(opt.pose_margin) &&
               std::isfinite(opt.jerk_floor),
           "[foot_fix] expected finite margins >= 0");
  const int J = sk.num_joints(), nc = sk.num_contacts(), T = motion.frames;
  const double thr = sk.contact_threshold;
  SB_CHECK(std::isfinite(thr) && thr > 0, "[foot_fix] expected a contact threshold > 0, got {}", thr);

  FootFixResult res;
  res.report.method = "robust";
  res.report.contacts.resize(nc);
  const io::FkResult raw_fk = io::forward_kinematics(sk, motion);  // also checks the motion's sizes

  // 0. The root glide. Steps 1-5 then work on the glided motion: its poses are the raw ones, and the
  // final check compares the pins against it.
  io::Motion base = motion;
  if (opt.root_glide) {
    const RootGlide glide = root_glide(sk, raw_fk, contacts, opt);
    for (int t = 0; t < T; ++t) base.root_positions[t] += glide.offset[t];
    res.report.root_glide = true;
    res.report.root_shift_max = glide.shift_max;
    res.report.root_speed_change_max = glide.speed_change_max;
  }
  const io::FkResult fk = opt.root_glide ? io::forward_kinematics(sk, base) : raw_fk;
  res.motion = base;

  // 1. Pinnable frames per contact, and the runs the fix will try.
  std::vector<std::vector<bool>> pinned(nc);
  for (int c = 0; c < nc; ++c) {
    const int j = sk.contacts[c];
    ContactFixReport& rc = res.report.contacts[c];
    rc.joint = j;
    rc.name = j < static_cast<int>(sk.names.size()) ? sk.names[j] : std::string();
    std::vector<bool> labelled(T);
    for (int t = 0; t < T; ++t) labelled[t] = contacts(c, t) > 0.5;
    rc.contact_frames = static_cast<int>(std::count(labelled.begin(), labelled.end(), true));
    pinned[c] = pinnable_frames(labelled, io::joint_track(fk, j), thr, opt, &rc.dropped_runs);
  }
  const std::vector<LegChain> legs = leg_chains(sk);
  std::vector<int> leg_of(nc, -1);
  for (size_t g = 0; g < legs.size(); ++g)
    for (int c : legs[g].contacts) leg_of[c] = static_cast<int>(g);
  for (int c = 0; c < nc; ++c)
    if (leg_of[c] < 0) pinned[c].assign(T, false);  // nothing to turn: left as it is
  // Leg joints moved by each leg's IK: its chain joints and every descendant.
  std::vector<std::vector<int>> moved(legs.size());
  for (size_t g = 0; g < legs.size(); ++g)
    for (int j = 0; j < J; ++j)
      if (descends(sk, j, legs[g].top)) moved[g].push_back(j);
  const double height = body_height(sk);
  std::vector<double> chain_length(nc, 0);
  for (int c = 0; c < nc; ++c)
    if (leg_of[c] >= 0)
      for (int a = sk.contacts[c]; a > 0 && a != legs[leg_of[c]].top; a = sk.parents[a])
        chain_length[c] += sk.offsets[a].norm();

  // The rotations as they are; a fixed copy is rebuilt from them on every round.
  std::vector<int> reverted(nc, 0);
  const std::vector<M3>& raw = motion.rotations;
  std::vector<M3> G(J);
  std::vector<V3> P(J);
  std::vector<std::vector<V3>> delta(nc);
  // How much each contact's target counts in its leg's IK: 1 on its pinned frames, falling smoothly to a
  // floor across its eases (a foot whose pin has ended, a heel lifting while the toe stays, must not hold
  // its leg to where the raw motion had it as firmly as a pinned foot does).
  std::vector<std::vector<double>> envelope(nc);
  std::vector<std::vector<std::pair<int, int>>> windows(nc);  // per run: [first eased frame, last eased frame]
  std::vector<double> leg_p99(legs.size(), 0.0);              // the raw leg's 99th-percentile jerk
  for (int round = 0;; ++round) {
    // 2. Eased displacement per contact (zero where no pinned run is near).
    for (int c = 0; c < nc; ++c) {
      const int j = sk.contacts[c];
      delta[c].assign(T, V3::Zero());
      envelope[c].assign(T, 0.0);
      windows[c].clear();
      const auto runs = contact_runs(pinned[c]);
      if (runs.empty()) continue;
      std::vector<bool> fixed(T, true), free(T, false);
      std::vector<V3> value(T, V3::Zero());
      for (const auto& [a, b] : runs) {
        V3 pin = V3::Zero();
        for (int t = a; t <= b; ++t) pin += fk.pos(t, j);
        pin /= (b - a + 1);
        for (int t = a; t <= b; ++t) value[t] = pin - fk.pos(t, j);
        if (!opt.pin_vertical)
          for (int t = a; t <= b; ++t) value[t].y() = 0;
        const int wl = ease_frames(value[a].norm(), thr, opt), wr = ease_frames(value[b].norm(), thr, opt);
        for (int t = std::max(0, a - wl); t < a; ++t) free[t] = true;
        for (int t = b + 1; t <= std::min(T - 1, b + wr); ++t) free[t] = true;
        auto fall = [](double u) { return 1 - u * u * (3 - 2 * u); };  // 1 at u = 0, 0 at u = 1, flat at both
        for (int t = a; t <= b; ++t) envelope[c][t] = 1.0;
        for (int t = std::max(0, a - wl); t < a; ++t)
          envelope[c][t] = std::max(envelope[c][t], fall(static_cast<double>(a - t) / (wl + 1)));
        for (int t = b + 1; t <= std::min(T - 1, b + wr); ++t)
          envelope[c][t] = std::max(envelope[c][t], fall(static_cast<double>(t - b) / (wr + 1)));
        windows[c].push_back({std::max(0, a - wl), std::min(T - 1, b + wr)});
      }
      for (int t = 0; t < T; ++t)
        if (free[t] && !pinned[c][t]) fixed[t] = false;
      for (int k = 0; k < 3; ++k) {
        std::vector<double> v(T);
        for (int t = 0; t < T; ++t) v[t] = value[t][k];
        const std::vector<double> d = smooth_fill(v, fixed);
        for (int t = 0; t < T; ++t) delta[c][t][k] = d[t];
      }
    }

    // 3-4. Targets within reach, and the IK per leg and frame where any of its contacts moves.
    res.motion.rotations = raw;
    res.report.residual_max = 0;
    for (size_t g = 0; g < legs.size(); ++g) {
      const LegChain& leg = legs[g];
      double scale = 0;
      for (int c : leg.contacts) scale = std::max(scale, chain_length[c]);
      const double lambda = 1e-4 * std::max(scale * scale, 1e-6);
      std::vector<V3> targets(leg.contacts.size());
      std::vector<double> weights(leg.contacts.size());
      for (int t = 0; t < T; ++t) {
        bool active = false;
        for (int c : leg.contacts) active = active || delta[c][t].squaredNorm() > 0;
        if (!active) continue;
        const V3 top = fk.pos(t, leg.top);
        for (size_t i = 0; i < leg.contacts.size(); ++i) {
          const int c = leg.contacts[i], j = sk.contacts[c];
          const double raw_reach = (fk.pos(t, j) - top).norm();
          const double rmax = std::max(opt.reach * chain_length[c], raw_reach);
          const double r0 = std::min(std::max(0.9 * rmax, raw_reach), rmax);
          targets[i] = top + clamp_reach(fk.pos(t, j) + delta[c][t] - top, r0, rmax);
          weights[i] = 0.02 + 0.98 * envelope[c][t];
        }
        M3* rot = res.motion.rotations.data() + static_cast<size_t>(t) * J;
        const double err = solve_leg_frame(sk, leg, raw.data() + static_cast<size_t>(t) * J, rot,
                                           base.root_positions[t], targets, weights, lambda, G, P);
        res.report.residual_max = std::max(res.report.residual_max, err);
      }
    }

    // 5. The final check per pinned run, over its eased window on the leg's moved joints.
    const io::FkResult fixed_fk = io::forward_kinematics(sk, res.motion);
    if (round == 0)
      for (size_t g = 0; g < legs.size(); ++g) {
        const double q = quantile(jerk_values(fk, {0, T}, moved[g]), 0.99);
        leg_p99[g] = std::isfinite(q) ? q : 0.0;  // NaN: a motion too short for a third difference
      }
    bool dropped_any = false;
    res.report.jerk_added_max = 0;
    res.report.pose_change_max = 0;
    for (int c = 0; c < nc; ++c) {
      if (leg_of[c] < 0) continue;
      const auto runs = contact_runs(pinned[c]);
      for (size_t r = 0; r < runs.size(); ++r) {
        const auto [w0, w1] = windows[c][r];
        const std::vector<int>& mv = moved[leg_of[c]];
        const FrameWindow near{w0 - 3, w1 + 1};  // every third difference that touches the window
        const double jr = peak_jerk(fk, near, mv), jf = peak_jerk(fixed_fk, near, mv);
        double pose = 0;
        for (int t = w0; t <= w1; ++t) {
          double s = 0;
          for (int j : mv) s += (fixed_fk.pos(t, j) - fk.pos(t, j)).norm();
          pose += s / J / height;
        }
        pose /= (w1 - w0 + 1);
        const double allowed = std::max({jr * (1 + opt.jerk_rel) + opt.jerk_abs, leg_p99[leg_of[c]], opt.jerk_floor});
        if (jf > allowed || pose > opt.pose_margin) {
          for (int t = runs[r].first; t <= runs[r].second; ++t) pinned[c][t] = false;
          ++reverted[c];
          dropped_any = true;
        } else {
          res.report.jerk_added_max = std::max(res.report.jerk_added_max, jf - jr);
          res.report.pose_change_max = std::max(res.report.pose_change_max, pose);
        }
      }
    }
    if (!dropped_any) break;
    SB_CHECK(round < 4 * T + 8, "[foot_fix] the final check did not settle");  // each round drops a run
  }

  // Report: runs and slides over the pinned frames, before and after.
  const io::FkResult after = io::forward_kinematics(sk, res.motion);
  for (int c = 0; c < nc; ++c) {
    ContactFixReport& rc = res.report.contacts[c];
    rc.runs = static_cast<int>(contact_runs(pinned[c]).size());
    rc.pinned_frames = static_cast<int>(std::count(pinned[c].begin(), pinned[c].end(), true));
    rc.reverted_runs = reverted[c];
    auto track = [&](const io::FkResult& f) {
      Eigen::MatrixXd p = io::joint_track(f, rc.joint);
      if (!opt.pin_vertical) p.col(1).setZero();
      return p;
    };
    std::tie(rc.slide_before, rc.step_before) = contact_slide(track(raw_fk), pinned[c]);
    std::tie(rc.slide_after, rc.step_after) = contact_slide(track(after), pinned[c]);
  }
  for (int t = 0; t < T; ++t)
    for (int j = 0; j < J; ++j)
      if (res.motion.rot(t, j, J) != motion.rot(t, j, J)) {
        ++res.report.changed_frames;
        break;
      }
  return res;
}

}  // namespace sb::model
