// Thread helpers for the CPU kernels. Determinism rule: work is split into tiles whose boundaries depend
// only on the problem size (never on the thread count), and partial results are combined in tile order,
// so 1, 2 or 3 threads give identical bits.
#pragma once
#include <cstdint>
#ifdef _OPENMP
#include <omp.h>
#endif

namespace sb::kern {

inline int max_threads() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

// Runs f(i) for i in [0, n), in parallel when the work is worth it (each i is independent).
template <class F>
inline void parallel_for(int64_t n, F&& f, int64_t min_parallel = 2) {
#ifdef _OPENMP
  if (n >= min_parallel && max_threads() > 1) {
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < n; ++i) f(i);
    return;
  }
#endif
  for (int64_t i = 0; i < n; ++i) f(i);
}

}  // namespace sb::kern
