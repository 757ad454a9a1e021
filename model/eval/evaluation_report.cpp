// One SPEC §10 evaluation: parts, windows, pooling and the report (model/eval/evaluation_report.h).
#include "model/eval/evaluation_report.h"

#include <fmt/format.h>
#include <cmath>
#include <limits>

#include "base/check.h"

namespace sb::model {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

io::json::Value num(double v) { return std::isfinite(v) ? io::json::Value(v) : io::json::Value(); }

double ratio(double a, double b) { return (std::isfinite(a) && std::isfinite(b) && b > 0) ? a / b : kNaN; }

std::string cell(double v, int prec = 3) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, prec) : "-"; }
}  // namespace

void plan_from_map(EvalPlan& plan, const IdMap& map) {
  plan.frames = map.frames;
  plan.parts.clear();
  plan.switches.clear();
  // A frame plays motion k alone when w_k = 1 (ramp weights f(u) never reach 0 or 1 inside a transition).
  auto alone = [&](int64_t t) -> int {
    for (int64_t k = 0; k < map.motions; ++k)
      if (map.weight(t, k) >= 1.0 - 1e-12) return static_cast<int>(k);
    return -1;
  };
  int64_t t = 0;
  while (t < map.frames) {
    const int k = alone(t);
    int64_t e = t + 1;
    while (e < map.frames && alone(e) == k) ++e;
    if (k >= 0) plan.parts.push_back({k, t, e - t});
    t = e;
  }
  for (const MapSwitch& s : map.switches) plan.switches.push_back({s.at, s.from, s.to});
}

double mean_root_step(const io::Motion& m, int64_t begin, int64_t end) {
  SB_CHECK(begin >= 0 && end <= m.frames && begin <= end, "[eval] frames [{}, {}) outside a motion of {}", begin, end,
           m.frames);
  if (end - begin < 2) return 0.0;
  double path = 0;
  for (int64_t t = begin + 1; t < end; ++t) {
    const Eigen::Vector3d d = m.root_positions[static_cast<size_t>(t)] - m.root_positions[static_cast<size_t>(t - 1)];
    path += std::hypot(d.x(), d.z());
  }
  return path / static_cast<double>(end - begin - 1);
}

Evaluator::Evaluator(EvalPlan plan, const std::vector<EvalSource>& sources)
    : plan_(std::move(plan)), sources_(sources) {
  SB_CHECK(plan_.frames >= 4, "[eval] outputs of {} frames are too short to evaluate (need >= 4)", plan_.frames);
  SB_CHECK(!plan_.parts.empty(), "[eval] no output frame plays a single clip: nothing to score against a source");
  const int J = plan_.skeleton.num_joints();
  for (const EvalSource& s : sources_) {
    SB_CHECK(s.skeleton.num_joints() == J && s.skeleton.names == plan_.skeleton.names,
             "[eval] source '{}' has another skeleton than the output", s.name);
    gt_.push_back(eval_features(s.features, s.skeleton.num_joints(), plan_.orthonormalise));
    poses_.push_back(pose_frames(io::forward_kinematics(s.skeleton, s.motion), body_height(s.skeleton)));
  }
  std::vector<bool> involved(sources_.size(), false);
  for (const EvalPart& p : plan_.parts) {
    SB_CHECK(p.source >= 0 && p.source < static_cast<int>(sources_.size()), "[eval] part names source {}, there are {}",
             p.source, sources_.size());
    SB_CHECK(p.start >= 0 && p.frames > 0 && p.start + p.frames <= plan_.frames,
             "[eval] part [{}, {}) is outside {} frames", p.start, p.start + p.frames, plan_.frames);
    involved[p.source] = true;
    EvalAccum::Part ap;
    ap.source = sources_[p.source].name;
    ap.start = p.start;
    ap.frames = p.frames;
    ap.source_step = mean_root_step(sources_[p.source].motion, 0, sources_[p.source].motion.frames);
    acc_.parts.push_back(ap);
  }
  l2_ = l2_joints(plan_.skeleton, plan_.l2_rule);
  for (int j : l2_) acc_.l2_joint_names.push_back(plan_.skeleton.names[j]);
  acc_.joint_velocity_sum.assign(l2_.size(), 0.0);
  acc_.joint_acceleration_sum.assign(l2_.size(), 0.0);
  for (int c : plan_.skeleton.contacts) acc_.contact_names.push_back(plan_.skeleton.names[c]);
  acc_.skate_output.assign(plan_.skeleton.contacts.size(), {});
  acc_.skate_source.assign(plan_.skeleton.contacts.size(), {});
  acc_.frame_time = plan_.frame_time;
  const int64_t T = plan_.frames;
  std::vector<EvalSwitch> sws = plan_.switches;
  if (sws.empty()) sws.push_back({static_cast<double>(T - 1) / 2.0, -1, -1});
  for (const EvalSwitch& s : sws) {
    EvalAccum::Window w;
    w.sw = s;
    auto name = [&](int i) {
      return i >= 0 && i < static_cast<int>(sources_.size()) ? sources_[i].name : std::string();
    };
    w.from = name(s.from);
    w.to = name(s.to);
    if (s.from < 0) w.from = w.to = sources_[plan_.parts[0].source].name;  // the motion whose centre it is
    if (s.from < 0) {  // no switch: the blending code's centre window
      w.velocity = centre_window(T, T - 1);
      w.acceleration = centre_window(T, T - 2);
      w.jerk = centre_window(T, T - 3);
    } else {
      w.velocity = switch_window(s.at, T - 1);
      w.acceleration = switch_window(s.at, T - 2);
      w.jerk = switch_window(s.at, T - 3);
    }
    acc_.windows.push_back(w);
  }
  // The sources' own foot skating and jerk scale, over every frame of each involved clip.
  for (size_t i = 0; i < sources_.size(); ++i) {
    if (!involved[i]) continue;
    const EvalSource& s = sources_[i];
    const io::FkResult fk = io::forward_kinematics(s.skeleton, s.motion);
    const auto sk = foot_skating(s.skeleton, fk, contact_label_rows(s.skeleton, s.features), plan_.frame_time);
    for (size_t c = 0; c < sk.size() && c < acc_.skate_source.size(); ++c) acc_.skate_source[c] += sk[c];
    const auto j = jerk_values(fk, {0, fk.frames});
    acc_.source_jerk.insert(acc_.source_jerk.end(), j.begin(), j.end());
  }
  vel_sum_ = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(l2_.size()), T - 1);
  acc_sum_ = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(l2_.size()), T - 2);
}

void Evaluator::add(const std::vector<EvalOutput>& outs) {
  const int J = plan_.skeleton.num_joints();
  for (const EvalOutput& out : outs) {
    SB_CHECK(out.features.cols() == plan_.frames && out.motion.frames == plan_.frames,
             "[eval] output has {} frames ({} decoded), the evaluation expects {}", out.features.cols(),
             out.motion.frames, plan_.frames);
    SB_CHECK(out.features.rows() == plan_.skeleton.num_channels(),
             "[eval] output has {} channels, the skeleton needs {}", out.features.rows(),
             plan_.skeleton.num_channels());
    SB_CHECK(out.features.allFinite(), "[eval] output features contain NaN or infinity");
  }
  // The patch metrics of every (output, part) pair, in parallel over pairs.
  std::vector<Eigen::MatrixXd> slices;
  slices.reserve(outs.size() * plan_.parts.size());
  std::vector<const Eigen::MatrixXd*> gens, gts;
  for (const EvalOutput& out : outs)
    for (const EvalPart& p : plan_.parts)
      slices.push_back(eval_features(out.features.middleCols(p.start, p.frames), J, plan_.orthonormalise));
  size_t idx = 0;
  for (size_t o = 0; o < outs.size(); ++o)
    for (const EvalPart& p : plan_.parts) {
      gens.push_back(&slices[idx++]);
      gts.push_back(&gt_[p.source]);
    }
  const std::vector<PatchScores> scores = patch_scores_batch(gens, gts);
  idx = 0;
  for (size_t o = 0; o < outs.size(); ++o)
    for (size_t i = 0; i < plan_.parts.size(); ++i) {
      const PatchScores& sc = scores[idx++];
      EvalAccum::Part& ap = acc_.parts[i];
      ap.gt2gen.hits += sc.gt2gen.hits;
      ap.gt2gen.windows += sc.gt2gen.windows;
      ap.gen2gt.hits += sc.gen2gt.hits;
      ap.gen2gt.windows += sc.gen2gt.windows;
      ap.local_sum += sc.local_sum;
      ap.local_windows += sc.local_windows;
      if (std::isfinite(sc.dp_total)) {
        ap.dp_sum += sc.dp_total;
        ap.dp_frames += plan_.parts[i].frames;
      } else {
        ap.dp_infeasible += 1;
      }
    }
  // Nearest poses of every (output, part) pair against every source, in parallel over pairs (each pair's
  // search then runs on one thread), summed afterwards in pair order.
  const double height = body_height(plan_.skeleton);
  std::vector<Eigen::MatrixXd> out_poses(outs.size());
  for (size_t o = 0; o < outs.size(); ++o)
    out_poses[o] = pose_frames(io::forward_kinematics(plan_.skeleton, outs[o].motion), height);
  const size_t P = plan_.parts.size(), S = sources_.size();
  std::vector<NearestPoses> near(outs.size() * P * S);
#pragma omp parallel for schedule(static)
  for (int64_t q = 0; q < static_cast<int64_t>(near.size()); ++q) {
    const size_t o = static_cast<size_t>(q) / (P * S), i = (static_cast<size_t>(q) / S) % P,
                 k = static_cast<size_t>(q) % S;
    const EvalPart& p = plan_.parts[i];
    near[q] = nearest_poses(out_poses[o].middleCols(p.start, p.frames), poses_[k]);
  }
  for (size_t o = 0; o < outs.size(); ++o)
    for (size_t i = 0; i < P; ++i) {
      EvalAccum::Part& ap = acc_.parts[i];
      const int own = plan_.parts[i].source;
      const NearestPoses& mine = near[(o * P + i) * S + own];
      for (int64_t t = 0; t < plan_.parts[i].frames; ++t) {
        ap.pose_own_sum += mine.a_to_b[t];
        double other = std::numeric_limits<double>::infinity();
        for (size_t k = 0; k < S; ++k)
          if (static_cast<int>(k) != own) other = std::min(other, near[(o * P + i) * S + k].a_to_b[t]);
        if (std::isfinite(other)) {
          ap.pose_other_sum += other;
          ++ap.pose_other_frames;
        }
      }
      ap.pose_frames += plan_.parts[i].frames;
      const int64_t st = plan_.parts[i].start, n = plan_.parts[i].frames;
      ap.path_sum += mean_root_step(outs[o].motion, st, st + n) * static_cast<double>(n - 1);
      ap.path_steps += n - 1;
      for (double d : mine.b_to_a) ap.pose_coverage.hits += d < kPoseCoverageThreshold;
      ap.pose_coverage.windows += static_cast<int64_t>(mine.b_to_a.size());
    }
  // Kinematics per output, summed in output order.
  for (const EvalOutput& out : outs) {
    const io::FkResult fk = io::forward_kinematics(plan_.skeleton, out.motion);
    const SpeedCurves c = speed_curves(fk, l2_);
    vel_sum_ += c.velocity;
    acc_sum_ += c.acceleration;
    for (size_t j = 0; j < l2_.size(); ++j) {
      acc_.joint_velocity_sum[j] += c.velocity.row(j).sum();
      acc_.joint_acceleration_sum[j] += c.acceleration.row(j).sum();
    }
    acc_.joint_velocity_frames += c.velocity.cols();
    acc_.joint_acceleration_frames += c.acceleration.cols();
    for (EvalAccum::Window& w : acc_.windows) w.jerk_sum += peak_jerk(fk, w.jerk);
    const auto sk =
        foot_skating(plan_.skeleton, fk, contact_label_rows(plan_.skeleton, out.features), plan_.frame_time);
    for (size_t i = 0; i < sk.size(); ++i) acc_.skate_output[i] += sk[i];
    acc_.samples += 1;
  }
}

EvalAccum Evaluator::finish() const {
  SB_CHECK(acc_.samples > 0, "[eval] no output was added");
  EvalAccum a = acc_;
  const double n = static_cast<double>(a.samples);
  a.plot_velocity = vel_sum_ / n;
  a.plot_acceleration = acc_sum_ / n;
  for (EvalAccum::Window& w : a.windows) {
    w.velocity_value = window_mean(a.plot_velocity, w.velocity);
    w.acceleration_value = window_mean(a.plot_acceleration, w.acceleration);
    a.plot_switches.push_back(w.sw);
    a.plot_windows.push_back(w.velocity);
  }
  return a;
}

void EvalAccum::merge(const EvalAccum& o) {
  SB_CHECK(l2_joint_names == o.l2_joint_names && contact_names == o.contact_names,
           "[eval] merged evaluations have different joints");
  parts.insert(parts.end(), o.parts.begin(), o.parts.end());
  windows.insert(windows.end(), o.windows.begin(), o.windows.end());
  for (size_t j = 0; j < joint_velocity_sum.size(); ++j) {
    joint_velocity_sum[j] += o.joint_velocity_sum[j];
    joint_acceleration_sum[j] += o.joint_acceleration_sum[j];
  }
  joint_velocity_frames += o.joint_velocity_frames;
  joint_acceleration_frames += o.joint_acceleration_frames;
  for (size_t c = 0; c < skate_output.size(); ++c) {
    skate_output[c] += o.skate_output[c];
    skate_source[c] += o.skate_source[c];
  }
  source_jerk.insert(source_jerk.end(), o.source_jerk.begin(), o.source_jerk.end());
}

namespace {

struct Headline {
  double gt2gen = kNaN, gen2gt = kNaN, global = kNaN, local = kNaN, vel = kNaN, acc = kNaN, jerk = kNaN,
         jerk_p99 = kNaN, skate_out = kNaN, skate_src = kNaN, skate_moving_share = kNaN, pose_own = kNaN,
         pose_other = kNaN, pose_cov = kNaN, pace = kNaN;
};

Headline headline(const EvalAccum& a) {
  Headline h;
  WindowCount g2g, gen;
  double ls = 0, ds = 0;
  int64_t lw = 0, df = 0;
  for (const auto& p : a.parts) {
    g2g.hits += p.gt2gen.hits;
    g2g.windows += p.gt2gen.windows;
    gen.hits += p.gen2gt.hits;
    gen.windows += p.gen2gt.windows;
    ls += p.local_sum;
    lw += p.local_windows;
    ds += p.dp_sum;
    df += p.dp_frames;
  }
  h.gt2gen = g2g.percent();
  h.gen2gt = gen.percent();
  double po = 0, pt = 0;
  int64_t pf = 0, ptf = 0;
  WindowCount pc;
  for (const auto& p : a.parts) {
    po += p.pose_own_sum;
    pf += p.pose_frames;
    pt += p.pose_other_sum;
    ptf += p.pose_other_frames;
    pc.hits += p.pose_coverage.hits;
    pc.windows += p.pose_coverage.windows;
  }
  h.pose_own = pf > 0 ? po / static_cast<double>(pf) : kNaN;
  h.pose_other = ptf > 0 ? pt / static_cast<double>(ptf) : kNaN;
  h.pose_cov = pc.percent();
  double path = 0, expected = 0;
  for (const auto& p : a.parts) {
    path += p.path_sum;
    expected += p.source_step * static_cast<double>(p.path_steps);
  }
  h.pace = expected > 0 ? path / expected : kNaN;
  h.local = lw > 0 ? ls / static_cast<double>(lw) : kNaN;
  h.global = df > 0 ? ds / static_cast<double>(df) : kNaN;
  double vs = 0, as = 0, js = 0;
  int nv = 0, na = 0;
  for (const auto& w : a.windows) {
    if (std::isfinite(w.velocity_value)) vs += w.velocity_value, ++nv;
    if (std::isfinite(w.acceleration_value)) as += w.acceleration_value, ++na;
    js += w.jerk_sum / static_cast<double>(a.samples);
  }
  h.vel = nv ? vs / nv : kNaN;
  h.acc = na ? as / na : kNaN;
  h.jerk = a.windows.empty() ? kNaN : js / static_cast<double>(a.windows.size());
  h.jerk_p99 = quantile(a.source_jerk, 0.99);
  SkateSum so, ss;
  for (size_t c = 0; c < a.skate_output.size(); ++c) {
    so += a.skate_output[c];
    ss += a.skate_source[c];
  }
  h.skate_out = so.mean();
  h.skate_moving_share = so.moving_share();
  h.skate_src = ss.mean();
  return h;
}

}  // namespace

Eigen::MatrixXd contact_label_rows(const io::Skeleton& sk, const Eigen::MatrixXd& f) {
  const int J = sk.num_joints(), nc = sk.num_contacts();
  SB_CHECK(f.rows() == sk.num_channels(), "[eval] features have {} channels, the skeleton needs {}", f.rows(),
           sk.num_channels());
  Eigen::MatrixXd l(nc, f.cols());
  for (int c = 0; c < nc; ++c) l.row(c) = f.row(6 * (J + c));
  return l;
}

double feature_skating(const io::Skeleton& sk, const io::Motion& motion, const Eigen::MatrixXd& features) {
  SkateSum all;
  for (const SkateSum& c :
       foot_skating(sk, io::forward_kinematics(sk, motion), contact_label_rows(sk, features), motion.frame_time)) {
    all.speed_sum += c.speed_sum;
    all.frames += c.frames;
  }
  return all.mean();
}

io::json::Value report_json(const EvalAccum& a, const EvalHeader& hd) {
  const Headline h = headline(a);
  using io::json::Value;
  auto str_or_null = [](const std::string& s) { return s.empty() ? Value() : Value(s); };
  Value r = Value::object();
  r.set("model", str_or_null(hd.model));
  r.set("preset", str_or_null(hd.preset));
  r.set("map", str_or_null(hd.map));
  r.set("samples", hd.samples);
  r.set("seed", hd.seed);
  r.set("coverage_gt2gen", num(h.gt2gen));
  r.set("coverage_gen2gt", num(h.gen2gt));
  r.set("global_diversity", num(h.global));
  r.set("local_diversity", num(h.local));
  {
    Value o = Value::object();
    o.set("own", num(h.pose_own));
    o.set("other", num(h.pose_other));
    o.set("coverage", num(h.pose_cov));
    o.set("threshold", kPoseCoverageThreshold);
    r.set("pose_distance", o);
  }
  r.set("pace", num(h.pace));
  if (hd.reconstruction_error.empty()) {
    r.set("reconstruction_error", Value());
  } else {
    Value re = Value::object();
    for (const auto& [name, v] : hd.reconstruction_error) re.set(name, num(v));
    r.set("reconstruction_error", re);
  }
  if (hd.reconstruction_skating.empty()) {
    r.set("reconstruction_skating", Value());
  } else {
    Value rs = Value::object();
    for (const auto& e : hd.reconstruction_skating) {
      Value o = Value::object();
      o.set("output", num(e.output));
      o.set("source", num(e.source));
      o.set("ratio", num(ratio(e.output, e.source)));
      rs.set(e.motion, o);
    }
    r.set("reconstruction_skating", rs);
  }
  auto l2 = [&](bool vel) {
    Value o = Value::object();
    Value sw = Value::array();
    for (const auto& w : a.windows) {
      Value e = Value::object();
      e.set("at", w.sw.from < 0 ? Value() : Value(w.sw.at));
      e.set("from", str_or_null(w.from));
      e.set("to", str_or_null(w.to));
      const FrameWindow fw = vel ? w.velocity : w.acceleration;
      e.set("window", Value::array({Value(fw.begin), Value(fw.end)}));
      e.set("value", num(vel ? w.velocity_value : w.acceleration_value));
      sw.push(e);
    }
    o.set("switches", sw);
    o.set("mean", num(vel ? h.vel : h.acc));
    Value pj = Value::object();
    const int64_t frames = vel ? a.joint_velocity_frames : a.joint_acceleration_frames;
    for (size_t j = 0; j < a.l2_joint_names.size(); ++j)
      pj.set(a.l2_joint_names[j], num(frames > 0 ? (vel ? a.joint_velocity_sum[j] : a.joint_acceleration_sum[j]) /
                                                       static_cast<double>(frames)
                                                 : kNaN));
    o.set("per_joint", pj);
    return o;
  };
  r.set("l2_velocity", l2(true));
  r.set("l2_acceleration", l2(false));
  {
    Value o = Value::object();
    Value ws = Value::array();
    for (const auto& w : a.windows) {
      Value e = Value::object();
      e.set("at", w.sw.from < 0 ? Value() : Value(w.sw.at));
      e.set("window", Value::array({Value(w.jerk.begin), Value(w.jerk.end)}));
      e.set("value", num(w.jerk_sum / static_cast<double>(a.samples)));
      ws.push(e);
    }
    o.set("windows", ws);
    o.set("mean", num(h.jerk));
    o.set("source_p99", num(h.jerk_p99));
    o.set("ratio", num(ratio(h.jerk, h.jerk_p99)));
    r.set("peak_jerk", o);
  }
  {
    Value o = Value::object();
    Value js = Value::array();
    for (size_t c = 0; c < a.contact_names.size(); ++c) {
      Value e = Value::object();
      e.set("joint", a.contact_names[c]);
      e.set("output", num(a.skate_output[c].mean()));
      e.set("source", num(a.skate_source[c].mean()));
      e.set("ratio", num(ratio(a.skate_output[c].mean(), a.skate_source[c].mean())));
      e.set("moving_share", num(a.skate_output[c].moving_share()));
      e.set("labelled_share", num(a.skate_output[c].labelled_share()));
      e.set("source_labelled_share", num(a.skate_source[c].labelled_share()));
      js.push(e);
    }
    o.set("joints", js);
    o.set("output", num(h.skate_out));
    o.set("source", num(h.skate_src));
    o.set("ratio", num(ratio(h.skate_out, h.skate_src)));
    o.set("moving_share", num(h.skate_moving_share));
    r.set("foot_skating", o);
  }
  Value parts = Value::array();
  for (const auto& p : a.parts) {
    Value e = Value::object();
    e.set("source", p.source);
    e.set("start", p.start);
    e.set("frames", p.frames);
    e.set("coverage_gt2gen", num(p.gt2gen.percent()));
    e.set("coverage_gen2gt", num(p.gen2gt.percent()));
    e.set("global_diversity", num(p.dp_frames > 0 ? p.dp_sum / static_cast<double>(p.dp_frames) : kNaN));
    e.set("local_diversity", num(p.local_windows > 0 ? p.local_sum / static_cast<double>(p.local_windows) : kNaN));
    e.set("pose_own", num(p.pose_frames > 0 ? p.pose_own_sum / static_cast<double>(p.pose_frames) : kNaN));
    e.set("pose_other",
          num(p.pose_other_frames > 0 ? p.pose_other_sum / static_cast<double>(p.pose_other_frames) : kNaN));
    e.set("pose_coverage", num(p.pose_coverage.percent()));
    const double pace = p.path_steps > 0 ? p.path_sum / static_cast<double>(p.path_steps) / a.frame_time : kNaN;
    e.set("root_speed", num(pace));
    e.set("source_root_speed", num(p.source_step / a.frame_time));
    parts.push(e);
  }
  r.set("parts", parts);
  Value names = Value::array();
  for (const auto& n : a.l2_joint_names) names.push(n);
  r.set("l2_joints", names);
  r.set("seconds", num(hd.seconds));
  return r;
}

std::string report_table(const EvalAccum& a, const EvalHeader& hd) {
  const Headline h = headline(a);
  std::string s;
  auto row = [&](const std::string& k, const std::string& v) { s += fmt::format("  {:<26} {}\n", k, v); };
  row("samples", std::to_string(hd.samples));
  row("coverage gt2gen (%)", cell(h.gt2gen, 1));
  row("coverage gen2gt (%)", cell(h.gen2gt, 1));
  row("global diversity", cell(h.global));
  row("local diversity", cell(h.local));
  row("pose distance own / other", cell(h.pose_own) + " / " + cell(h.pose_other) + " body heights");
  row("pose coverage (%)",
      cell(h.pose_cov, 1) + fmt::format(" (clip frames within {} body heights)", kPoseCoverageThreshold));
  row("pace", cell(h.pace, 2) + " (the root's horizontal path per frame over the clips')");
  for (const auto& [name, v] : hd.reconstruction_error) row("reconstruction x1e5 " + name, cell(v));
  for (const auto& e : hd.reconstruction_skating)
    row("reconstruction skating " + e.motion,
        cell(e.output) + " m/s (clip " + cell(e.source) + ", ratio " + cell(ratio(e.output, e.source), 2) + ")");
  for (const auto& w : a.windows) {
    const std::string where =
        w.sw.from < 0 ? "centre of " + w.from : fmt::format("{}->{} at {:.1f}", w.from, w.to, w.sw.at);
    row("L2 vel / acc (" + where + ")",
        cell(w.velocity_value * 1e3) + " / " + cell(w.acceleration_value * 1e3) + " mm/frame");
  }
  row("L2 vel / acc (mean)", cell(h.vel * 1e3) + " / " + cell(h.acc * 1e3) + " mm/frame");
  row("peak jerk / source p99", cell(h.jerk * 1e3) + " / " + cell(h.jerk_p99 * 1e3) + " mm/frame^3");
  for (size_t c = 0; c < a.contact_names.size(); ++c)
    row("foot skating " + a.contact_names[c],
        cell(a.skate_output[c].mean()) + " m/s (source " + cell(a.skate_source[c].mean()) + ", ratio " +
            cell(ratio(a.skate_output[c].mean(), a.skate_source[c].mean()), 2) + ", " +
            cell(100 * a.skate_output[c].moving_share(), 0) + " % of it on frames faster than the contact threshold; " +
            cell(100 * a.skate_output[c].labelled_share(), 0) + " % of frames labelled, source " +
            cell(100 * a.skate_source[c].labelled_share(), 0) + " %)");
  row("seconds", cell(hd.seconds, 1));
  return s;
}

}  // namespace sb::model
