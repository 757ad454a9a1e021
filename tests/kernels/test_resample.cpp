// Kernel-level tests of linear resampling (kernels/resample.h): the forward against naive loops written
// straight from SPEC §4, the gather adjoint against a naive scatter (bit for bit: same additions in the
// same order), explicit transposes on small sizes, the dot-product identity <Ax, y> = <x, A^T y> in
// float64, ragged segments, error messages and thread determinism.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "base/check.h"
#include "kernels/resample.h"

#include "support/kernel_test.h"

using namespace sb::kern;
using namespace sb::test;

namespace {

// ---- naive references, straight from SPEC §4 ----------------------------------------------------------

struct NaiveTap {
  int64_t i0, i1;
  double w;
};
NaiveTap naive_tap(int64_t j, int64_t Li, int64_t Lo) {
  double src = (static_cast<double>(Li) / static_cast<double>(Lo)) * (j + 0.5) - 0.5;
  if (src < 0) src = 0;
  const int64_t i0 = static_cast<int64_t>(std::floor(src));
  return {i0, std::min(i0 + 1, Li - 1), src - static_cast<double>(i0)};
}

template <class T>
std::vector<T> naive_resample(int64_t C, const Seg& in, const Seg& out, const std::vector<T>& x) {
  std::vector<T> y(C * out.total());
  for (size_t k = 0; k < in.len.size(); ++k)
    for (int64_t c = 0; c < C; ++c)
      for (int64_t j = 0; j < out.len[k]; ++j) {
        const auto t = naive_tap(j, in.len[k], out.len[k]);
        const T* xr = &x[C * in.start[k] + c * in.len[k]];
        const T w = static_cast<T>(t.w);
        y[C * out.start[k] + c * out.len[k] + j] = (T(1) - w) * xr[t.i0] + w * xr[t.i1];
      }
  return y;
}

template <class T>
std::vector<T> naive_resample_scatter(int64_t C, const Seg& in, const Seg& out, const std::vector<T>& gy) {
  std::vector<T> gx(C * in.total(), T(0));
  for (size_t k = 0; k < in.len.size(); ++k)
    for (int64_t c = 0; c < C; ++c)
      for (int64_t j = 0; j < out.len[k]; ++j) {
        const auto t = naive_tap(j, in.len[k], out.len[k]);
        T* gr = &gx[C * in.start[k] + c * in.len[k]];
        const T w = static_cast<T>(t.w);
        const T g = gy[C * out.start[k] + c * out.len[k] + j];
        gr[t.i0] += (T(1) - w) * g;
        gr[t.i1] += w * g;
      }
  return gx;
}

// ---- kernel wrappers -----------------------------------------------------------------------------------

template <class T>
std::vector<T> resample(int64_t C, const Seg& in, const Seg& out, const std::vector<T>& x) {
  std::vector<T> y(C * out.total(), T(-7));
  resample_linear_forward<T>(C, in.view(), out.view(), x.data(), y.data());
  return y;
}
template <class T>
std::vector<T> resample_adj(int64_t C, const Seg& in, const Seg& out, const std::vector<T>& gy) {
  std::vector<T> gx(C * in.total(), T(-7));  // garbage: the adjoint must overwrite
  resample_linear_adjoint<T>(C, in.view(), out.view(), gy.data(), gx.data());
  return gx;
}
// The length pairs every resampling test runs over (single segments), and a ragged mix of them.
const std::vector<std::pair<int64_t, int64_t>> kPairs = {{72, 96}, {360, 72}, {3, 5},  {5, 3},  {7, 7},
                                                         {96, 72}, {1, 4},    {4, 1},  {2, 9},  {300, 360},
                                                         {13, 4},  {4, 13},   {11, 6}, {6, 11}, {128, 170}};

}  // namespace

// ---- resampling -----------------------------------------------------------------------------------------

TEST_CASE("resample_linear: hand-computed taps for 3->5 and 5->3", "[kernels]") {
  const std::vector<double> x3 = {1.0, 10.0, 100.0};
  // scale 0.6: src = 0, 0.4, 1.0, 1.6, 2.2 (clamped at the last frame)
  const auto y5 = resample(1, Seg({3}), Seg({5}), x3);
  const std::vector<double> want5 = {1.0, 0.6 * 1 + 0.4 * 10, 10.0, 0.4 * 10 + 0.6 * 100, 100.0};
  for (int j = 0; j < 5; ++j) CHECK(y5[j] == Approx(want5[j]).epsilon(1e-14));
  const std::vector<double> x5 = {1.0, 2.0, 4.0, 8.0, 16.0};
  // scale 5/3: src = 1/3, 2, 11/3
  const auto y3 = resample(1, Seg({5}), Seg({3}), x5);
  const std::vector<double> want3 = {2.0 / 3 * 1 + 1.0 / 3 * 2, 4.0, 1.0 / 3 * 8 + 2.0 / 3 * 16};
  for (int j = 0; j < 3; ++j) CHECK(y3[j] == Approx(want3[j]).epsilon(1e-14));
}

TEST_CASE("resample_linear: equal lengths are the identity, bit for bit", "[kernels]") {
  for (int64_t L : {1, 3, 7, 72, 361}) {
    const auto xd = random_vec<double>(3 * L, 1);
    const auto xf = random_vec<float>(3 * L, 2);
    CHECK(same_bits(resample(3, Seg({L}), Seg({L}), xd), xd));
    CHECK(same_bits(resample(3, Seg({L}), Seg({L}), xf), xf));
    CHECK(same_bits(resample_adj(3, Seg({L}), Seg({L}), xd), xd));
  }
}

TEST_CASE("resample_linear: forward matches the naive loop, up- and downsampling", "[kernels]") {
  const int64_t C = 3;
  unsigned seed = 10;
  for (auto [li, lo] : kPairs) {
    INFO("L_in " << li << " -> L_out " << lo);
    const Seg in({li}), out({lo});
    const auto xd = random_vec<double>(C * li, seed++);
    const auto xf = random_vec<float>(C * li, seed++);
    CHECK(same_bits(resample(C, in, out, xd), naive_resample(C, in, out, xd)));
    CHECK(same_bits(resample(C, in, out, xf), naive_resample(C, in, out, xf)));
  }
}

TEST_CASE("resample_linear: adjoint matches the naive scatter bit for bit, ragged segments", "[kernels]") {
  std::vector<int64_t> li, lo;
  for (auto [a, b] : kPairs) li.push_back(a), lo.push_back(b);
  const Seg in(li), out(lo);
  for (int64_t C : {1, 4}) {
    const auto gd = random_vec<double>(C * out.total(), 20 + C);
    const auto gf = random_vec<float>(C * out.total(), 30 + C);
    CHECK(same_bits(resample_adj(C, in, out, gd), naive_resample_scatter(C, in, out, gd)));
    CHECK(same_bits(resample_adj(C, in, out, gf), naive_resample_scatter(C, in, out, gf)));
    // And the ragged forward is the per-segment naive loop.
    const auto xd = random_vec<double>(C * in.total(), 40 + C);
    CHECK(same_bits(resample(C, in, out, xd), naive_resample(C, in, out, xd)));
  }
}

TEST_CASE("resample_linear: adjoint is the transpose, ragged segments", "[kernels]") {
  // Explicit matrices on small ragged sizes: column i of A is A e_i, row i of A^T gy is (A^T e_j)_i.
  const Seg in({3, 5, 4, 1, 6}), out({5, 3, 4, 3, 11});
  const int64_t C = 2, n_in = C * in.total(), n_out = C * out.total();
  std::vector<double> A(n_out * n_in), At(n_in * n_out);
  for (int64_t i = 0; i < n_in; ++i) {
    std::vector<double> e(n_in, 0.0);
    e[i] = 1.0;
    const auto col = resample(C, in, out, e);
    for (int64_t j = 0; j < n_out; ++j) A[j * n_in + i] = col[j];
  }
  for (int64_t j = 0; j < n_out; ++j) {
    std::vector<double> e(n_out, 0.0);
    e[j] = 1.0;
    const auto col = resample_adj(C, in, out, e);
    for (int64_t i = 0; i < n_in; ++i) At[i * n_out + j] = col[i];
  }
  for (int64_t j = 0; j < n_out; ++j)
    for (int64_t i = 0; i < n_in; ++i) REQUIRE(At[i * n_out + j] == A[j * n_in + i]);
  // Rows of A are convex combinations (the weights sum to 1) that never cross a segment boundary.
  for (int64_t j = 0; j < n_out; ++j) {
    double s = 0;
    for (int64_t i = 0; i < n_in; ++i) s += A[j * n_in + i];
    REQUIRE(s == Approx(1.0).epsilon(1e-15));
  }
}

TEST_CASE("resample_linear: dot-product identity <Ax, y> = <x, A^T y> in float64", "[kernels]") {
  std::vector<int64_t> li, lo;
  for (auto [a, b] : kPairs) li.push_back(a), lo.push_back(b);
  const Seg in(li), out(lo);
  const int64_t C = 5;
  for (unsigned trial = 0; trial < 3; ++trial) {
    const auto x = random_vec<double>(C * in.total(), 100 + trial);
    const auto y = random_vec<double>(C * out.total(), 200 + trial);
    const auto Ax = resample(C, in, out, x);
    const auto Aty = resample_adj(C, in, out, y);
    const double lhs = dot(Ax, y), rhs = dot(x, Aty);
    CHECK(std::abs(lhs - rhs) <= 1e-12 * abs_dot(Ax, y));
  }
}

TEST_CASE("resample_linear: rejects mismatched or empty segment tables", "[kernels]") {
  std::vector<double> x(20), y(20);
  const Seg a({3, 4}), b({5}), z({0});
  CHECK_THROWS_WITH(resample_linear_forward<double>(1, a.view(), b.view(), x.data(), y.data()),
                    Catch::Contains("[resample_linear]"));
  CHECK_THROWS_AS(resample_linear_adjoint<double>(1, z.view(), z.view(), x.data(), y.data()), sb::Error);
}

TEST_CASE("resample_linear: bit-identical for 1, 2 and 3 threads", "[kernels]") {
  const Seg in({360, 72, 300, 5}), out({72, 96, 360, 3});
  const int64_t C = 24;
  const auto x = random_vec<float>(C * in.total(), 7);
  const auto gy = random_vec<float>(C * out.total(), 8);
  std::vector<float> y1, g1;
  with_threads(1, [&] { y1 = resample(C, in, out, x), g1 = resample_adj(C, in, out, gy); });
  for (int t : {2, 3}) {
    std::vector<float> y, g;
    with_threads(t, [&] { y = resample(C, in, out, x), g = resample_adj(C, in, out, gy); });
    CHECK(same_bits(y, y1));
    CHECK(same_bits(g, g1));
  }
}
