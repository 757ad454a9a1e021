// Linked in CPU-only builds in place of kernels/cuda/graph.cu: capture and replay throw
// "[cuda_graph] has no CUDA build"; nothing is ever being captured.
#include "base/check.h"
#include "kernels/cuda/graph.h"

namespace sb::cuda {

void graph_begin_capture() { SB_FAIL("[cuda_graph] has no CUDA build"); }
void* graph_end_capture(GraphCounts*) { SB_FAIL("[cuda_graph] has no CUDA build"); }
void graph_abort_capture() {}
void graph_replay(void*) { SB_FAIL("[cuda_graph] has no CUDA build"); }
void graph_destroy(void*) {}
bool graph_capturing() { return false; }

}  // namespace sb::cuda
