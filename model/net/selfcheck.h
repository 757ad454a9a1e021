// The engine's self-check (`skelblend selfcheck`; here in model/ because it builds SPEC §3's Mixamo
// topology with model/net/topology.h): a few seconds of real computations that prove this
// build's kernels agree with their composite oracles and with finite differences, on the machine the
// user runs it on (OpenMP threads, compiler, CPU). Each check returns a line for the report.
#pragma once
#include <functional>
#include <string>
#include <vector>

namespace sb {

struct SelfCheckResult {
  std::string name;
  bool passed = false;
  std::string detail;  // the measured error or the failure
  double seconds = 0;
};

// Runs every check; `progress` is called after each one.
std::vector<SelfCheckResult> run_selfcheck(const std::function<void(const SelfCheckResult&)>& progress = {});

}  // namespace sb
