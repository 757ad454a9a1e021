// Helpers for the kernel-level tests (tests/kernels): thread-count control for determinism checks, a
// ragged segment table that owns its arrays, random vectors, bitwise comparison, the modulation variants.
#pragma once
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <random>
#include <vector>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "kernels/modulate.h"
#include "kernels/segments.h"
#include "kernels/skeleton_conv.h"

namespace sb::test {

// Runs f with the OpenMP team size set to n, then restores the previous setting.
template <class F>
void with_threads(int n, F&& f) {
#ifdef _OPENMP
  const int prev = omp_get_max_threads();
  omp_set_num_threads(n);
  f();
  omp_set_num_threads(prev);
#else
  (void)n;
  f();
#endif
}

// A skeleton-conv geometry over host neighbour lists (ptr/idx must outlive it); the reverse lists, where a
// kernel needs them, are set by the caller.
inline kern::SkelConvGeom conv_geometry(int64_t eo, int64_t ei, int64_t cpo, int64_t cpi, int64_t ksize,
                                        const std::vector<int32_t>& ptr, const std::vector<int32_t>& idx) {
  kern::SkelConvGeom g;
  g.entities_out = eo;
  g.entities_in = ei;
  g.cout_per = cpo;
  g.cin_per = cpi;
  g.ksize = ksize;
  g.nbr_ptr = ptr.data();
  g.nbr_idx = idx.data();
  return g;
}

// A ragged table that owns its arrays (kern::Segments only points at them).
struct Seg {
  std::vector<int64_t> len, start;
  explicit Seg(std::vector<int64_t> l) : len(std::move(l)), start(len.size()) {
    for (size_t k = 1; k < len.size(); ++k) start[k] = start[k - 1] + len[k - 1];
  }
  int64_t count() const { return static_cast<int64_t>(len.size()); }
  int64_t total() const {
    int64_t t = 0;
    for (auto v : len) t += v;
    return t;
  }
  kern::Segments view() const { return {count(), len.data(), start.data(), total()}; }
};

template <class T>
std::vector<T> random_vec(size_t n, unsigned seed, double lo = -1.0, double hi = 1.0) {
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> d(lo, hi);
  std::vector<T> v(n);
  for (auto& x : v) x = static_cast<T>(d(g));
  return v;
}

// <a, b> and sum |a_i b_i| (the scale of a dot-product identity's rounding).
inline double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}
inline double abs_dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += std::abs(a[i] * b[i]);
  return s;
}

// Bitwise equality of two vectors (determinism checks).
template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

// The determinism rule of kernels/parallel.h: run() (returning the kernels' outputs as a list of
// vectors) gives the same bits with 2 and 3 threads as with 1.
template <class F>
void check_same_bits_for_1_2_3_threads(F&& run) {
  decltype(run()) one;
  with_threads(1, [&] { one = run(); });
  for (int t : {2, 3}) {
    decltype(run()) got;
    with_threads(t, [&] { got = run(); });
    REQUIRE(got.size() == one.size());
    for (size_t k = 0; k < one.size(); ++k) {
      INFO(t << " threads, output " << k);
      CHECK(same_bits(got[k], one[k]));
    }
  }
}

// Every modulation variant over C channels: each norm (none, instance, batch) x SPADE (1 + gamma) or FiLM
// x computed or given statistics (given only with a norm), eps 1e-5.
inline std::vector<kern::ModulateDesc> modulate_descs(int64_t C) {
  std::vector<kern::ModulateDesc> v;
  for (kern::NormKind n : {kern::NormKind::None, kern::NormKind::Instance, kern::NormKind::Batch})
    for (bool one_plus : {true, false})
      for (bool given : {false, true}) {
        if (given && n == kern::NormKind::None) continue;
        kern::ModulateDesc d;
        d.channels = C;
        d.norm = n;
        d.one_plus = one_plus;
        d.use_given_stats = given;
        d.eps = 1e-5;
        v.push_back(d);
      }
  return v;
}

}  // namespace sb::test
