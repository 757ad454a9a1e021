// Decoding, foot fix, export and the sidecar of one inference output, in memory (api/output.h).
#include "api/output.h"
#include "base/text.h"

#include <cmath>

#include "io/features.h"
#include "io/fk.h"
#include "io/gltf_writer.h"
#include "io/json.h"
#include "model/config/settings.h"
#include "model/eval/kinematic_metrics.h"

namespace sb::api {

namespace {

using io::json::Value;

// Finite numbers as numbers, anything else as null (JSON has no NaN; the report should never hold one,
// but a sidecar must still be written if it does).
Value num(double v) { return std::isfinite(v) ? Value(v) : Value(); }

std::string fixed6(double v) {
  std::string s = fmt::format("{:.6f}", v);
  if (s == "-0.000000") s = "0.000000";  // a tiny negative generator output is still "no contact"
  return s;
}

}  // namespace

using text::base_name;

double training_jerk_p99(const model::Model& m) {
  const model::Settings st(m.options);
  std::vector<double> all;
  for (const model::TrainedMotion& tm : m.motions) {
    const io::Motion mo = io::decode_features(tm.skeleton, tm.features, tm.begin, tm.frame_time, st.rot6d).motion;
    const std::vector<double> j = model::jerk_values(io::forward_kinematics(tm.skeleton, mo), {0, mo.frames});
    all.insert(all.end(), j.begin(), j.end());
  }
  const double q = model::quantile(all, 0.99);
  return std::isfinite(q) ? q : 0.0;
}

BuiltOutput build_output(const model::Model& m, const model::SampleResult& r, const std::vector<double>& switches) {
  BuiltOutput b;
  b.decoded = model::decode_output(m, r);
  b.final_motion = b.decoded.decoded.motion;
  // The smoothing and the foot fix work on the decoded motion of the kept joints; export then adds the
  // dropped ones. Smoothing first: the fix then plants the feet of the smoothed legs.
  const model::Settings st(m.options);
  const double p99 = (st.transition_smooth && !switches.empty()) || st.foot_fix ? training_jerk_p99(m) : 0.0;
  b.smoothing_on = st.transition_smooth;
  if (st.transition_smooth && !switches.empty()) {
    model::TransitionSmoothOptions so;
    so.target_jerk = p99;
    so.pose_margin = st.transition_margin;
    b.smoothing_target = p99;
    model::TransitionSmoothResult sr = model::smooth_transitions(b.motion_of(m).skeleton, b.final_motion, switches, so);
    b.final_motion = std::move(sr.motion);
    b.smoothing = std::move(sr.windows);
  }
  b.foot_fixed = st.foot_fix.has_value();
  if (b.foot_fixed) {
    model::FootFixOptions fo = st.foot_fix_options();
    fo.jerk_floor = 0.5 * p99;
    model::FootFixResult res =
        model::fix_foot_contacts(b.motion_of(m).skeleton, b.final_motion, b.decoded.decoded.contacts, fo);
    b.final_motion = std::move(res.motion);
    b.report = std::move(res.report);
  }
  return b;
}

io::BvhData output_bvh(const model::Model& m, const BuiltOutput& b, bool raw, const std::string& path) {
  return model::export_output(m, b.decoded, raw ? b.decoded.decoded.motion : b.final_motion, path);
}

std::string contacts_csv(const model::Model& m, const BuiltOutput& b) {
  const io::Skeleton& sk = b.motion_of(m).skeleton;
  const Eigen::MatrixXd& contacts = b.decoded.decoded.contacts;
  std::string csv = "frame";
  for (int c = 0; c < sk.num_contacts(); ++c) csv += "," + sk.names[sk.contacts[c]];
  csv += "\n";
  for (int t = 0; t < b.decoded.decoded.motion.frames; ++t) {
    csv += std::to_string(t);
    for (int c = 0; c < sk.num_contacts(); ++c) (csv += ",") += fixed6(contacts(c, t));
    csv += "\n";
  }
  return csv;
}

std::string sidecar_json(const model::Model& m, const model::SampleResult& r, const BuiltOutput& b,
                         const OutputRecord& rec, const SidecarFiles& files) {
  // File names only, never directories: the same command elsewhere gives the same bytes.
  const model::IdMap& map = *rec.map;
  Value side = Value::object();
  side.set("skelblend", SKELBLEND_VERSION);
  side.set("verb", rec.verb);
  Value model = Value::object();
  model.set("file", base_name(rec.model_path));
  model.set("id", m.id);
  Value names = Value::array();
  for (const auto& n : m.names()) names.push(n);
  model.set("motions", names);
  side.set("model", model);
  if (rec.motion) side.set("motion", static_cast<int64_t>(*rec.motion));
  side.set("seed", rec.seed ? Value(*rec.seed) : Value());
  if (rec.count > 1) {
    side.set("index", static_cast<int64_t>(rec.index));
    side.set("count", static_cast<int64_t>(rec.count));
  }
  side.set("map_text", map.from_weights() ? Value() : Value(map.to_string()));
  side.set("map", map.to_json());
  side.set("frames", static_cast<int64_t>(b.decoded.decoded.motion.frames));
  side.set("frame_time", b.motion_of(m).frame_time);
  Value levels = Value::array();
  for (auto L : r.levels) levels.push(L);
  side.set("levels", levels);
  side.set("dominant", static_cast<int64_t>(r.dominant));
  side.set("skeleton_motion", static_cast<int64_t>(b.decoded.skeleton_motion));
  Value sp = Value::array(), sw = Value::array();
  for (double at : map.switch_points()) sp.push(at);
  for (const auto& s : map.switches) {
    Value o = Value::object();
    o.set("at", s.at);
    o.set("from", static_cast<int64_t>(s.from));
    o.set("to", static_cast<int64_t>(s.to));
    o.set("kind", model::transition_name(s.kind));
    o.set("start", s.start);
    o.set("frames", s.frames);
    sw.push(o);
  }
  side.set("switch_points", sp);
  side.set("switches", sw);
  Value ff = Value::object();
  ff.set("applied", b.foot_fixed);
  if (b.foot_fixed) {
    ff.set("method", b.report.method);
    if (b.report.method == "ganimator") {
      ff.set("iterations", static_cast<int64_t>(b.report.iterations));
      ff.set("loss_first", num(b.report.loss_first));
      ff.set("loss_last", num(b.report.loss_last));
    } else {
      ff.set("changed_frames", static_cast<int64_t>(b.report.changed_frames));
      ff.set("residual_max", num(b.report.residual_max));
      ff.set("jerk_added_max", num(b.report.jerk_added_max));
      ff.set("pose_change_max", num(b.report.pose_change_max));
      ff.set("root_glide", b.report.root_glide);
      ff.set("root_shift_max", num(b.report.root_shift_max));
      ff.set("root_speed_change_max", num(b.report.root_speed_change_max));
    }
    Value cs = Value::array();
    for (const auto& c : b.report.contacts) {
      Value o = Value::object();
      o.set("joint", c.name);
      o.set("runs", static_cast<int64_t>(c.runs));
      o.set("contact_frames", static_cast<int64_t>(c.contact_frames));
      o.set("pinned_frames", static_cast<int64_t>(c.pinned_frames));
      if (b.report.method == "robust") {
        o.set("dropped_runs", static_cast<int64_t>(c.dropped_runs));
        o.set("reverted_runs", static_cast<int64_t>(c.reverted_runs));
      }
      o.set("slide_before", num(c.slide_before));
      o.set("slide_after", num(c.slide_after));
      o.set("step_before", num(c.step_before));
      o.set("step_after", num(c.step_after));
      cs.push(o);
    }
    ff.set("contacts", cs);
  }
  side.set("foot_fix", ff);
  Value ts = Value::object();
  ts.set("applied", b.smoothing_on);
  if (b.smoothing_on) {
    ts.set("target_jerk", num(b.smoothing_target));
    Value ws = Value::array();
    for (const auto& w : b.smoothing) {
      Value o = Value::object();
      o.set("at", w.at);
      o.set("smoothed", w.smoothed);
      o.set("jerk_before", num(w.jerk_before));
      o.set("jerk_after", num(w.jerk_after));
      o.set("pose_change", num(w.pose_change));
      o.set("limbs", w.limbs);
      ws.push(o);
    }
    ts.set("windows", ws);
  }
  side.set("transition_smooth", ts);
  Value fl = Value::object();
  fl.set(io::is_glb_path(files.bvh) ? "glb" : "bvh", base_name(files.bvh));
  fl.set("contacts", base_name(files.csv));
  fl.set("raw", files.raw.empty() ? Value() : Value(base_name(files.raw)));
  side.set("files", fl);
  Value ov = Value::object();
  for (const auto& [k, v] : rec.inference_overrides) ov.set(k, v);
  side.set("inference_overrides", ov);
  side.set("options", m.options.to_json_value());
  return io::json::dump(side, 2) + "\n";
}

}  // namespace sb::api
