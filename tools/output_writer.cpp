// The shared output path of generate, blend and reconstruct (tools/output_writer.h).
#include "tools/output_writer.h"

#include <cmath>
#include <cstdio>
#include <set>

#include "io/atomic_file.h"
#include "io/bvh.h"
#include "model/foot_fix.h"
#include "model/json.h"
#include "tools/view_page.h"

namespace sb::cli {

namespace {

using model::json::Value;

const char* kInferenceSection = "§9 inference and export";

std::string base_name(const std::string& p) {
  const auto slash = p.find_last_of('/');
  return slash == std::string::npos ? p : p.substr(slash + 1);
}

bool ends_with_bvh(const std::string& s) {
  if (s.size() < 4) return false;
  std::string e = s.substr(s.size() - 4);
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e == ".bvh";
}

// "[options] unknown option 'x'" -> "unknown option 'x'": the verb's own tag goes in front instead.
std::string untagged(const std::string& msg) {
  if (!msg.empty() && msg[0] == '[') {
    const auto close = msg.find("] ");
    if (close != std::string::npos) return msg.substr(close + 2);
  }
  return msg;
}

// Finite numbers as numbers, anything else as null (JSON has no NaN; the report should never hold one,
// but a sidecar must still be written if it does).
Value num(double v) { return std::isfinite(v) ? Value(v) : Value(); }

std::string fixed6(double v) {
  std::string s = fmt::format("{:.6f}", v);
  if (s == "-0.000000") s = "0.000000";  // a tiny negative generator output is still "no contact"
  return s;
}

// The options a --set may change: the §9 ones (what training does not depend on).
std::string inference_option_names() {
  std::string s;
  for (const auto& spec : model::option_specs())
    if (spec.section == kInferenceSection) (s += s.empty() ? "" : ", ") += spec.name;
  return s;
}

}  // namespace

const char* InferenceFlags::help =
    "  -o, --output OUT.bvh    the output; also writes OUT.json (sidecar: map, seed, model id, options, switch\n"
    "                          points, foot-fix report) and OUT.contacts.csv (frame, one column per contact)\n"
    "  --force                 overwrite existing outputs (without it nothing is written if any exists)\n"
    "  --no-foot-fix           skip the foot-contact fix (same as --set foot_fix=off)\n"
    "  --keep-raw              also write OUT.raw.bvh, the motion before the foot fix\n"
    "  --view                  also write OUT.html, a self-contained page that plays OUT.bvh with the id\n"
    "                          map's timeline and the foot contacts (skelblend view --help)\n"
    "  --set NAME=VALUE        an inference/export option (repeatable): infer_noise, root_start, export_rig,\n"
    "                          dropped_pose, skeleton_from, export_units, foot_fix, foot_fix_iters,\n"
    "                          foot_fix_lr, foot_fix_window (skelblend options lists their values)\n";

void InferenceFlags::declare(Args& a) {
  a.option("output", &out)
      .short_alias('o', "output")
      .flag("force", &force)
      .flag("no-foot-fix", &no_foot_fix)
      .flag("keep-raw", &keep_raw)
      .flag("view", &view)
      .repeated("set", &sets);
}

void InferenceFlags::require_output(const std::string& verb) const {
  if (out.empty()) throw UsageError(fmt::format("[{}] needs -o OUT.bvh", verb));
}

OutputFiles InferenceFlags::files(int index, int count) const {
  OutputFiles f = output_files(out, keep_raw, index, count);
  if (view) f.view = view_page_path(f.bvh);
  return f;
}

std::vector<std::string> OutputFiles::all() const {
  std::vector<std::string> v{bvh, json, csv};
  if (!raw.empty()) v.push_back(raw);
  if (!view.empty()) v.push_back(view);
  return v;
}

OutputFiles output_files(const std::string& out, bool keep_raw, int index, int count) {
  const bool bvh = ends_with_bvh(out);
  std::string stem = bvh ? out.substr(0, out.size() - 4) : out;
  const std::string ext = bvh ? out.substr(out.size() - 4) : "";
  if (index >= 0) {
    const int width = std::max<int>(3, static_cast<int>(std::to_string(std::max(count - 1, 0)).size()));
    stem += fmt::format("_{:0{}d}", index, width);
  }
  OutputFiles f;
  f.bvh = stem + ext;
  f.json = stem + ".json";
  f.csv = stem + ".contacts.csv";
  if (keep_raw) f.raw = stem + ".raw.bvh";
  return f;
}

void check_outputs(const std::string& verb, const std::vector<OutputFiles>& outputs, const std::string& model_path,
                   bool force) {
  std::set<std::string> seen;
  for (const auto& o : outputs)
    if (!o.view.empty()) (void)viewer_dir(verb);  // --view without three.js fails before any work
  for (const auto& o : outputs)
    for (const auto& p : o.all()) {
      if (!seen.insert(p).second) throw sb::Error(fmt::format("[{}] {} would be written twice", verb, p));
      io::check_output_path(p, force ? io::Replace::regular : io::Replace::never, {{model_path, "model file"}},
                            verb.c_str());
    }
}

model::Model load_for_inference(const std::string& verb, const std::string& model_path, const InferenceFlags& f,
                                std::vector<std::pair<std::string, std::string>>* changed) {
  // The --set arguments are checked before the (slower) model load, so a typo fails at once.
  model::Options probe;
  for (const auto& s : f.sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0)
      throw UsageError(fmt::format("[{}] --set expects NAME=VALUE, got '{}'", verb, s));
    const std::string name = s.substr(0, eq);
    try {
      const model::OptionSpec& spec = model::option_spec(name);
      if (spec.section != kInferenceSection)
        throw UsageError(
            fmt::format("[{}] --set {}: '{}' is a training option ({}), fixed in the model; {} accepts "
                        "only the §9 inference and export options: {}",
                        verb, s, name, spec.section, verb, inference_option_names()));
      probe.assign(s);
    } catch (const UsageError&) {
      throw;
    } catch (const sb::Error& e) {
      throw UsageError(fmt::format("[{}] --set {}: {}", verb, s, untagged(e.message())));
    }
  }
  model::Model m = model::load_model(model_path);
  const model::Options stored = m.options;
  for (const auto& s : f.sets) m.options.assign(s);
  if (f.no_foot_fix) m.options.set("foot_fix", "off");
  if (m.options.str("skeleton_from") != "dominant") {
    const int64_t k = m.options.i64("skeleton_from");
    if (k >= m.K())
      throw sb::Error(
          fmt::format("[{}] skeleton_from={}: {} has {} motions (0..{})", verb, k, model_path, m.K(), m.K() - 1));
  }
  if (changed) {
    changed->clear();
    const auto a = stored.items(), b = m.options.items();
    for (size_t i = 0; i < a.size(); ++i)
      if (a[i].second != b[i].second) changed->push_back(b[i]);
  }
  return m;
}

int resolve_motion(const std::string& verb, const model::Model& m, const std::string& model_path,
                   const std::string& arg) {
  const auto names = m.names();
  const bool digits = !arg.empty() && arg.find_first_not_of("0123456789") == std::string::npos;
  if (digits) {
    // Long digit strings are simply out of range: compare as text length first (no overflow).
    if (arg.size() <= 9) {
      const int k = std::stoi(arg);
      if (k < m.K()) return k;
    }
    throw sb::Error(fmt::format("[{}] motion {} is not in {} (it has {}: {})", verb, arg, model_path, m.K(),
                                fmt::join(names, ", ")));
  }
  for (size_t k = 0; k < names.size(); ++k)
    if (names[k] == arg) return static_cast<int>(k);
  throw sb::Error(fmt::format("[{}] motion '{}' is not in {} (it has {}: {})", verb, arg, model_path, m.K(),
                              fmt::join(names, ", ")));
}

void write_outputs(model::Model& m, const model::SampleResult& r, const OutputRecord& rec, const OutputFiles& files) {
  const std::string& verb = rec.verb;
  const model::DecodedOutput d = model::decode_output(m, r);
  const model::TrainedMotion& tm = m.motions[d.skeleton_motion];
  const io::Skeleton& sk = tm.skeleton;
  const Eigen::MatrixXd& contacts = d.decoded.contacts;
  const int T = d.decoded.motion.frames;

  // The foot fix works on the decoded motion of the kept joints; export then adds the dropped ones.
  const bool fix = m.options.flag("foot_fix");
  model::FootFixReport report;
  io::Motion final_motion = d.decoded.motion;
  if (fix) {
    model::FootFixOptions fo;
    fo.iterations = static_cast<int>(m.options.i64("foot_fix_iters"));
    fo.lr = m.options.f64("foot_fix_lr");
    fo.window = static_cast<int>(m.options.i64("foot_fix_window"));
    model::FootFixResult res = model::fix_foot_contacts(sk, d.decoded.motion, contacts, fo);
    final_motion = std::move(res.motion);
    report = std::move(res.report);
  }
  const io::BvhData bvh = model::export_output(m, d, final_motion, files.bvh);
  const std::string bvh_text = io::format_bvh(bvh);
  std::string raw_text;
  if (!files.raw.empty()) raw_text = io::format_bvh(model::export_output(m, d, d.decoded.motion, files.raw));

  // Contact CSV: channel 0 of each contact entity, as the generator produced it (before any fix).
  std::string csv = "frame";
  for (int c = 0; c < sk.num_contacts(); ++c) csv += "," + sk.names[sk.contacts[c]];
  csv += "\n";
  for (int t = 0; t < T; ++t) {
    csv += std::to_string(t);
    for (int c = 0; c < sk.num_contacts(); ++c) (csv += ",") += fixed6(contacts(c, t));
    csv += "\n";
  }

  // Sidecar. File names only, never directories: the same command elsewhere gives the same bytes.
  const model::IdMap& map = *rec.map;
  Value side = Value::object();
  side.set("skelblend", SKELBLEND_VERSION);
  side.set("verb", verb);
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
  side.set("frames", static_cast<int64_t>(T));
  side.set("frame_time", tm.frame_time);
  Value levels = Value::array();
  for (auto L : r.levels) levels.push(L);
  side.set("levels", levels);
  side.set("dominant", static_cast<int64_t>(r.dominant));
  side.set("skeleton_motion", static_cast<int64_t>(d.skeleton_motion));
  Value sp = Value::array(), sw = Value::array();
  for (double b : map.switch_points()) sp.push(b);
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
  ff.set("applied", fix);
  if (fix) {
    ff.set("iterations", static_cast<int64_t>(report.iterations));
    ff.set("loss_first", num(report.loss_first));
    ff.set("loss_last", num(report.loss_last));
    Value cs = Value::array();
    for (const auto& c : report.contacts) {
      Value o = Value::object();
      o.set("joint", c.name);
      o.set("runs", static_cast<int64_t>(c.runs));
      o.set("contact_frames", static_cast<int64_t>(c.contact_frames));
      o.set("slide_before", num(c.slide_before));
      o.set("slide_after", num(c.slide_after));
      o.set("step_before", num(c.step_before));
      o.set("step_after", num(c.step_after));
      cs.push(o);
    }
    ff.set("contacts", cs);
  }
  side.set("foot_fix", ff);
  Value fl = Value::object();
  fl.set("bvh", base_name(files.bvh));
  fl.set("contacts", base_name(files.csv));
  fl.set("raw", files.raw.empty() ? Value() : Value(base_name(files.raw)));
  side.set("files", fl);
  Value ov = Value::object();
  for (const auto& [k, v] : rec.inference_overrides) ov.set(k, v);
  side.set("inference_overrides", ov);
  side.set("options", m.options.to_json_value());
  const std::string side_text = model::json::dump(side, 2) + "\n";

  // Everything is computed: now the writes, as one set: all four files land, or none does (a rerun
  // then finds no half of an output in its way).
  io::OutputSet set(verb.c_str(), rec.force ? io::Replace::regular : io::Replace::never);
  set.stage(files.bvh, bvh_text);
  set.stage(files.json, side_text);
  set.stage(files.csv, csv);
  if (!files.raw.empty()) set.stage(files.raw, raw_text);
  if (!files.view.empty()) {
    // The page is built from the texts being written (not re-read from disk), so it joins the set.
    ViewSource src;
    src.motions.push_back(view_motion(files.bvh, bvh_text));
    src.sidecar_path = files.json;
    src.sidecar = side_text;
    src.contacts_path = files.csv;
    src.contacts = csv;
    set.stage(files.view, build_view_page(verb, src, viewer_dir(verb)));
  }
  set.commit();

  const double fps = 1.0 / tm.frame_time;
  std::string fix_text = "foot fix off";
  if (fix) {
    double before = 0, after = 0;
    for (const auto& c : report.contacts) {
      before = std::max(before, c.slide_before);
      after = std::max(after, c.slide_after);
    }
    fix_text = report.iterations == 0 ? "foot fix: no contact frames"
                                      : fmt::format("foot-fixed, contact slide {:.4f} -> {:.4f} m", before, after);
  }
  std::printf("[%s] wrote %s: %d frames at %.4g fps, %zu joints (rig %s), %s\n", verb.c_str(), files.bvh.c_str(), T,
              fps, bvh.skeleton.joints.size(), m.options.str("export_rig").c_str(), fix_text.c_str());
  std::string mt = map.from_weights() ? fmt::format("weights over {} frames", map.frames) : map.to_string();
  if (mt.size() > 60) mt = mt.substr(0, 57) + "...";
  std::printf("[%s] wrote %s: sidecar (map %s, seed %s, model %s)\n", verb.c_str(), files.json.c_str(), mt.c_str(),
              rec.seed ? std::to_string(*rec.seed).c_str() : "none (z*)", m.id.c_str());
  std::printf("[%s] wrote %s: %d contacts x %d frames\n", verb.c_str(), files.csv.c_str(), sk.num_contacts(), T);
  if (!files.raw.empty())
    std::printf("[%s] wrote %s: the motion before the foot fix\n", verb.c_str(), files.raw.c_str());
  std::fflush(stdout);
  if (!files.view.empty())
    std::printf("[%s] wrote %s: viewer page, 1 motion(s), id-map timeline, foot contacts\n", verb.c_str(),
                files.view.c_str());
  std::fflush(stdout);
}

}  // namespace sb::cli
