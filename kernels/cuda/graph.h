// CUDA graphs of whole training steps, the runtime side (engine/cuda_graph.h builds on it): capture what
// the calling thread launches on its per-thread default stream (the kernels are compiled with
// --default-stream per-thread, so every launch and copy of the backend goes there), instantiate it, replay
// it, destroy it. Implemented in kernels/cuda/graph.cu, or by graph_stub.cpp (which throws
// "[cuda_graph] has no CUDA build") without nvcc. Checked by tests/cuda/test_cuda_graph.cpp.
#pragma once
#include <cstddef>

namespace sb::cuda {

struct GraphCounts {
  size_t kernels = 0, copies = 0, memsets = 0, other = 0;  // nodes of the captured graph, by kind
  size_t total() const { return kernels + copies + memsets + other; }
};

// Begins a capture (relaxed mode: the pooled allocator may still take new blocks from cudaMalloc while a
// private pool fills; a synchronising call such as a device-to-host copy still fails the capture).
void graph_begin_capture();
// Ends the capture and instantiates it: the executable graph (a cudaGraphExec_t), its node counts.
void* graph_end_capture(GraphCounts* counts);
// Ends a capture that failed half-way, discarding what it recorded, and clears the error state.
void graph_abort_capture();
void graph_replay(void* exec);
void graph_destroy(void* exec);
// True while the calling thread's stream is being captured.
bool graph_capturing();

}  // namespace sb::cuda
