// The shared output path of generate, blend and reconstruct (tools/output_writer.h).
#include "tools/output_writer.h"

#include <sys/stat.h>

#include <cstdio>
#include <set>

#include "io/atomic_file.h"
#include "io/bvh.h"

namespace sb::cli {

namespace {

std::string dir_name(const std::string& p) {
  const auto slash = p.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : p.substr(0, slash);
}

bool ends_with_bvh(const std::string& s) {
  if (s.size() < 4) return false;
  std::string e = s.substr(s.size() - 4);
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e == ".bvh";
}

}  // namespace

const char* InferenceFlags::help =
    "  -o, --output OUT.bvh    the output; also writes OUT.json (sidecar: map, seed, model id, options, switch\n"
    "                          points, foot-fix report) and OUT.contacts.csv (frame, one column per contact)\n"
    "  --force                 overwrite existing outputs (without it nothing is written if any exists)\n"
    "  --no-foot-fix           skip the foot-contact fix (same as --set foot_fix=off)\n"
    "  --keep-raw              also write OUT.raw.bvh, the motion before the foot fix\n"
    "  --set NAME=VALUE        an inference/export option (repeatable): infer_noise, root_start, export_rig,\n"
    "                          dropped_pose, skeleton_from, export_units, foot_fix, foot_fix_iters,\n"
    "                          foot_fix_lr, foot_fix_window (skelblend options lists their values)\n";

void InferenceFlags::declare(Args& a) {
  a.option("output", &out)
      .short_alias('o', "output")
      .flag("force", &force)
      .flag("no-foot-fix", &no_foot_fix)
      .flag("keep-raw", &keep_raw)
      .repeated("set", &sets);
}

void InferenceFlags::require_output(const std::string& verb) const {
  if (out.empty()) throw UsageError(fmt::format("[{}] needs -o OUT.bvh", verb));
}

std::vector<std::string> OutputFiles::all() const {
  std::vector<std::string> v{bvh, json, csv};
  if (!raw.empty()) v.push_back(raw);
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
  struct stat ms {};
  const bool have_model = ::stat(model_path.c_str(), &ms) == 0;
  std::set<std::string> seen;
  for (const auto& o : outputs)
    for (const auto& p : o.all()) {
      if (!seen.insert(p).second) throw sb::Error(fmt::format("[{}] {} would be written twice", verb, p));
      struct stat st {};
      const std::string dir = dir_name(p);
      if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
        throw sb::Error(fmt::format("[{}] {}: the directory '{}' does not exist (nothing was written)", verb, p, dir));
      if (::stat(p.c_str(), &st) != 0) {
        if (io::path_exists(p) && !force)  // a dangling symbolic link is still something to overwrite
          throw sb::Error(fmt::format("[{}] {} exists; pass --force to overwrite it (nothing was written)", verb, p));
        continue;
      }
      if (have_model && st.st_dev == ms.st_dev && st.st_ino == ms.st_ino)
        throw sb::Error(fmt::format("[{}] {} is the model file; choose another output name", verb, p));
      if (S_ISDIR(st.st_mode)) throw sb::Error(fmt::format("[{}] {} is a directory", verb, p));
      if (!force)
        throw sb::Error(fmt::format("[{}] {} exists; pass --force to overwrite it (nothing was written)", verb, p));
    }
}

std::shared_ptr<const api::OpenedModel> load_for_inference(const std::string& verb, const std::string& model_path,
                                                          const InferenceFlags& f) {
  std::vector<std::string> sets = f.sets;
  if (f.no_foot_fix) sets.push_back("foot_fix=off");
  try {
    return api::open_model(verb, model_path, sets);
  } catch (const api::SettingError& e) {
    throw UsageError(e.message());
  }
}

void write_outputs(const api::OpenedModel& om, const api::Inference& inf, const OutputFiles& files) {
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
  std::string raw_text;
  if (!files.raw.empty()) raw_text = io::format_bvh(api::output_bvh(m, inf.built, /*raw=*/true, files.raw));
  const std::string csv = api::contacts_csv(m, inf.built);
  const std::string side_text = api::sidecar_of(om, inf, {files.bvh, files.csv, files.raw});

  // Everything is computed: now the writes, each atomic.
  const double fps = 1.0 / tm.frame_time;
  io::write_file_atomic(files.bvh, bvh_text, verb.c_str());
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
  io::write_file_atomic(files.json, side_text, verb.c_str());
  std::string mt = map.from_weights() ? fmt::format("weights over {} frames", map.frames) : map.to_string();
  if (mt.size() > 60) mt = mt.substr(0, 57) + "...";
  std::printf("[%s] wrote %s: sidecar (map %s, seed %s, model %s)\n", verb.c_str(), files.json.c_str(), mt.c_str(),
              rec.seed ? std::to_string(*rec.seed).c_str() : "none (z*)", m.id.c_str());
  io::write_file_atomic(files.csv, csv, verb.c_str());
  std::printf("[%s] wrote %s: %d contacts x %d frames\n", verb.c_str(), files.csv.c_str(), sk.num_contacts(), T);
  if (!files.raw.empty()) {
    io::write_file_atomic(files.raw, raw_text, verb.c_str());
    std::printf("[%s] wrote %s: the motion before the foot fix\n", verb.c_str(), files.raw.c_str());
  }
  std::fflush(stdout);
}

}  // namespace sb::cli
