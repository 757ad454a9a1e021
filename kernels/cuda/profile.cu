// Per-kernel GPU timing with CUDA events (kernels/cuda/profile.h says what is measured and how).
#include <cuda_runtime.h>

#include <cstring>
#include <map>
#include <mutex>
#include <utility>

#include "base/check.h"
#include "kernels/cuda/graph.h"
#include "kernels/cuda/profile.h"

namespace sb::cuda::profile {

namespace {

struct Mark {
  cudaEvent_t event;
  const char* phase;
  const char* file;
  const char* op;
};

struct State {
  std::mutex mu;
  std::vector<cudaEvent_t> pool;  // created once, reused by every start()
  std::vector<Mark> marks;        // marks[0] is start()'s event
};

State& state() {
  static State s;
  return s;
}

void check(cudaError_t e, const char* what) {
  if (e != cudaSuccess) SB_FAIL("[profile] {} failed: {}", what, cudaGetErrorString(e));
}

void record(const char* phase, const char* file, const char* op) {
  State& s = state();
  std::lock_guard<std::mutex> lock(s.mu);
  const size_t i = s.marks.size();
  if (i == s.pool.size()) {
    cudaEvent_t e;
    check(cudaEventCreate(&e), "cudaEventCreate");
    s.pool.push_back(e);
  }
  check(cudaEventRecord(s.pool[i], cudaStreamPerThread), "cudaEventRecord");
  s.marks.push_back({s.pool[i], phase, file, op});
}

// "kernels/cuda/skeleton_conv.cu" -> "skeleton_conv"; the shared helper header's launches are named by op.
std::string family_of(const char* file, const char* op) {
  std::string f = file ? file : "";
  const size_t slash = f.find_last_of('/');
  if (slash != std::string::npos) f = f.substr(slash + 1);
  const size_t dot = f.find('.');
  if (dot != std::string::npos) f = f.substr(0, dot);
  return f == "common" ? std::string(op) : f;
}

}  // namespace

void start() {
  check(cudaDeviceSynchronize(), "cudaDeviceSynchronize");
  state().marks.clear();
  record("start", "", "start");
  g_on = true;
}

void stop() { g_on = false; }

void on_launch(const char* file, const char* op) {
  if (graph_capturing()) return;
  record(current_phase(), file, op);
}

std::vector<Row> collect() {
  check(cudaDeviceSynchronize(), "cudaDeviceSynchronize");
  State& s = state();
  std::lock_guard<std::mutex> lock(s.mu);
  std::vector<Row> rows;
  std::map<std::string, size_t> at;
  for (size_t i = 1; i < s.marks.size(); ++i) {
    float ms = 0;
    check(cudaEventElapsedTime(&ms, s.marks[i - 1].event, s.marks[i].event), "cudaEventElapsedTime");
    const std::string fam = family_of(s.marks[i].file, s.marks[i].op);
    const std::string key = std::string(s.marks[i].phase) + '\n' + fam + '\n' + s.marks[i].op;
    auto it = at.find(key);
    if (it == at.end()) {
      it = at.emplace(key, rows.size()).first;
      rows.push_back({s.marks[i].phase, fam, s.marks[i].op, 0, 0});
    }
    rows[it->second].kernels += 1;
    rows[it->second].ms += ms;
  }
  return rows;
}

}  // namespace sb::cuda::profile
