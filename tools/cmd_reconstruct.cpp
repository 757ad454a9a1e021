// `skelblend reconstruct MODEL --motion K -o OUT.bvh`: the z* reconstruction of trained motion K
// (SPEC §9 "Modes": fixed noise z*_k, map e_k, T_k frames), a check of how well the model learned
// the clip; computed by the embedding layer (api/session.h) and written through tools/output_writer
// like generate and blend (the sidecar's seed is null).
// Checked by tests/tools/test_cli_inference.cpp.
#include <cstdio>

#include "tools/cli.h"
#include "tools/output_writer.h"

namespace {

using namespace sb;

int run_reconstruct(const std::vector<std::string>& argv) {
  cli::Args a("reconstruct");
  cli::InferenceFlags f;
  std::string motion;
  f.declare(a);
  a.option("motion", &motion);
  const auto pos = a.parse(argv);
  if (a.help_requested) {
    std::printf("%s", cli::verbs().at("reconstruct").help.c_str());
    return cli::kExitOk;
  }
  if (pos.size() != 1) throw cli::UsageError("[reconstruct] expects exactly one MODEL file");
  if (motion.empty()) throw cli::UsageError("[reconstruct] needs --motion K (an index or a clip name)");
  f.require_output("reconstruct");

  const std::string& model_path = pos[0];
  const cli::OutputFiles out = f.files();
  cli::check_outputs("reconstruct", {out}, model_path, f.force);

  const auto om = cli::load_for_inference("reconstruct", model_path, f);
  const int k = api::resolve_motion("reconstruct", om->model, model_path, motion);
  cli::write_outputs(*om, *api::reconstruct(*om, k), out, f.force);
  return cli::kExitOk;
}

const std::string kHelp =
    std::string(
        "usage: skelblend reconstruct MODEL --motion K -o OUT.bvh [--force] [--no-foot-fix]\n"
        "                             [--keep-raw] [--set NAME=VALUE]... [--device D]\n\n"
        "The model's reconstruction of trained motion K from its fixed noise z* (T_k frames): a\n"
        "quality check, the closer to the clip the better. Exit 0 on success, 1 on an error, 2 on a\n"
        "usage error.\n\n"
        "  --motion K              the motion: its index (0, 1, ...) or its clip name\n") +
    cli::InferenceFlags::help();

static cli::VerbRegistrar reg{
    {"reconstruct", "the z* reconstruction of a trained motion (a quality check)", kHelp, run_reconstruct}};

}  // namespace
