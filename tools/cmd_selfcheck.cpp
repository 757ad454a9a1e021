// `skelblend selfcheck`: runs the engine's self-check (model/net/selfcheck.h) and prints one line per check.
#include <cstdio>

#include "kernels/cuda_backend.h"
#include "kernels/parallel.h"
#include "model/net/selfcheck.h"
#include "tools/cli.h"

namespace {

int run(const std::vector<std::string>& argv) {
  sb::cli::Args args("selfcheck");
  if (!args.parse(argv).empty()) throw sb::cli::UsageError("[selfcheck] takes no positional arguments");
  if (args.help_requested) {
    std::printf("usage: skelblend selfcheck\n\nChecks this build's kernels against their oracles (a few seconds).\n");
    return 0;
  }
  std::printf("skelblend %s self-check: %d OpenMP thread(s), CUDA %s\n", SKELBLEND_VERSION, sb::kern::max_threads(),
              sb::cuda::available() ? "available" : "not available");
  int failed = 0;
  sb::run_selfcheck([&](const sb::SelfCheckResult& r) {
    std::printf("  [%s] %-72s %6.2fs  %s\n", r.passed ? " ok " : "FAIL", r.name.c_str(), r.seconds, r.detail.c_str());
    std::fflush(stdout);
    failed += !r.passed;
  });
  if (failed) {
    std::fprintf(stderr, "[selfcheck] %d check(s) failed\n", failed);
    return sb::cli::kExitError;
  }
  std::printf("all checks passed\n");
  return 0;
}

sb::cli::VerbRegistrar reg{
    {"selfcheck", "check this build's kernels against their oracles", "usage: skelblend selfcheck\n", run}};

}  // namespace
