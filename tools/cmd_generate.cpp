// `skelblend generate MODEL --motion K [--frames N | --seconds S] [--count N] [--seed N] -o OUT.bvh`:
// new variations of one trained motion (SPEC §1, §9: a constant id map e_k, T_out = T_k by default),
// computed by the embedding layer (api/session.h) and written through tools/output_writer (BVH, sidecar,
// contact CSV). A series of N > 1 outputs is OUT_000.bvh ... with seeds seed, seed+1, ...; every target
// is checked before the first is computed.
// Checked by tests/tools/test_cli_inference.cpp.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>

#include "tools/cli.h"
#include "tools/output_writer.h"

namespace {

using namespace sb;

int run_generate(const std::vector<std::string>& argv) {
  cli::Args a("generate");
  cli::InferenceFlags f;
  std::string motion;
  std::optional<std::string> frames_arg, seconds_arg;
  int64_t count = 1;
  uint64_t seed = 0;
  const model::MapContext limits;
  f.declare(a);
  a.option("motion", &motion)
      .option("frames", &frames_arg)
      .option("seconds", &seconds_arg)
      .option("count", &count)
      .option("seed", &seed)
      .check("frames", cli::integer_in(1, limits.max_frames))
      .check("seconds", cli::number_in(0.5 / limits.fps, (static_cast<double>(limits.max_frames) + 0.49) / limits.fps))
      .check("count", cli::integer_in(1, 100000));
  const auto pos = a.parse(argv);
  if (a.help_requested) {
    std::printf("%s", cli::verbs().at("generate").help.c_str());
    return cli::kExitOk;
  }
  if (pos.size() != 1) throw cli::UsageError("[generate] expects exactly one MODEL file");
  if (motion.empty()) throw cli::UsageError("[generate] needs --motion K (an index or a clip name)");
  f.require_output("generate");
  if (frames_arg && seconds_arg) throw cli::UsageError("[generate] give --frames or --seconds, not both");
  if (seed > UINT64_MAX - static_cast<uint64_t>(count - 1))
    throw cli::UsageError(
        fmt::format("[generate] --seed {} with --count {}: the seeds {}.. would pass 2^64-1", seed, count, seed));
  // The lengths were checked by the parser (1..max_frames frames; a bad one is a usage error).
  std::optional<int64_t> frames;
  if (frames_arg) frames = std::strtoll(frames_arg->c_str(), nullptr, 10);
  // Seconds at the output's 30 fps, rounded like the map grammar's "4s" durations.
  if (seconds_arg) frames = static_cast<int64_t>(std::round(std::strtod(seconds_arg->c_str(), nullptr) * limits.fps));

  const std::string& model_path = pos[0];
  std::vector<cli::OutputFiles> outs;
  for (int i = 0; i < count; ++i) outs.push_back(f.files(count > 1 ? i : -1, static_cast<int>(count)));
  cli::check_outputs("generate", outs, model_path, f.force);

  const auto om = cli::load_for_inference("generate", model_path, f);
  const int k = api::resolve_motion("generate", om->model, model_path, motion);
  for (int i = 0; i < count; ++i) {
    const uint64_t s = static_cast<uint64_t>(seed) + static_cast<uint64_t>(i);
    cli::write_outputs(*om, *api::generate(*om, k, frames ? *frames : 0, s, i, static_cast<int>(count)), outs[i],
                       f.force);
  }
  return cli::kExitOk;
}

const std::string kHelp =
    std::string(
        "usage: skelblend generate MODEL --motion K -o OUT.bvh [--frames N | --seconds S]\n"
        "                          [--count N] [--seed N] [--force] [--no-foot-fix] [--keep-raw]\n"
        "                          [--set NAME=VALUE]... [--device D]\n\n"
        "New variations of trained motion K (its constant id map, fresh noise), on the full source\n"
        "rig, foot-fixed. Exit 0 on success, 1 on an error, 2 on a usage error.\n\n"
        "  --motion K              the motion: its index (0, 1, ...) or its clip name\n"
        "  --frames N              output length in frames (default: the clip's own length T_k)\n"
        "  --seconds S             output length in seconds at 30 fps (instead of --frames)\n"
        "  --count N               N outputs OUT_000.bvh ... OUT_<N-1>.bvh (each with its .json and\n"
        "                          .contacts.csv), seeds SEED, SEED+1, ...; N = 1 (default) writes OUT.bvh\n"
        "  --seed N                noise seed, 0..18446744073709551615 (default 0); the same seed gives\n"
        "                          the same bytes\n") +
    cli::InferenceFlags::help();

static cli::VerbRegistrar reg{
    {"generate", "new variations of one trained motion (BVH + sidecar + contacts)", kHelp, run_generate}};

}  // namespace
