// Step capture and replay with a private memory pool (engine/cuda_graph.h).
#include "engine/cuda_graph.h"

#include <cstdlib>
#include <cstring>

#include "base/check.h"
#include "engine/allocator.h"

namespace sb {

StepGraph::~StepGraph() {
  // The graph goes first, then its pool: blocks still held by live tensors go back to the system when
  // those let go (allocator.h).
  cuda::graph_destroy(exec_);
  if (pool_) destroy_private_pool(Device::CUDA, pool_);
}

void StepGraph::capture(const std::function<void()>& step) {
  SB_CHECK(!exec_, "[cuda_graph] this step is already captured");
  SB_CHECK(active_private_pool(Device::CUDA) == 0, "[cuda_graph] captures cannot nest");
  pool_ = create_private_pool(Device::CUDA);
  set_active_private_pool(Device::CUDA, pool_);
  cuda::graph_begin_capture();
  try {
    step();
  } catch (...) {
    cuda::graph_abort_capture();
    set_active_private_pool(Device::CUDA, 0);
    throw;
  }
  set_active_private_pool(Device::CUDA, 0);
  exec_ = cuda::graph_end_capture(&counts_);
}

void StepGraph::replay() const {
  SB_CHECK(exec_, "[cuda_graph] replay before capture");
  cuda::graph_replay(exec_);
}

bool cuda_graphs_requested() {
  const char* v = std::getenv("SKELBLEND_CUDA_GRAPHS");
  return !(v && std::strcmp(v, "0") == 0);
}

}  // namespace sb
