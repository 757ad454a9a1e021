// CPU Adam update (kernels/adam.h): dense, over element runs, and over every tensor of a group at once.
// Elementwise, so thread-count independent, and every form evaluates the same per-element expression
// (adam_element, kernels/adam_formula.h), so an entry gets the same bits whichever form updates it.
#include "kernels/adam.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "base/check.h"
#include "kernels/parallel.h"

namespace sb::kern {

namespace {

// Elements [b, e): the one update formula of every form (kernels/adam_formula.h).
template <class T>
inline void adam_range(int64_t b, int64_t e, T* p, const T* g, T* m, T* v, const AdamCoef<T>& c) {
  // The four arrays never overlap (distinct tensors), so the loop is vectorised; sqrt and division are
  // correctly rounded in every lane, so the bits equal the scalar loop's.
#pragma omp simd
  for (int64_t i = b; i < e; ++i) adam_element(p[i], m[i], v[i], g[i], c);
}

// The same with a gradient of two terms, g[i] + g2[i] (adam_update_multi's g2; null: adam_range).
template <class T>
inline void adam_range(int64_t b, int64_t e, T* p, const T* g, const T* g2, T* m, T* v, const AdamCoef<T>& c) {
  if (g2 == nullptr) return adam_range(b, e, p, g, m, v, c);
#pragma omp simd
  for (int64_t i = b; i < e; ++i) adam_element(p[i], m[i], v[i], gradient_at(g, g2, i), c);
}

constexpr int64_t kGrain = 1 << 14;  // elements per parallel chunk

}  // namespace

template <class T>
void adam_update(int64_t n, T* p, const T* g, T* m, T* v, const int64_t* step, const AdamHyper& h) {
  const AdamCoef<T> c = adam_coef<T>(*step, h);
  parallel_for((n + kGrain - 1) / kGrain,
               [&](int64_t k) { adam_range(k * kGrain, std::min(n, (k + 1) * kGrain), p, g, m, v, c); });
}

namespace {
// Appends to `cuts` the ends of chunks of whole runs of about kGrain elements each (so small runs do
// not cost a task each), checking every run.
void run_cuts(int64_t nruns, const int64_t* runs, std::vector<int64_t>& cuts) {
  int64_t acc = 0;
  for (int64_t r = 0; r < nruns; ++r) {
    SB_CHECK(runs[2 * r] <= runs[2 * r + 1], "[adam] expected runs [begin, end) with begin <= end, got [{}, {})",
             runs[2 * r], runs[2 * r + 1]);
    acc += runs[2 * r + 1] - runs[2 * r];
    if (acc >= kGrain || r + 1 == nruns) {
      cuts.push_back(r + 1);
      acc = 0;
    }
  }
}
}  // namespace

template <class T>
void adam_update_runs(int64_t nruns, const int64_t* runs, T* p, const T* g, T* m, T* v, const int64_t* step,
                      const AdamHyper& h) {
  const AdamCoef<T> c = adam_coef<T>(*step, h);
  static thread_local std::vector<int64_t> cut_tls;
  std::vector<int64_t>& cut = cut_tls;
  cut.assign(1, 0);
  run_cuts(nruns, runs, cut);
  const std::vector<int64_t>& cuts = cut;  // bound by reference, not named as a thread_local in the lambda
  parallel_for(static_cast<int64_t>(cuts.size()) - 1, [&](int64_t k) {
    for (int64_t r = cuts[k]; r < cuts[k + 1]; ++r) adam_range(runs[2 * r], runs[2 * r + 1], p, g, m, v, c);
  });
}

namespace {
// One task of adam_update_multi: tensor `tensor`'s elements [begin, end), or with runs its runs [begin, end).
struct MultiItem {
  int64_t tensor, begin, end;
};
}  // namespace

template <class T>
void adam_update_multi(const AdamTable<T>& t, const T* const* g, const T* const* g2, const int64_t* step,
                       const AdamHyper& h) {
  SB_CHECK(t.count >= 0 && (t.count == 0 || (t.slots != nullptr && g != nullptr)) && step != nullptr,
           "[adam_update_multi] expected {} slots, gradient pointers and a step pointer, got null", t.count);
  const AdamCoef<T> c = adam_coef<T>(*step, h);
  // Every tensor's chunks (dense: kGrain elements; runs: whole runs of about kGrain) as one task list, so
  // the whole group costs one parallel region.
  static thread_local std::vector<MultiItem> items_tls;
  static thread_local std::vector<int64_t> cut_tls;
  std::vector<MultiItem>& items = items_tls;
  items.clear();
  for (int64_t i = 0; i < t.count; ++i) {
    const AdamSlot<T>& s = t.slots[i];
    if (g[i] == nullptr) continue;
    SB_CHECK(s.n >= 0 && (s.n == 0 || (s.p != nullptr && s.m != nullptr && s.v != nullptr)),
             "[adam_update_multi] tensor {}: expected parameter and moment pointers for {} elements", i, s.n);
    if (s.nruns == 0) {
      for (int64_t b = 0; b < s.n; b += kGrain) items.push_back({i, b, std::min(s.n, b + kGrain)});
    } else {
      SB_CHECK(s.nruns > 0 && s.runs != nullptr, "[adam_update_multi] tensor {}: {} runs without a run list", i,
               s.nruns);
      std::vector<int64_t>& cut = cut_tls;
      cut.assign(1, 0);
      run_cuts(s.nruns, s.runs, cut);
      for (size_t k = 0; k + 1 < cut.size(); ++k) items.push_back({i, cut[k], cut[k + 1]});
    }
  }
  const std::vector<MultiItem>& work = items;  // bound by reference, not named as a thread_local in the lambda
  parallel_for(static_cast<int64_t>(work.size()), [&](int64_t k) {
    const MultiItem& it = work[k];
    const AdamSlot<T>& s = t.slots[it.tensor];
    const T* gi = g[it.tensor];
    const T* gj = g2 ? g2[it.tensor] : nullptr;
    if (s.nruns == 0) {
      adam_range(it.begin, it.end, s.p, gi, gj, s.m, s.v, c);
    } else {
      for (int64_t r = it.begin; r < it.end; ++r)
        adam_range(s.runs[2 * r], s.runs[2 * r + 1], s.p, gi, gj, s.m, s.v, c);
    }
  });
}

SB_INSTANTIATE_CPU_KERNELS(SB_ADAM_KERNELS)
template void adam_update_runs<float>(int64_t, const int64_t*, float*, const float*, float*, float*, const int64_t*,
                                      const AdamHyper&);
template void adam_update_runs<double>(int64_t, const int64_t*, double*, const double*, double*, double*,
                                       const int64_t*, const AdamHyper&);

}  // namespace sb::kern
