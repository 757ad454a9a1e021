// `skelblend convert IN.bvh -o OUT.bvh`: reads a clip the way training does (family, units, 30 fps,
// trimming), takes it through the feature representation and back, and writes the BVH the model would
// export (--rig full|kept, source units). A way to see exactly what the model will learn from a file.
// The output is created through io/atomic_file (never over an existing file without --force, never over
// the input at all). Checked by tests/io/test_cli_io.cpp.
#include <cstdio>

#include "io/atomic_file.h"
#include "io/bvh.h"
#include "io/clip.h"
#include "io/convert.h"
#include "io/export.h"
#include "tools/cli.h"
#include "tools/motion_flags.h"

namespace {

using namespace sb;

int run_convert(const std::vector<std::string>& argv) {
  cli::Args a("convert");
  cli::MotionFlags mf;
  std::string out, rig = "full", dropped = "mean", units = "source";
  bool force = false;
  mf.declare(a);
  a.option("output", &out)
      .short_alias('o', "output")
      .option("rig", &rig)
      .option("dropped-pose", &dropped)
      .option("units", &units)
      .flag("force", &force)
      .check("rig", cli::option_value("export_rig"))
      .check("dropped-pose", cli::option_value("dropped_pose"))
      .check("units", cli::option_value("export_units"));
  const auto pos = a.parse(argv);
  if (a.help_requested) {
    std::printf("%s", cli::verbs().at("convert").help.c_str());
    return cli::kExitOk;
  }
  if (pos.size() != 1) throw cli::UsageError("[convert] expects exactly one input BVH file");
  if (out.empty()) throw cli::UsageError("[convert] needs -o OUT.bvh");
  io::ExportOptions eo;
  try {
    eo.rig = io::parse_export_rig(rig);
    eo.dropped_pose = io::parse_dropped_pose(dropped);
    eo.units = io::parse_export_units(units);
  } catch (const sb::Error& e) {
    throw cli::UsageError(e.message());
  }
  const io::LoadOptions opt = mf.options();
  // Never over its own input, even with --force (the input would be gone if anything failed later).
  const io::Replace mode = force ? io::Replace::regular : io::Replace::never;
  io::check_output_path(out, mode, {{pos[0], "input file"}}, "convert");
  const io::StreamedClip clip = io::stream_clip(pos[0], opt);
  for (const auto& w : clip.clip.warnings) std::fprintf(stderr, "%s\n", w.c_str());
  // A block of frames at a time from the clip's source frames to the file (io/convert.h): beside those
  // frames, only a block's motion, features and text are held, never a whole-motion copy.
  io::OutputStream file(out, "convert", mode);
  const io::BvhData bvh = io::convert_streamed(clip, eo, out, [&](const std::string& text) { file.write(text); });
  file.commit();
  const io::Clip& c = clip.clip;
  std::printf("[convert] %s -> %s: %s, %d kept joints, x%.7g m/unit, %d frames at %.4g fps, rig %s (%zu joints)\n",
              pos[0].c_str(), out.c_str(), c.skeleton.family.c_str(), c.skeleton.num_joints(), c.unit_scale, bvh.frames,
              1.0 / bvh.frame_time, rig.c_str(), bvh.skeleton.joints.size());
  return cli::kExitOk;
}

const std::string kHelp =
    std::string(
        "usage: skelblend convert IN.bvh -o OUT.bvh [--fps 30] [--from S --to S] [--family F]\n"
        "                         [--joints A,B..] [--rig full|kept] [options]\n\n"
        "Loads IN.bvh as training does (family, kept joints, metres, 30 fps, trimming), encodes it\n"
        "to features and decodes it back, and writes the BVH the model would export.\n\n"
        "  -o, --output OUT.bvh    output file (never overwritten without --force)\n"
        "  --rig R                 full (default: the whole source hierarchy, dropped joints at rest)\n"
        "                          | kept (only the model's joints)\n"
        "  --dropped-pose P        mean (default) | first | zero: rest pose of dropped joints\n"
        "  --units U               source (default) | metres\n"
        "  --force                 overwrite OUT.bvh\n") +
    cli::MotionFlags::help;

static cli::VerbRegistrar reg{
    {"convert", "convert a BVH the way training reads it (30 fps, family, rig)", kHelp, run_convert}};

}  // namespace
