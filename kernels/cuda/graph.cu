// CUDA graph capture and replay on the per-thread default stream (kernels/cuda/graph.h).
#include <cuda_runtime.h>

#include <vector>

#include "base/check.h"
#include "kernels/cuda/graph.h"

namespace sb::cuda {

namespace {
void check(cudaError_t e, const char* what) {
  if (e != cudaSuccess) SB_FAIL("[cuda_graph] {} failed: {}", what, cudaGetErrorString(e));
}
}  // namespace

void graph_begin_capture() {
  check(cudaStreamBeginCapture(cudaStreamPerThread, cudaStreamCaptureModeRelaxed), "cudaStreamBeginCapture");
}

void* graph_end_capture(GraphCounts* counts) {
  cudaGraph_t g = nullptr;
  check(cudaStreamEndCapture(cudaStreamPerThread, &g), "cudaStreamEndCapture");
  size_t n = 0;
  check(cudaGraphGetNodes(g, nullptr, &n), "cudaGraphGetNodes");
  if (counts) {
    *counts = GraphCounts{};
    std::vector<cudaGraphNode_t> nodes(n);
    if (n) check(cudaGraphGetNodes(g, nodes.data(), &n), "cudaGraphGetNodes");
    for (auto nd : nodes) {
      cudaGraphNodeType t;
      check(cudaGraphNodeGetType(nd, &t), "cudaGraphNodeGetType");
      if (t == cudaGraphNodeTypeKernel)
        counts->kernels++;
      else if (t == cudaGraphNodeTypeMemcpy)
        counts->copies++;
      else if (t == cudaGraphNodeTypeMemset)
        counts->memsets++;
      else
        counts->other++;
    }
  }
  cudaGraphExec_t exec = nullptr;
  const cudaError_t e = cudaGraphInstantiate(&exec, g, 0);
  cudaGraphDestroy(g);
  check(e, "cudaGraphInstantiate");
  return exec;
}

void graph_abort_capture() {
  cudaStreamCaptureStatus st = cudaStreamCaptureStatusNone;
  if (cudaStreamIsCapturing(cudaStreamPerThread, &st) == cudaSuccess && st != cudaStreamCaptureStatusNone) {
    cudaGraph_t g = nullptr;
    cudaStreamEndCapture(cudaStreamPerThread, &g);
    if (g) cudaGraphDestroy(g);
  }
  cudaGetLastError();  // an invalidated capture leaves a non-sticky error behind
}

void graph_replay(void* exec) {
  check(cudaGraphLaunch(static_cast<cudaGraphExec_t>(exec), cudaStreamPerThread), "cudaGraphLaunch");
}

void graph_destroy(void* exec) {
  if (exec) cudaGraphExecDestroy(static_cast<cudaGraphExec_t>(exec));
}

bool graph_capturing() {
  cudaStreamCaptureStatus st = cudaStreamCaptureStatusNone;
  return cudaStreamIsCapturing(cudaStreamPerThread, &st) == cudaSuccess && st == cudaStreamCaptureStatusActive;
}

}  // namespace sb::cuda
