// The shared output path of generate, blend and reconstruct (tools/output_writer.h).
#include "tools/output_writer.h"

#include <cmath>
#include <cstdio>
#include <set>

#include "base/text.h"
#include "io/atomic_file.h"
#include "io/bvh.h"
#include "io/export.h"
#include "io/gltf_writer.h"
#include "io/json.h"
#include "io/run_journal.h"
#include "kernels/cuda_backend.h"
#include "model/config/options.h"
#include "tools/view_page.h"

namespace sb::cli {

namespace {

bool ends_with_bvh(const std::string& s) {
  if (s.size() < 4) return false;
  std::string e = s.substr(s.size() - 4);
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e == ".bvh";
}

// The GLB of one output motion: in metres (io::gltf_metres_per_unit of the BVH's unit), +Y up,
// the contacts as the CSV has them (6 decimals), the sidecar's facts in asset.extras.
std::string glb_of(const io::BvhData& bvh, const model::Model& m, const api::BuiltOutput& built,
                   const std::string& side_text) {
  const model::TrainedMotion& tm = built.motion_of(m);
  const io::Skeleton& sk = tm.skeleton;
  io::GltfOptions g;
  g.metres_per_unit = io::gltf_metres_per_unit(
      tm.rig, io::parse_export_units(m.options.str("export_units")) == io::ExportUnits::metres);
  g.up = tm.rig.up;
  const std::string name = text::base_name(bvh.path);
  g.animation = io::is_glb_path(name) ? name.substr(0, name.size() - 4) : name;
  g.asset_extras = io::json::parse(side_text);
  const Eigen::MatrixXd& c = built.decoded.decoded.contacts;
  for (int k = 0; k < sk.num_contacts(); ++k) g.contact_names.push_back(sk.names[sk.contacts[k]]);
  for (int t = 0; t < bvh.frames; ++t)
    for (int k = 0; k < sk.num_contacts(); ++k)
      g.contacts.push_back(t < c.cols() ? std::round(c(k, t) * 1e6) / 1e6 : 0.0);
  return io::format_glb(bvh, g);
}

}  // namespace

std::string InferenceFlags::help() {
  // The --set list: every inference/export option of the table, wrapped as the lines above it are.
  const std::string indent(26, ' ');
  std::string set = "  --set NAME=VALUE        an inference/export option (repeatable):";
  std::vector<std::string> words;
  for (const auto& spec : model::option_specs())
    if (spec.section_id == model::OptionSection::inference) words.push_back(spec.name + ",");
  if (!words.empty()) words.back().pop_back();
  for (const char* w : {"(skelblend", "options", "lists", "them)"}) words.push_back(w);
  size_t width = set.size();
  for (const auto& w : words) {
    if (width + 1 + w.size() > 106) {
      set += "\n" + indent + w;
      width = indent.size() + w.size();
    } else {
      set += " " + w;
      width += 1 + w.size();
    }
  }
  return std::string(
             "  -o, --output OUT.bvh    the output; also writes OUT.json (sidecar: map, seed, model id, options, "
             "switch\n"
             "                          points, foot-fix report) and OUT.contacts.csv (frame, one column per contact)\n"
             "  --format F              bvh (default) | glb: binary glTF 2.0 with the rig, the animation, the "
             "contacts\n"
             "                          and the sidecar's facts (docs/gltf-output.md); -o OUT.glb chooses glb too\n"
             "  --force                 overwrite existing outputs (without it nothing is written if any exists)\n"
             "  --no-foot-fix           skip the foot-contact fix (same as --set foot_fix=off; foot_fix=ganimator is\n"
             "                          GANimator's method, the default robust one never adds jerk: "
             "docs/foot-fix.md)\n"
             "  --keep-raw              also write OUT.raw.bvh, the motion before the foot fix\n"
             "  --view                  also write OUT.html, a self-contained page that plays OUT.bvh with the id\n"
             "                          map's timeline and the foot contacts (skelblend view --help)\n") +
         set + "\n" +
         "  --device D              cpu (default) | cuda | auto (cuda when this build and machine have it): where\n"
         "                          the generator runs; cuda output differs from cpu by float rounding only\n";
}

void InferenceFlags::declare(Args& a) {
  a.option("output", &out)
      .short_alias('o', "output")
      .option("format", &format)
      .check("format", one_of({"bvh", "glb"}))
      .flag("force", &force)
      .flag("no-foot-fix", &no_foot_fix)
      .flag("keep-raw", &keep_raw)
      .flag("view", &view)
      .repeated("set", &sets)
      .option("device", &device);
}

void InferenceFlags::require_output(const std::string& verb) const {
  if (out.empty()) throw UsageError(fmt::format("[{}] needs -o OUT.bvh", verb));
  (void)wants_glb(verb, out, format);
}

bool wants_glb(const std::string& verb, const std::string& out, const std::string& format) {
  if (!format.empty() && format != "bvh" && format != "glb")
    throw UsageError(fmt::format("[{}] --format must be bvh or glb, got '{}'", verb, format));
  if (format == "glb" && ends_with_bvh(out))
    throw UsageError(fmt::format("[{}] --format glb contradicts {}: name the output OUT.glb", verb, out));
  if (format == "bvh" && io::is_glb_path(out))
    throw UsageError(fmt::format("[{}] --format bvh contradicts {}: name the output OUT.bvh", verb, out));
  return format == "glb" || (format.empty() && io::is_glb_path(out));
}

OutputFiles InferenceFlags::files(int index, int count) const {
  OutputFiles f = output_files(out, keep_raw, index, count, wants_glb("output", out, format));
  if (view) f.view = view_page_path(f.bvh);
  return f;
}

std::vector<std::string> OutputFiles::all() const {
  std::vector<std::string> v{bvh, json, csv};
  if (!raw.empty()) v.push_back(raw);
  if (!view.empty()) v.push_back(view);
  return v;
}

OutputFiles output_files(const std::string& out, bool keep_raw, int index, int count, bool glb) {
  glb = glb || io::is_glb_path(out);
  const bool known = ends_with_bvh(out) || io::is_glb_path(out);
  std::string stem = known ? out.substr(0, out.size() - 4) : out;
  const std::string ext = known ? out.substr(out.size() - 4) : "";
  if (index >= 0) {
    const int width = std::max<int>(3, static_cast<int>(std::to_string(std::max(count - 1, 0)).size()));
    stem += fmt::format("_{:0{}d}", index, width);
  }
  OutputFiles f;
  f.bvh = stem + ext;
  f.json = stem + ".json";
  f.csv = stem + ".contacts.csv";
  f.glb = glb;
  if (keep_raw) f.raw = stem + (glb ? ".raw.glb" : ".raw.bvh");
  return f;
}

void check_outputs(const std::string& verb, const std::vector<OutputFiles>& outputs, const std::string& model_path,
                   bool force) {
  std::set<std::string> seen;
  io::note_input(model_path, "the model file");
  for (const auto& o : outputs)
    if (!o.view.empty()) (void)viewer_dir(verb);  // --view without three.js fails before any work
  for (const auto& o : outputs)
    for (const auto& p : o.all()) {
      if (!seen.insert(p).second) throw sb::Error(fmt::format("[{}] {} would be written twice", verb, p));
      io::check_output_path(p, force ? io::Replace::regular : io::Replace::never, {{model_path, "model file"}},
                            verb.c_str());
    }
}

std::shared_ptr<const api::OpenedModel> load_for_inference(const std::string& verb, const std::string& model_path,
                                                           const InferenceFlags& f) {
  std::vector<std::string> sets = f.sets;
  if (f.no_foot_fix) sets.push_back("foot_fix=off");
  if (f.device != "auto" && f.device != "cpu" && f.device != "cuda")
    throw UsageError(fmt::format("[{}] --device must be cpu, cuda or auto, got '{}'", verb, f.device));
  const Device dev = f.device == "cuda" || (f.device == "auto" && cuda::available()) ? Device::CUDA : Device::CPU;
  try {
    return api::open_model(verb, model_path, sets, dev);
  } catch (const api::SettingError& e) {
    throw UsageError(e.message());
  }
}

void write_outputs(const api::OpenedModel& om, const api::Inference& inf, const OutputFiles& files, bool force) {
  const model::Model& m = om.model;
  const api::OutputRecord& rec = inf.record;
  const std::string& verb = rec.verb;
  const model::IdMap& map = *rec.map;
  const model::TrainedMotion& tm = inf.built.motion_of(m);
  const io::Skeleton& sk = tm.skeleton;
  const int T = inf.built.final_motion.frames;
  const bool fix = inf.built.foot_fixed;
  const model::FootFixReport& report = inf.built.report;
  const io::BvhData bvh = api::output_bvh(m, inf.built, /*raw=*/false, files.bvh);
  const std::string bvh_text = io::format_bvh(bvh);
  const std::string csv = api::contacts_csv(m, inf.built);
  const std::string side_text = api::sidecar_of(om, inf, {files.bvh, files.csv, files.raw});
  std::string raw_text, raw_glb;
  if (!files.raw.empty()) {
    const io::BvhData raw = api::output_bvh(m, inf.built, /*raw=*/true, files.raw);
    raw_text = io::format_bvh(raw);
    if (files.glb) raw_glb = glb_of(raw, m, inf.built, side_text);
  }
  // With glb the motion files are binary glTF; the page still gets the BVH text of the same motion.
  const std::string motion_bytes = files.glb ? glb_of(bvh, m, inf.built, side_text) : bvh_text;

  // Everything is computed: now the writes, as one set: all four files land, or none does (a rerun
  // then finds no half of an output in its way).
  io::OutputSet set(verb.c_str(), force ? io::Replace::regular : io::Replace::never);
  set.stage(files.bvh, motion_bytes);
  set.stage(files.json, side_text);
  set.stage(files.csv, csv);
  if (!files.raw.empty()) set.stage(files.raw, files.glb ? raw_glb : raw_text);
  if (!files.view.empty()) {
    // The page is built from the texts being written (not re-read from disk), so it joins the set.
    ViewSource src;
    src.motions.push_back(view_motion(files.bvh, bvh_text));
    src.sidecar_path = files.json;
    src.sidecar = side_text;
    src.contacts_path = files.csv;
    src.contacts = csv;
    if (!files.raw.empty()) src.raw = view_motion(files.raw, raw_text);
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
    int runs = 0, reverted = 0;
    for (const auto& c : report.contacts) runs += c.runs, reverted += c.reverted_runs;
    if (report.method == "robust")
      fix_text = runs == 0 ? fmt::format("foot fix: nothing pinned ({} runs left raw by the check)", reverted)
                           : fmt::format("foot-fixed (robust, {} runs, {} left raw), contact slide {:.4f} -> {:.4f} m",
                                         runs, reverted, before, after);
    else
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
