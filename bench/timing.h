// Timing shared by the kernel benchmarks (bench/bench_skeleton_conv.cpp, bench/bench_kernels.cpp): the
// wall and thread-CPU clocks in milliseconds, and the sorted times of repeated calls after two warm-up
// calls (scratch buffers grow and caches fill there), so a bench reports the fastest and the median.
// Header-only so each bench stays one executable.
#pragma once
#include <algorithm>
#include <chrono>
#include <ctime>
#include <functional>
#include <vector>

namespace sb::bench {

inline double wall_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The calling thread's CPU time (meaningful for one-thread runs only).
inline double thread_cpu_ms() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

// The times of `reps` calls of f (at least one) by `clock`, fastest first.
inline std::vector<double> sorted_times_ms(int reps, const std::function<void()>& f, double (*clock)() = wall_ms) {
  f();
  f();
  std::vector<double> ms;
  for (int r = 0; r < std::max(reps, 1); ++r) {
    const double t0 = clock();
    f();
    ms.push_back(clock() - t0);
  }
  std::sort(ms.begin(), ms.end());
  return ms;
}

}  // namespace sb::bench
