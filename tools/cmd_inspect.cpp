// `skelblend inspect FILE...`: what skelblend makes of each file. A BVH (or an FBX, glTF or Collada file,
// with the skeletons and takes it holds and which were read): skeleton tree, channels and
// orders, frames and rate, units and scale, family, kept joints, contacts and their ratio, warnings. A
// skelblend model file (recognised by the checkpoint magic, whatever its name): the clips it was trained
// on, S, the level lengths and noise amplitudes per motion, the options changed from the preset, training
// progress and the model id. --json for machines. Exit 0 when every file loads, 1 otherwise (each failure
// printed as its error message). Checked by tests/io/test_cli_io.cpp and tests/tools/test_cli_inference.cpp.
#include <sys/stat.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "io/checkpoint.h"
#include "io/clip.h"
#include "io/contacts.h"
#include "io/json.h"
#include "model/config/settings.h"
#include "model/file/model_file.h"
#include "tools/cli.h"
#include "tools/motion_flags.h"

namespace {

using namespace sb;

std::string json_str(const std::string& s) {
  std::string o = "\"";
  for (unsigned char c : s) {
    if (c == '"')
      o += "\\\"";
    else if (c == '\\')
      o += "\\\\";
    else if (c == '\n')
      o += "\\n";
    else if (c == '\t')
      o += "\\t";
    else if (c < 0x20)
      o += fmt::format("\\u{:04x}", c);
    else
      o += static_cast<char>(c);
  }
  return o + "\"";
}

std::string json_num(double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : "null"; }

std::string channel_list(const io::BvhJoint& j) {
  std::string s;
  for (auto c : j.channels) (s += s.empty() ? "" : " ") += io::channel_name(c);
  return s;
}

struct Report {
  io::BvhData bvh;
  io::Clip clip;  // its motion is not made: frames and frame_time below say its size
  int frames = 0;
  double frame_time = 0;
  Eigen::MatrixXd contacts;
  bool scene = false;  // an FBX / glTF / Collada file
  io::SceneInfo scene_info;
};

Report analyse(const std::string& path, const io::LoadOptions& opt) {
  Report r;
  r.scene = io::is_scene_path(path);
  io::SceneChoice choice = opt.scene;  // a scene's rotations as load_clip reads them (matrices, io/bvh.h)
  choice.euler_channels = false;
  io::BvhData b = r.scene ? io::read_scene(path, choice, &r.scene_info) : io::read_bvh(path, opt.read);
  // The report needs the hierarchy and the counts, not the numbers: the clip consumes those.
  r.bvh.path = b.path;
  r.bvh.skeleton = b.skeleton;
  r.bvh.frames = b.frames;
  r.bvh.header_frames = b.header_frames;
  r.bvh.frame_time = b.frame_time;
  if (r.scene) {  // a scene file is small beside what the streamed path is for: its whole motion at once
    r.clip = io::clip_from_scene(std::move(b), opt);
    r.contacts = io::contact_labels(r.clip.skeleton, r.clip.motion);
    r.frames = r.clip.motion.frames;
    r.frame_time = r.clip.motion.frame_time;
    r.clip.motion = io::Motion{};
    return r;
  }
  // The contact ratios are all that needs the motion: made a block of frames at a time from the clip's
  // source frames (io/clip.h), never the whole motion at once.
  io::StreamedClip sc = io::stream_clip(std::move(b), opt);
  r.contacts = io::contact_labels(sc);
  r.frames = sc.frames();
  r.frame_time = sc.frame_time();
  sc.release();
  r.clip = std::move(sc.clip);
  return r;
}

void print_text(const Report& r) {
  const auto& b = r.bvh;
  const auto& c = r.clip;
  const auto& sk = c.skeleton;
  std::printf("%s\n", b.path.c_str());
  if (r.scene) {
    const auto& s = r.scene_info;
    std::printf("  scene       %s; positions in %s, %s\n", s.format.c_str(), s.units.c_str(), s.axes.c_str());
    std::printf("  skeletons   %zu: read %s (--skeleton)\n", s.skeletons.size(), s.skeleton.c_str());
    for (const auto& k : s.skeletons) std::printf("                %s\n", k.c_str());
    std::printf("  takes       %zu: read %s (--take)\n", s.takes.size(), s.take.c_str());
    for (const auto& k : s.takes) std::printf("                %s\n", k.c_str());
  }
  std::printf("  frames      %d (header %d), frame time %.7g s (%.4g fps), %.3f s\n", b.frames, b.header_frames,
              b.frame_time, 1.0 / b.frame_time, (b.frames - 1) * b.frame_time);
  std::printf("  hierarchy   %zu joints, %d channels per frame\n", b.skeleton.joints.size(), b.skeleton.num_channels);
  std::vector<int> depth(b.skeleton.joints.size(), 0);
  for (size_t i = 0; i < b.skeleton.joints.size(); ++i) {
    const auto& j = b.skeleton.joints[i];
    if (j.parent >= 0) depth[i] = depth[j.parent] + 1;
    const bool kept = sk.index_of(j.name) >= 0;
    std::printf("    %c %s%s  [%s]%s%s\n", kept ? '*' : ' ', std::string(2 * depth[i], ' ').c_str(), j.raw_name.c_str(),
                channel_list(j).c_str(), j.rotation_channel_count() ? (" " + j.rotation_order().name()).c_str() : "",
                j.end_sites.empty() ? "" : "  (End Site)");
  }
  std::printf("  family      %s\n", sk.family.c_str());
  for (const auto& n : c.family_notes) std::printf("                %s\n", n.c_str());
  std::printf("  kept        %d joints (* above)\n", sk.num_joints());
  std::printf("  units       x%.7g metres per file unit: %s; hip height %.3f m\n", c.unit_scale, c.unit_rule.c_str(),
              c.hip_height_m);
  std::printf("  frame rate  %s: %d frames at %.4g fps\n", c.fps_rule.c_str(), r.frames, 1.0 / r.frame_time);
  std::printf("  contacts    threshold %.4g m/frame\n", sk.contact_threshold);
  for (int k = 0; k < sk.num_contacts(); ++k)
    std::printf("                %-24s %5.1f%% of frames\n", sk.names[sk.contacts[k]].c_str(),
                100.0 * r.contacts.row(k).mean());
  std::printf("  features    E = %d entities, C = %d channels, T = %d\n", sk.num_entities(), sk.num_channels(),
              r.frames);
  for (const auto& w : c.warnings) std::printf("  warning     %s\n", w.c_str());
}

std::string to_json(const Report& r) {
  const auto& b = r.bvh;
  const auto& c = r.clip;
  const auto& sk = c.skeleton;
  std::string o = "{";
  o += "\"file\":" + json_str(b.path) + ",\"ok\":true";
  if (r.scene) {
    const auto& s = r.scene_info;
    const auto list = [&](const std::vector<std::string>& v) {
      std::string l = "[";
      for (size_t k = 0; k < v.size(); ++k) l += (k ? "," : "") + json_str(v[k]);
      return l + "]";
    };
    o += ",\"scene\":{\"format\":" + json_str(s.format) + ",\"units\":" + json_str(s.units) +
         ",\"axes\":" + json_str(s.axes) + ",\"skeletons\":" + list(s.skeletons) +
         ",\"skeleton\":" + json_str(s.skeleton) + ",\"takes\":" + list(s.takes) + ",\"take\":" + json_str(s.take) +
         "}";
  }
  o += fmt::format(",\"frames\":{},\"header_frames\":{},\"frame_time\":{},\"fps\":{}", b.frames, b.header_frames,
                   json_num(b.frame_time), json_num(1.0 / b.frame_time));
  o += ",\"hierarchy\":[";
  for (size_t i = 0; i < b.skeleton.joints.size(); ++i) {
    const auto& j = b.skeleton.joints[i];
    o += i ? "," : "";
    o += "{\"name\":" + json_str(j.raw_name) + fmt::format(",\"parent\":{},\"channels\":[", j.parent);
    for (size_t k = 0; k < j.channels.size(); ++k) o += (k ? "," : "") + json_str(io::channel_name(j.channels[k]));
    o += "],\"order\":" + json_str(j.rotation_order().name()) + fmt::format(",\"end_sites\":{}}}", j.end_sites.size());
  }
  o += "],\"family\":" + json_str(sk.family) + ",\"kept_joints\":[";
  for (int k = 0; k < sk.num_joints(); ++k) o += (k ? "," : "") + json_str(sk.names[k]);
  o += "],\"parents\":[";
  for (int k = 0; k < sk.num_joints(); ++k) o += (k ? "," : "") + std::to_string(sk.parents[k]);
  o += fmt::format("],\"unit_scale\":{},\"unit_rule\":{},\"hip_height_m\":{}", json_num(c.unit_scale),
                   json_str(c.unit_rule), json_num(c.hip_height_m));
  o += fmt::format(",\"fps_rule\":{},\"output_frames\":{},\"output_frame_time\":{}", json_str(c.fps_rule), r.frames,
                   json_num(r.frame_time));
  o += fmt::format(",\"contact_threshold\":{},\"contacts\":[", json_num(sk.contact_threshold));
  for (int k = 0; k < sk.num_contacts(); ++k)
    o += (k ? "," : "") + fmt::format("{{\"joint\":{},\"ratio\":{}}}", json_str(sk.names[sk.contacts[k]]),
                                      json_num(r.contacts.row(k).mean()));
  o += fmt::format("],\"entities\":{},\"channels\":{},\"warnings\":[", sk.num_entities(), sk.num_channels());
  for (size_t k = 0; k < c.warnings.size(); ++k) o += (k ? "," : "") + json_str(c.warnings[k]);
  return o + "]}";
}

// ---- model files ---------------------------------------------------------------------------------

// A regular file starting with the checkpoint magic: a model (load_model then says whether it is a good one).
bool is_model_file(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return false;
  std::ifstream f(path, std::ios::binary);
  char head[sizeof io::kCheckpointMagic];
  return f.read(head, sizeof head) && std::memcmp(head, io::kCheckpointMagic, sizeof head) == 0;
}

struct Progress {
  int64_t groups = 0, per_group = 0, done = 0, total = 0;
};

Progress training_progress(const model::Model& m) {
  Progress p;
  const int64_t gs = std::max<int64_t>(1, model::Settings(m.options).group_size);
  p.groups = (m.S() + gs - 1) / gs;
  p.per_group = m.iterations_per_group;
  p.total = p.groups * p.per_group;
  p.done = m.state.finished ? p.total : std::min(p.total, m.state.group * p.per_group + m.state.iteration);
  return p;
}

std::string conditioned_list(const model::Model& m) {
  std::string s;
  for (int i = 0; i < m.S(); ++i)
    if (m.gan.config().conditioned[i]) (s += s.empty() ? "" : ",") += std::to_string(i + 1);
  return s.empty() ? "none" : s;
}

void print_model_text(const std::string& path, const model::Model& m) {
  std::printf("%s\n", path.c_str());
  std::printf("  model       skelblend model, id %s\n", m.id.c_str());
  std::printf("  clips       %d\n", m.K());
  for (int k = 0; k < m.K(); ++k) {
    const auto& t = m.motions[k];
    const auto& sk = t.skeleton;
    std::string contacts;
    for (int c = 0; c < sk.num_contacts(); ++c) (contacts += c ? ", " : "") += sk.names[sk.contacts[c]];
    std::printf("    %d %-16s %5d frames at %.4g fps (%.3f s), %s, %d joints (%zu in the source rig), contacts %s\n", k,
                t.name.c_str(), t.frames(), 1.0 / t.frame_time, t.frames() * t.frame_time, sk.family.c_str(),
                sk.num_joints(), t.rig.bvh.joints.size(), contacts.empty() ? "none" : contacts.c_str());
  }
  std::printf("  stages      S = %d, conditioned %s (%s, id encoding %s)\n", m.S(), conditioned_list(m).c_str(),
              m.options.str("cond_type").c_str(),
              model::id_encoding_name(model::Settings(m.options).id_encoding_for(m.K())));
  for (int k = 0; k < m.K(); ++k) {
    std::string lv, amp;
    for (int s = 0; s < m.S(); ++s) {
      (lv += s ? " " : "") += std::to_string(m.lengths[s][k]);
      (amp += s ? " " : "") += fmt::format("{:.4g}", m.amplitude[s][k]);
    }
    std::printf("  %-11s %s: levels %s; amplitudes %s\n", k ? "" : "per motion", m.motions[k].name.c_str(), lv.c_str(),
                amp.c_str());
  }
  const auto ov = m.options.overrides();
  std::string ovs;
  for (const auto& [k, v] : ov) (ovs += ovs.empty() ? "" : ", ") += k + "=" + v;
  std::printf("  options     preset %s%s%s\n", m.options.preset_name().c_str(),
              ov.empty() ? ", no changes" : "; changed: ", ovs.c_str());
  const Progress p = training_progress(m);
  if (m.state.finished)
    std::printf("  training    finished: %lld of %lld iterations (%lld groups x %lld)\n",
                static_cast<long long>(p.done), static_cast<long long>(p.total), static_cast<long long>(p.groups),
                static_cast<long long>(p.per_group));
  else
    std::printf(
        "  training    in progress: %lld of %lld iterations (group %d of %lld, iteration %lld of %lld); "
        "skelblend train --resume continues it\n",
        static_cast<long long>(p.done), static_cast<long long>(p.total), m.state.group + 1,
        static_cast<long long>(p.groups), static_cast<long long>(m.state.iteration),
        static_cast<long long>(p.per_group));
}

std::string model_json(const std::string& path, const model::Model& m) {
  using io::json::Value;
  Value o = Value::object();
  o.set("file", path);
  o.set("ok", true);
  o.set("kind", "model");
  o.set("id", m.id);
  Value clips = Value::array();
  for (int k = 0; k < m.K(); ++k) {
    const auto& t = m.motions[k];
    const auto& sk = t.skeleton;
    Value c = Value::object();
    c.set("name", t.name);
    c.set("frames", static_cast<int64_t>(t.frames()));
    c.set("frame_time", t.frame_time);
    c.set("family", sk.family);
    c.set("joints", static_cast<int64_t>(sk.num_joints()));
    c.set("source_joints", static_cast<int64_t>(t.rig.bvh.joints.size()));
    Value cs = Value::array();
    for (int j : sk.contacts) cs.push(sk.names[j]);
    c.set("contacts", cs);
    Value lv = Value::array(), amp = Value::array();
    for (int s = 0; s < m.S(); ++s) {
      lv.push(m.lengths[s][k]);
      amp.push(std::isfinite(m.amplitude[s][k]) ? Value(m.amplitude[s][k]) : Value());
    }
    c.set("levels", lv);
    c.set("amplitudes", amp);
    clips.push(c);
  }
  o.set("clips", clips);
  o.set("stages", static_cast<int64_t>(m.S()));
  Value cond = Value::array();
  for (int s = 0; s < m.S(); ++s)
    if (m.gan.config().conditioned[s]) cond.push(static_cast<int64_t>(s + 1));
  o.set("conditioned_stages", cond);
  o.set("id_encoding", model::id_encoding_name(model::Settings(m.options).id_encoding_for(m.K())));
  o.set("preset", m.options.preset_name());
  // Typed like the "options" object below (numbers as numbers), from the same JSON form.
  const Value all = m.options.to_json_value();
  Value ov = Value::object();
  for (const auto& kv : m.options.overrides()) ov.set(kv.first, all.at(kv.first));
  o.set("overrides", ov);
  const Progress p = training_progress(m);
  Value tr = Value::object();
  tr.set("finished", m.state.finished);
  tr.set("group", static_cast<int64_t>(m.state.group));
  tr.set("groups", p.groups);
  tr.set("iteration", m.state.iteration);
  tr.set("iterations_per_group", p.per_group);
  tr.set("iterations_done", p.done);
  tr.set("iterations_total", p.total);
  o.set("training", tr);
  o.set("options", all);
  return io::json::dump(o);
}

int run_inspect(const std::vector<std::string>& argv) {
  cli::Args a("inspect");
  cli::MotionFlags mf;
  bool json = false;
  mf.declare(a);
  a.flag("json", &json);
  const auto files = a.parse(argv);
  if (a.help_requested) {
    std::printf("%s", cli::verbs().at("inspect").help.c_str());
    return cli::kExitOk;
  }
  if (files.empty()) throw cli::UsageError("[inspect] expects at least one BVH or model file");
  const io::LoadOptions opt = mf.options();
  int rc = cli::kExitOk;
  std::string js = "{\"files\":[";
  for (size_t i = 0; i < files.size(); ++i) {
    try {
      if (is_model_file(files[i])) {
        const model::Model m = model::load_model(files[i]);
        if (json)
          js += (i ? "," : "") + model_json(files[i], m);
        else
          print_model_text(files[i], m);
        continue;
      }
      const Report r = analyse(files[i], opt);
      if (json)
        js += (i ? "," : "") + to_json(r);
      else
        print_text(r);
    } catch (const sb::Error& e) {
      std::fprintf(stderr, "%s\n", e.message().c_str());
      if (json)
        js += (i ? "," : "") +
              fmt::format("{{\"file\":{},\"ok\":false,\"error\":{}}}", json_str(files[i]), json_str(e.message()));
      rc = cli::kExitError;
    }
  }
  if (json) std::printf("%s]}\n", js.c_str());
  return rc;
}

const std::string kHelp =
    std::string(
        "usage: skelblend inspect FILE... [--json] [options]   (FILE: a BVH, FBX, glTF (.gltf/.glb),\n"
        "       Collada (.dae) or model file)\n\n"
        "Shows how skelblend reads each BVH file: hierarchy, channels and rotation orders, frames and\n"
        "frame rate, unit scale and why, skeleton family and kept joints (*), contact joints and the\n"
        "share of frames each is in contact, warnings. For a model file: its clips (frames, family,\n"
        "joints, contacts), S, level lengths and noise amplitudes per motion, the preset and the\n"
        "options changed from it, iterations done, the model id. Exit 0 if every file loads, 1\n"
        "otherwise. For FBX, glTF and Collada files also the skeletons and takes (animations) it holds\n"
        "and which were read (--skeleton, --take), its unit and axes.\n\n"
        "  --json                  one JSON object {\"files\": [...]} on stdout\n") +
    cli::MotionFlags::help;

static cli::VerbRegistrar reg{{"inspect",
                               "show what skelblend reads from BVH files (skeleton, units, contacts) or a model file",
                               kHelp, run_inspect}};

}  // namespace
