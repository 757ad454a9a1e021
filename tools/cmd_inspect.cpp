// `skelblend inspect FILE.bvh...`: what skelblend makes of each file (skeleton tree, channels and orders,
// frames and rate, units and scale, family, kept joints, contacts and their ratio, warnings); --json for
// machines. Exit 0 when every file loads, 1 otherwise (each failure printed as its error message).
#include <cstdio>
#include <string>

#include "io/clip.h"
#include "io/contacts.h"
#include "tools/cli.h"
#include "tools/motion_flags.h"

namespace {

using namespace sb;

std::string json_str(const std::string& s) {
  std::string o = "\"";
  for (unsigned char c : s) {
    if (c == '"') o += "\\\"";
    else if (c == '\\') o += "\\\\";
    else if (c == '\n') o += "\\n";
    else if (c == '\t') o += "\\t";
    else if (c < 0x20) o += fmt::format("\\u{:04x}", c);
    else o += static_cast<char>(c);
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
  io::Clip clip;
  Eigen::MatrixXd contacts;
};

Report analyse(const std::string& path, const io::LoadOptions& opt) {
  Report r;
  r.bvh = io::read_bvh(path, opt.read);
  r.clip = io::clip_from_bvh(r.bvh, opt);
  r.contacts = io::contact_labels(r.clip.skeleton, r.clip.motion);
  return r;
}

void print_text(const Report& r) {
  const auto& b = r.bvh;
  const auto& c = r.clip;
  const auto& sk = c.skeleton;
  std::printf("%s\n", b.path.c_str());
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
  std::printf("  frame rate  %s: %d frames at %.4g fps\n", c.fps_rule.c_str(), c.motion.frames, 1.0 / c.motion.frame_time);
  std::printf("  contacts    threshold %.4g m/frame\n", sk.contact_threshold);
  for (int k = 0; k < sk.num_contacts(); ++k)
    std::printf("                %-24s %5.1f%% of frames\n", sk.names[sk.contacts[k]].c_str(),
                100.0 * r.contacts.row(k).mean());
  std::printf("  features    E = %d entities, C = %d channels, T = %d\n", sk.num_entities(), sk.num_channels(), c.motion.frames);
  for (const auto& w : c.warnings) std::printf("  warning     %s\n", w.c_str());
}

std::string to_json(const Report& r) {
  const auto& b = r.bvh;
  const auto& c = r.clip;
  const auto& sk = c.skeleton;
  std::string o = "{";
  o += "\"file\":" + json_str(b.path) + ",\"ok\":true";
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
  o += fmt::format("],\"unit_scale\":{},\"unit_rule\":{},\"hip_height_m\":{}", json_num(c.unit_scale), json_str(c.unit_rule),
                   json_num(c.hip_height_m));
  o += fmt::format(",\"fps_rule\":{},\"output_frames\":{},\"output_frame_time\":{}", json_str(c.fps_rule), c.motion.frames,
                   json_num(c.motion.frame_time));
  o += fmt::format(",\"contact_threshold\":{},\"contacts\":[", json_num(sk.contact_threshold));
  for (int k = 0; k < sk.num_contacts(); ++k)
    o += (k ? "," : "") + fmt::format("{{\"joint\":{},\"ratio\":{}}}", json_str(sk.names[sk.contacts[k]]),
                                      json_num(r.contacts.row(k).mean()));
  o += fmt::format("],\"entities\":{},\"channels\":{},\"warnings\":[", sk.num_entities(), sk.num_channels());
  for (size_t k = 0; k < c.warnings.size(); ++k) o += (k ? "," : "") + json_str(c.warnings[k]);
  return o + "]}";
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
  if (files.empty()) throw cli::UsageError("[inspect] expects at least one BVH file");
  const io::LoadOptions opt = mf.options();
  int rc = cli::kExitOk;
  std::string js = "{\"files\":[";
  for (size_t i = 0; i < files.size(); ++i) {
    try {
      const Report r = analyse(files[i], opt);
      if (json) js += (i ? "," : "") + to_json(r);
      else print_text(r);
    } catch (const sb::Error& e) {
      std::fprintf(stderr, "%s\n", e.message().c_str());
      if (json) js += (i ? "," : "") + fmt::format("{{\"file\":{},\"ok\":false,\"error\":{}}}", json_str(files[i]), json_str(e.message()));
      rc = cli::kExitError;
    }
  }
  if (json) std::printf("%s]}\n", js.c_str());
  return rc;
}

const std::string kHelp = std::string(
                              "usage: skelblend inspect FILE.bvh... [--json] [options]\n\n"
                              "Shows how skelblend reads each file: hierarchy, channels and rotation orders, frames and\n"
                              "frame rate, unit scale and why, skeleton family and kept joints (*), contact joints and the\n"
                              "share of frames each is in contact, warnings. Exit 0 if every file loads, 1 otherwise.\n\n"
                              "  --json                  one JSON object {\"files\": [...]} on stdout\n") +
                          cli::MotionFlags::help;

static cli::VerbRegistrar reg{{"inspect", "show skeleton, family, units, frame rate and contacts of BVH files", kHelp,
                               run_inspect}};

}  // namespace
