// CPU Adam update (kernels/adam.h), dense and over element runs. Elementwise, so thread-count
// independent, and both forms evaluate the same per-element expression (adam_element), so an entry gets
// the same bits whichever form updates it.
#include "kernels/adam.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "base/check.h"
#include "kernels/parallel.h"

namespace sb::kern {

namespace {

template <class T>
struct AdamCoef {
  T step_size, bc2_sqrt, b1, b2, eps;
  AdamCoef(const int64_t* step, const AdamHyper& h) {
    const double t = static_cast<double>(*step);
    const T bc1 = static_cast<T>(1.0 - std::pow(h.beta1, t));
    bc2_sqrt = static_cast<T>(std::sqrt(1.0 - std::pow(h.beta2, t)));
    b1 = static_cast<T>(h.beta1);
    b2 = static_cast<T>(h.beta2);
    eps = static_cast<T>(h.eps);
    step_size = static_cast<T>(h.lr) / bc1;
  }
};

// Elements [b, e): the one update formula of both kernels.
template <class T>
inline void adam_range(int64_t b, int64_t e, T* p, const T* g, T* m, T* v, const AdamCoef<T>& c) {
  // The four arrays never overlap (distinct tensors), so the loop is vectorised; sqrt and division are
  // correctly rounded in every lane, so the bits equal the scalar loop's.
#pragma omp simd
  for (int64_t i = b; i < e; ++i) {
    const T gi = g[i];
    m[i] = c.b1 * m[i] + (T(1) - c.b1) * gi;
    v[i] = c.b2 * v[i] + (T(1) - c.b2) * gi * gi;
    const T denom = std::sqrt(v[i]) / c.bc2_sqrt + c.eps;
    p[i] = p[i] - c.step_size * (m[i] / denom);
  }
}

constexpr int64_t kGrain = 1 << 14;  // elements per parallel chunk

}  // namespace

template <class T>
void adam_update(int64_t n, T* p, const T* g, T* m, T* v, const int64_t* step, const AdamHyper& h) {
  const AdamCoef<T> c(step, h);
  parallel_for((n + kGrain - 1) / kGrain,
               [&](int64_t k) { adam_range(k * kGrain, std::min(n, (k + 1) * kGrain), p, g, m, v, c); });
}

template <class T>
void adam_update_runs(int64_t nruns, const int64_t* runs, T* p, const T* g, T* m, T* v, const int64_t* step,
                      const AdamHyper& h) {
  const AdamCoef<T> c(step, h);
  // Chunks of whole runs of about kGrain elements each, so small runs do not cost a task each.
  static thread_local std::vector<int64_t> cut_tls;
  std::vector<int64_t>& cut = cut_tls;
  cut.assign(1, 0);
  int64_t acc = 0;
  for (int64_t r = 0; r < nruns; ++r) {
    SB_CHECK(runs[2 * r] <= runs[2 * r + 1], "[adam] expected runs [begin, end) with begin <= end, got [{}, {})",
             runs[2 * r], runs[2 * r + 1]);
    acc += runs[2 * r + 1] - runs[2 * r];
    if (acc >= kGrain || r + 1 == nruns) {
      cut.push_back(r + 1);
      acc = 0;
    }
  }
  const std::vector<int64_t>& cuts = cut;  // bound by reference, not named as a thread_local in the lambda
  parallel_for(static_cast<int64_t>(cuts.size()) - 1, [&](int64_t k) {
    for (int64_t r = cuts[k]; r < cuts[k + 1]; ++r) adam_range(runs[2 * r], runs[2 * r + 1], p, g, m, v, c);
  });
}

SB_INSTANTIATE_CPU_KERNELS(SB_ADAM_KERNELS)
template void adam_update_runs<float>(int64_t, const int64_t*, float*, const float*, float*, float*, const int64_t*,
                                      const AdamHyper&);
template void adam_update_runs<double>(int64_t, const int64_t*, double*, const double*, double*, double*,
                                       const int64_t*, const AdamHyper&);

}  // namespace sb::kern
