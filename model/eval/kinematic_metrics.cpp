// Kinematic metrics of SPEC §10 (model/eval/kinematic_metrics.h).
#include "model/eval/kinematic_metrics.h"
#include "base/text.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include "base/check.h"

namespace sb::model {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using text::lower;
bool is_ancestor(const io::Skeleton& sk, int a, int j) {
  for (int p = sk.parents[j]; p >= 0; p = sk.parents[p])
    if (p == a) return true;
  return false;
}
}  // namespace

SpeedCurves speed_curves(const io::FkResult& fk, const std::vector<int>& joints) {
  const int T = fk.frames, J = static_cast<int>(joints.size());
  SpeedCurves c;
  c.velocity = Eigen::MatrixXd::Zero(J, std::max(0, T - 1));
  c.acceleration = Eigen::MatrixXd::Zero(J, std::max(0, T - 2));
  for (int r = 0; r < J; ++r) {
    const int j = joints[r];
    SB_CHECK(j >= 0 && j < fk.joints, "[eval] joint {} is not in the motion ({} joints)", j, fk.joints);
    std::vector<double> s(static_cast<size_t>(T), 0.0);  // s_0 = 0 (v_0 = 0)
    for (int t = 1; t < T; ++t) s[t] = (fk.pos(t, j) - fk.pos(t - 1, j)).norm();
    for (int t = 0; t + 1 < T; ++t) c.velocity(r, t) = std::abs(s[t + 1] - s[t]);
    for (int t = 0; t + 2 < T; ++t) c.acceleration(r, t) = std::abs(c.velocity(r, t + 1) - c.velocity(r, t));
  }
  return c;
}

FrameWindow switch_window(double b, int64_t length) {
  SB_CHECK(std::isfinite(b), "[eval] switch point is not finite");
  const int64_t c = static_cast<int64_t>(std::floor(b)) - 1;
  FrameWindow w{std::max<int64_t>(0, c - kTransitionHalfWindow), std::min(length, c + kTransitionHalfWindow)};
  if (w.end < w.begin) w.end = w.begin;
  return w;
}

FrameWindow centre_window(int64_t frames, int64_t length) {
  const int64_t c = std::max<int64_t>(0, frames - 1) / 2;
  FrameWindow w{std::max<int64_t>(0, c - kTransitionHalfWindow), std::min(length, c + kTransitionHalfWindow)};
  if (w.end < w.begin) w.end = w.begin;
  return w;
}

double window_mean(const Eigen::MatrixXd& curves, FrameWindow w) {
  const int64_t b = std::max<int64_t>(0, w.begin), e = std::min<int64_t>(curves.cols(), w.end);
  if (e <= b || curves.rows() == 0) return kNaN;
  return curves.middleCols(b, e - b).mean();
}

L2Joints parse_l2_joints(const std::string& rule) {
  SB_CHECK(rule == "blend_code" || rule == "anatomical", "[eval] l2_joints must be blend_code or anatomical, got '{}'",
           rule);
  return rule == "blend_code" ? L2Joints::blend_code : L2Joints::anatomical;
}

std::vector<int> l2_joints(const io::Skeleton& sk, L2Joints rule) {
  std::vector<int> out{0};
  if (sk.family == "mixamo24") {
    const std::vector<std::string> names =
        rule == L2Joints::blend_code
            ? std::vector<std::string>{"LeftForeArm", "RightForeArm", "LeftToe_End", "RightToe_End"}
            : std::vector<std::string>{"LeftHand", "RightHand", "LeftToeBase", "RightToeBase"};
    for (const auto& n : names) {
      const int j = sk.index_of(n);
      SB_CHECK(j >= 0, "[eval] mixamo24 skeleton has no joint {}", n);
      out.push_back(j);
    }
    return out;
  }
  // Wrists: joints named like a hand with no such ancestor (LeftHand, not LeftHandIndex1 below it).
  auto hand = [&](int j) { return lower(sk.names[j]).find("hand") != std::string::npos; };
  for (int j = 1; j < sk.num_joints(); ++j) {
    bool top = hand(j);
    for (int p = sk.parents[j]; top && p >= 0; p = sk.parents[p]) top = !hand(p);
    if (top) out.push_back(j);
  }
  // Distal contacts: no other contact below them (Toes_L, not Foot_L).
  for (int c : sk.contacts) {
    bool distal = true;
    for (int o : sk.contacts)
      if (o != c && is_ancestor(sk, c, o)) distal = false;
    if (distal && c != 0) out.push_back(c);
  }
  return out;
}

std::vector<double> jerk_values(const io::FkResult& fk, FrameWindow w, const std::vector<int>& joints) {
  const int64_t b = std::max<int64_t>(0, w.begin), e = std::min<int64_t>(fk.frames - 3, w.end);
  std::vector<double> v;
  for (int64_t t = b; t < e; ++t)
    for (int j : joints) {
      const int tt = static_cast<int>(t);
      v.push_back((fk.pos(tt + 3, j) - 3.0 * fk.pos(tt + 2, j) + 3.0 * fk.pos(tt + 1, j) - fk.pos(tt, j)).norm());
    }
  return v;
}

std::vector<double> jerk_values(const io::FkResult& fk, FrameWindow w) {
  std::vector<int> all(fk.joints);
  for (int j = 0; j < fk.joints; ++j) all[j] = j;
  return jerk_values(fk, w, all);
}

double peak_jerk(const io::FkResult& fk, FrameWindow w, const std::vector<int>& joints) {
  double m = 0;
  for (double v : jerk_values(fk, w, joints)) m = std::max(m, v);
  return m;
}

double peak_jerk(const io::FkResult& fk, FrameWindow w) {
  double m = 0;
  for (double v : jerk_values(fk, w)) m = std::max(m, v);
  return m;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const double rank = std::ceil(q * static_cast<double>(v.size()));
  const size_t i = static_cast<size_t>(std::clamp(rank, 1.0, static_cast<double>(v.size()))) - 1;
  return v[i];
}

double SkateSum::mean() const { return frames > 0 ? speed_sum / static_cast<double>(frames) : kNaN; }
double SkateSum::moving_share() const { return frames > 0 && speed_sum > 0 ? moving_speed_sum / speed_sum : kNaN; }
double SkateSum::labelled_share() const {
  return seen > 0 ? static_cast<double>(frames) / static_cast<double>(seen) : kNaN;
}
SkateSum& SkateSum::operator+=(const SkateSum& o) {
  seen += o.seen;
  speed_sum += o.speed_sum;
  frames += o.frames;
  moving_speed_sum += o.moving_speed_sum;
  return *this;
}

std::vector<SkateSum> foot_skating(const io::Skeleton& sk, const io::FkResult& fk, const Eigen::MatrixXd& labels,
                                   double frame_time) {
  SB_CHECK(labels.rows() == sk.num_contacts() && labels.cols() == fk.frames,
           "[eval] contact labels are {}x{}, the motion has {} contacts x {} frames", labels.rows(), labels.cols(),
           sk.num_contacts(), fk.frames);
  SB_CHECK(frame_time > 0, "[eval] frame time must be > 0");
  std::vector<SkateSum> out(static_cast<size_t>(sk.num_contacts()));
  for (int c = 0; c < sk.num_contacts(); ++c) {
    const int j = sk.contacts[c];
    for (int t = 1; t < fk.frames; ++t) {
      out[c].seen += 1;
      if (!(labels(c, t) > 0.5)) continue;
      const Eigen::Vector3d d = fk.pos(t, j) - fk.pos(t - 1, j);
      const double speed = std::hypot(d.x(), d.z()) / frame_time;
      out[c].speed_sum += speed;
      out[c].frames += 1;
      if (d.norm() > sk.contact_threshold) out[c].moving_speed_sum += speed;
    }
  }
  return out;
}

}  // namespace sb::model
