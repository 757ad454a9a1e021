// `skelblend blend MODEL --map SPEC [--seed N] -o OUT.bvh`: one motion from an id map (SPEC §6
// "Inference maps": segments `motion:duration` by index or clip name, frames or seconds, `ramp:r` /
// `smooth:r` transitions, or a JSON file of segments or per-frame weights; docs/id-map.md), computed by
// the embedding layer (api/session.h) and written through tools/output_writer. Map errors are the map
// parser's, pointing at the offending token (exit 1).
// Checked by tests/tools/test_cli_inference.cpp.
#include <cstdio>

#include "io/run_journal.h"
#include "tools/cli.h"
#include "tools/output_writer.h"

namespace {

using namespace sb;

int run_blend(const std::vector<std::string>& argv) {
  cli::Args a("blend");
  cli::InferenceFlags f;
  std::optional<std::string> map_arg;
  uint64_t seed = 0;
  f.declare(a);
  a.option("map", &map_arg).option("seed", &seed);
  const auto pos = a.parse(argv);
  if (a.help_requested) {
    std::printf("%s", cli::verbs().at("blend").help.c_str());
    return cli::kExitOk;
  }
  if (pos.size() != 1) throw cli::UsageError("[blend] expects exactly one MODEL file");
  if (!map_arg) throw cli::UsageError("[blend] needs --map SPEC (e.g. --map 0:60,ramp:15,1:60, or a .json map file)");
  f.require_output("blend");

  const std::string& model_path = pos[0];
  const cli::OutputFiles out = f.files();
  io::note_input(*map_arg, "the map file");  // when it names a file: never written over (io/run_journal.h)
  cli::check_outputs("blend", {out}, model_path, f.force);

  const auto om = cli::load_for_inference("blend", model_path, f);
  const auto inf = api::blend(*om, *map_arg, static_cast<uint64_t>(seed));
  cli::write_outputs(*om, *inf, out, f.force);
  return cli::kExitOk;
}

const std::string kHelp =
    std::string(
        "usage: skelblend blend MODEL --map SPEC -o OUT.bvh [--seed N] [--force] [--no-foot-fix]\n"
        "                       [--keep-raw] [--set NAME=VALUE]... [--device D]\n\n"
        "One motion that plays and blends the trained motions as the id map says, on the full source\n"
        "rig, foot-fixed. Exit 0 on success, 1 on an error (a bad map names its token), 2 on a usage\n"
        "error.\n\n"
        "  --map SPEC              segments MOTION:DURATION separated by commas, MOTION an index or a\n"
        "                          clip name, DURATION frames (60) or seconds (2s, at 30 fps), with\n"
        "                          optional transitions ramp:R (linear) or smooth:R (smoothstep) that\n"
        "                          take R frames of their own: 0:60,ramp:15,1:60 is 135 frames.\n"
        "                          Or a JSON map (inline, or a .json file) of segments or per-frame\n"
        "                          weights (docs/id-map.md)\n"
        "  --seed N                noise seed, 0..18446744073709551615 (default 0); the same seed gives\n"
        "                          the same bytes\n") +
    cli::InferenceFlags::help();

static cli::VerbRegistrar reg{
    {"blend", "blend trained motions along an id map (BVH + sidecar + contacts)", kHelp, run_blend}};

}  // namespace
