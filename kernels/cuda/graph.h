// CUDA graphs of whole training steps, the runtime side (engine/cuda_graph.h builds on it): capture what
// the calling thread launches on its per-thread default stream (the kernels are compiled with
// --default-stream per-thread, so every launch and copy of the backend goes there), instantiate it, replay
// it, destroy it. Listed once (SB_CUDA_GRAPH_ENTRIES, kernels/kernel_list.h): implemented in
// kernels/cuda/graph.cu, or without nvcc defined from the list by kernels/cuda/no_cuda.cpp (capture and
// replay throw "[cuda_graph] has no CUDA build"; nothing is ever being captured). Checked by
// tests/cuda/test_cuda_graph.cpp and tests/kernels/test_no_cuda.cpp.
#pragma once
#include <cstddef>

#include "kernels/kernel_list.h"

namespace sb::cuda {

struct GraphCounts {
  size_t kernels = 0, copies = 0, memsets = 0, other = 0;  // nodes of the captured graph, by kind
  size_t total() const { return kernels + copies + memsets + other; }
};

// graph_begin_capture: begins a capture (relaxed mode: the pooled allocator may still take new blocks from
//   cudaMalloc while a private pool fills; a synchronising call such as a device-to-host copy still fails
//   the capture).
// graph_end_capture: ends the capture and instantiates it: the executable graph (a cudaGraphExec_t), its
//   node counts.
// graph_abort_capture: ends a capture that failed half-way, discarding what it recorded, and clears the
//   error state.
// graph_capturing: true while the calling thread's stream is being captured.
#define SB_CUDA_GRAPH_ENTRIES(X)                                              \
  X(THROWS, void, graph_begin_capture, "cuda_graph", (), )                    \
  X(THROWS, void*, graph_end_capture, "cuda_graph", (GraphCounts * counts), ) \
  X(RETURNS, void, graph_abort_capture, "cuda_graph", (), )                   \
  X(THROWS, void, graph_replay, "cuda_graph", (void* exec), )                 \
  X(RETURNS, void, graph_destroy, "cuda_graph", (void* exec), )               \
  X(RETURNS, bool, graph_capturing, "cuda_graph", (), false)

SB_DECLARE_CUDA_ENTRIES(SB_CUDA_GRAPH_ENTRIES)

}  // namespace sb::cuda
