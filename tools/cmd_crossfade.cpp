// `skelblend crossfade A.bvh B.bvh --at S --over S -o OUT.bvh`: the crossfade baseline (model/infer/crossfade.h)
// between two clips of one skeleton, written on A's full source rig. `--map SPEC` takes the window, ramp
// shape and output length from the id map it is compared with (0:60,smooth:15,1:60 -> at 60, over 15,
// smoothstep, 135 frames). Checked by tests/tools/test_cli_eval.cpp.
#include <cmath>
#include <cstdio>

#include "base/text.h"
#include "io/atomic_file.h"
#include "io/clip.h"
#include "io/export.h"
#include "io/gltf_writer.h"
#include "io/json.h"
#include "model/infer/crossfade.h"
#include "tools/cli.h"
#include "tools/clip_arg.h"
#include "tools/motion_flags.h"
#include "tools/output_writer.h"

namespace {

using namespace sb;

int64_t frames_of(const std::string& flag, double seconds, double frame_time) {
  if (!std::isfinite(seconds) || seconds < 0)
    throw cli::UsageError(fmt::format("[crossfade] --{} must be a time >= 0 in seconds, got {}", flag, seconds));
  return static_cast<int64_t>(std::llround(seconds / frame_time));
}

int run_crossfade(const std::vector<std::string>& argv) {
  cli::Args a("crossfade");
  cli::MotionFlags mf;
  std::string out, ramp = "linear", format;
  std::optional<std::string> map_arg, at_s, over_s, b_start_s, length_s;
  bool force = false;
  mf.declare(a);
  a.option("at", &at_s)
      .option("over", &over_s)
      .option("map", &map_arg)
      .option("ramp", &ramp)
      .option("b-start", &b_start_s)
      .option("length", &length_s)
      .option("output", &out)
      .short_alias('o', "output")
      .option("format", &format)
      .flag("force", &force)
      .check("ramp", cli::one_of({"linear", "smooth"}))
      .check("format", cli::one_of({"bvh", "glb"}));
  for (const char* t : {"at", "over", "b-start", "length"}) a.check(t, cli::number_in(0, 1e9));
  const auto pos = a.parse(argv);
  if (a.help_requested) {
    std::printf("%s", cli::verbs().at("crossfade").help.c_str());
    return cli::kExitOk;
  }
  if (pos.size() != 2) throw cli::UsageError("[crossfade] expects two clips A.bvh B.bvh");
  if (out.empty()) throw cli::UsageError("[crossfade] needs -o OUT.bvh");
  const bool glb = cli::wants_glb("crossfade", out, format);
  if (map_arg && (at_s || over_s || length_s))
    throw cli::UsageError("[crossfade] --map gives the window and length; drop --at/--over/--length");
  if (!map_arg && !at_s) throw cli::UsageError("[crossfade] needs --at S [--over S] or --map SPEC");
  if (ramp != "linear" && ramp != "smooth")
    throw cli::UsageError("[crossfade] --ramp must be linear or smooth, got '" + ramp + "'");
  // Never over either input, even with --force.
  const io::Replace mode = force ? io::Replace::regular : io::Replace::never;
  io::check_output_path(out, mode,
                        {{cli::parse_clip_arg(pos[0]).path, "input clip A"},
                         {cli::parse_clip_arg(pos[1]).path, "input clip B"},
                         {map_arg.value_or(""), "map file"}},
                        "crossfade");

  const io::LoadOptions lo = mf.options();
  const io::Clip A = cli::load_clip_arg(pos[0], lo).clip, B = cli::load_clip_arg(pos[1], lo).clip;
  SB_CHECK(
      A.skeleton.names == B.skeleton.names && A.skeleton.parents == B.skeleton.parents,
      "[crossfade] {} ({} {} joints) and {} ({} {} joints) have different skeletons: a crossfade needs one skeleton",
      pos[0], A.skeleton.family, A.skeleton.num_joints(), pos[1], B.skeleton.family, B.skeleton.num_joints());
  const double ft = A.motion.frame_time;
  model::CrossfadeSpec spec;
  if (map_arg) {
    model::MapContext ctx;
    ctx.motions = 2;
    spec = model::crossfade_from_map(model::read_map_argument(*map_arg, ctx));
  } else {
    spec.at = frames_of("at", cli::MotionFlags::number("at", *at_s), ft);
    spec.over = over_s ? frames_of("over", cli::MotionFlags::number("over", *over_s), ft) : 0;
    spec.ramp = spec.over == 0     ? model::Transition::hard
                : ramp == "smooth" ? model::Transition::smooth
                                   : model::Transition::ramp;
    spec.frames = length_s ? frames_of("length", cli::MotionFlags::number("length", *length_s), ft)
                           : spec.at + (B.motion.frames - spec.at);  // B to its end on the shared clock
  }
  if (map_arg && ramp == "smooth" && spec.ramp == model::Transition::ramp)
    throw cli::UsageError("[crossfade] --ramp smooth contradicts the map's ramp token (use smooth:R in the map)");
  if (b_start_s) spec.b_start = frames_of("b-start", cli::MotionFlags::number("b-start", *b_start_s), ft);
  const io::Motion m = model::crossfade(A.motion, B.motion, A.skeleton.num_joints(), spec);
  const io::BvhData bvh = io::export_bvh(A.skeleton, A.rig, m, io::ExportOptions{}, out);
  if (glb) {
    // glTF is in metres and +Y up: the rig's unit and up turn; the window in asset.extras.
    io::GltfOptions g;
    g.metres_per_unit = io::gltf_metres_per_unit(A.rig, false);
    g.up = A.rig.up;
    g.animation = "crossfade";
    io::json::Value ex = io::json::Value::object();
    ex.set("skelblend", SKELBLEND_VERSION);
    ex.set("verb", "crossfade");
    ex.set("a", text::base_name(cli::parse_clip_arg(pos[0]).path));
    ex.set("b", text::base_name(cli::parse_clip_arg(pos[1]).path));
    ex.set("at", spec.at);
    ex.set("over", spec.over);
    ex.set("b_start", spec.b_start < 0 ? spec.at : spec.b_start);
    ex.set("ramp", model::transition_name(spec.ramp));
    ex.set("frames", m.frames);
    ex.set("frame_time", m.frame_time);
    g.asset_extras = ex;
    io::write_file_atomic(out, io::format_glb(bvh, g), "crossfade", mode);
  } else {
    io::write_file_atomic(out, io::format_bvh(bvh), "crossfade", mode);
  }
  std::printf("[crossfade] wrote %s: %d frames, window [%lld, %lld) %s\n", out.c_str(), m.frames,
              static_cast<long long>(spec.at), static_cast<long long>(spec.at + spec.over),
              model::transition_name(spec.ramp));
  return cli::kExitOk;
}

const std::string kHelp =
    std::string(
        "usage: skelblend crossfade A.bvh B.bvh (--at S [--over S] [--ramp linear|smooth] [--length S] | --map SPEC)\n"
        "                           -o OUT.bvh|OUT.glb [--format bvh|glb] [--b-start S] [--force]\n\n"
        "The crossfade baseline: B's root position and heading aligned to A's at the window start, local\n"
        "rotations slerped over the window with the ramp shape, the blended root velocity integrated.\n"
        "B plays on the output's clock (B's frame t at output frame t) unless --b-start says which of B's\n"
        "times starts the window. Exit 0 on success, 1 on an error, 2 on a usage error.\n\n"
        "  --at S, --over S        window start and width in seconds (30 fps frames after loading)\n"
        "  --ramp R                linear (default) | smooth (smoothstep), as the map's ramp:/smooth: tokens\n"
        "  --length S              output length (default: to B's last frame)\n"
        "  --map SPEC              take window, shape and length from a two-segment map (0:60,smooth:15,1:60)\n"
        "  --b-start S             B's time at the window start (default: --at)\n"
        "  -o OUT.bvh              the output, on A's full source rig\n"
        "  --format F              bvh (default) | glb: binary glTF 2.0 (docs/gltf-output.md); -o OUT.glb\n"
        "                          chooses glb too\n"
        "  (A and B may be cut as for train: CLIP.bvh@FROM:TO)\n") +
    cli::MotionFlags::help;

static cli::VerbRegistrar reg{
    {"crossfade", "crossfade two clips (the baseline blend, aligned root and heading)", kHelp, run_crossfade}};

}  // namespace
