// A training step captured once as a CUDA graph and replayed (issue 10). capture() runs the step's host
// code once while the device records its launches instead of running them, with every CUDA allocation
// inside served from a private pool (engine/allocator.h) that lives as long as the graph, so the
// addresses the graph reads and writes stay the graph's; replay() then launches the whole step at once —
// no allocation, no host work, no host sync in between. What may change between replays must live on the
// device and be updated by kernels (the RNG counter, Adam's step, the parameters in place); a step whose
// host code would branch on device values cannot be captured (the trainer keeps those eager).
// Eager execution stays the reference: tests/cuda/test_cuda_graph.cpp compares replayed training with
// eager training bit for bit. A CUDA trainer captures its steps unless SKELBLEND_CUDA_GRAPHS=0.
#pragma once
#include <cstdint>
#include <functional>

#include "kernels/cuda/graph.h"

namespace sb {

class StepGraph {
 public:
  StepGraph() = default;
  ~StepGraph();
  StepGraph(const StepGraph&) = delete;
  StepGraph& operator=(const StepGraph&) = delete;

  // Records `step` (run once on the host; its kernels are not executed now). Throws, leaving nothing
  // captured, if the step synchronises, copies to the host or fails.
  void capture(const std::function<void()>& step);
  void replay() const;
  bool captured() const { return exec_ != nullptr; }
  // Nodes of the captured graph (kernels, copies, memsets): the launches one eager step makes.
  const cuda::GraphCounts& counts() const { return counts_; }

 private:
  void* exec_ = nullptr;
  uint64_t pool_ = 0;
  cuda::GraphCounts counts_;
};

// SKELBLEND_CUDA_GRAPHS: "0" keeps training steps eager (for A/B timing and as the reference); unset or
// anything else captures them (the default: the same bits, fewer host launches).
bool cuda_graphs_requested();

}  // namespace sb
