// Kernel-level tests of gathers, scatter-adds, the cross product and batched GEMM
// (kernels/index_linalg.h), called directly on raw arrays: hand-built answers (repeated and empty index
// lists, the basis cross products, a 2x3 by 3x2 product, k = 0), random inputs against naive loops
// (index_add bit for bit: it promises ascending source order), out-of-range indices refused with the
// op's name, odd GEMM sizes, and identical bits for 1, 2 and 3 threads.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "base/check.h"
#include "kernels/index_linalg.h"

#include "support/kernel_test.h"

using namespace sb::kern;
using namespace sb::test;

namespace {

template <class T>
std::vector<T> naive_index_add(int64_t outer, int64_t n_out, int64_t inner, const std::vector<int64_t>& idx,
                               const std::vector<T>& x) {
  const int64_t n_idx = static_cast<int64_t>(idx.size());
  std::vector<T> y(static_cast<size_t>(outer * n_out * inner), T(0));
  for (int64_t o = 0; o < outer; ++o)
    for (int64_t j = 0; j < n_idx; ++j)
      for (int64_t i = 0; i < inner; ++i) y[(o * n_out + idx[j]) * inner + i] += x[(o * n_idx + j) * inner + i];
  return y;
}

// c = a b in float64 with the |a||b| scale of its rounding.
struct NaiveGemm {
  std::vector<double> c, scale;
};
template <class T>
NaiveGemm naive_matmul(int64_t batch, int64_t m, int64_t k, int64_t n, const std::vector<T>& a,
                       const std::vector<T>& b) {
  NaiveGemm r{std::vector<double>(static_cast<size_t>(batch * m * n)),
              std::vector<double>(static_cast<size_t>(batch * m * n))};
  for (int64_t q = 0; q < batch; ++q)
    for (int64_t i = 0; i < m; ++i)
      for (int64_t j = 0; j < n; ++j) {
        double s = 0, sa = 0;
        for (int64_t l = 0; l < k; ++l) {
          const double p = static_cast<double>(a[(q * m + i) * k + l]) * static_cast<double>(b[(q * k + l) * n + j]);
          s += p, sa += std::abs(p);
        }
        r.c[(q * m + i) * n + j] = s, r.scale[(q * m + i) * n + j] = sa;
      }
  return r;
}

}  // namespace

TEST_CASE("index_linalg: index_select gathers rows, repeats and an empty index list", "[kernels]") {
  // x (outer 2, n_in 3, inner 2)
  const std::vector<double> x = {0, 1, 10, 11, 20, 21, 100, 101, 110, 111, 120, 121};
  const std::vector<int64_t> idx = {2, 0, 2};
  std::vector<double> y(12, -7);
  index_select<double>(2, 3, 2, idx.data(), 3, x.data(), y.data());
  CHECK(y == std::vector<double>{20, 21, 0, 1, 20, 21, 120, 121, 100, 101, 120, 121});
  std::vector<double> none = {-7};
  index_select<double>(2, 3, 2, idx.data(), 0, x.data(), none.data());
  CHECK(none[0] == -7);
}

TEST_CASE("index_linalg: index_add zeroes the output and accumulates repeated indices", "[kernels]") {
  // x (outer 1, n_idx 4, inner 2) into y (1, n_out 3, 2)
  const std::vector<double> x = {1, 2, 3, 4, 5, 6, 7, 8};
  const std::vector<int64_t> idx = {2, 0, 2, 2};
  std::vector<double> y(6, -7);
  index_add<double>(1, 3, 2, idx.data(), 4, x.data(), y.data());
  CHECK(y == std::vector<double>{3, 4, 0, 0, 1 + 5 + 7, 2 + 6 + 8});
  index_add<double>(1, 3, 2, idx.data(), 0, x.data(), y.data());  // no sources: all zeros
  CHECK(y == std::vector<double>(6, 0.0));
}

TEST_CASE("index_linalg: indices out of range are refused with the op's name", "[kernels]") {
  std::vector<double> x(12), y(12);
  const std::vector<int64_t> bad = {0, 3}, neg = {-1};
  CHECK_THROWS_WITH(index_select<double>(2, 3, 2, bad.data(), 2, x.data(), y.data()),
                    Catch::Contains("[index_select]") && Catch::Contains("index 3"));
  CHECK_THROWS_WITH(index_add<double>(2, 3, 2, neg.data(), 1, x.data(), y.data()),
                    Catch::Contains("[index_add]") && Catch::Contains("index -1"));
  CHECK_THROWS_AS(index_select<float>(1, 3, 1, neg.data(), 1, reinterpret_cast<const float*>(x.data()),
                                      reinterpret_cast<float*>(y.data())),
                  sb::Error);
}

TEMPLATE_TEST_CASE("index_linalg: random gathers and scatter-adds match naive loops bit for bit", "[kernels]", float,
                   double) {
  struct Case {
    int64_t outer, n_in, inner, n_idx;
  };
  unsigned seed = 200;
  for (const Case& c : std::vector<Case>{{1, 1, 1, 1}, {3, 7, 5, 11}, {2, 29, 174, 40}, {17, 4, 1, 9}}) {
    INFO("outer " << c.outer << " n " << c.n_in << " inner " << c.inner << " n_idx " << c.n_idx);
    std::vector<int64_t> idx(static_cast<size_t>(c.n_idx));
    for (int64_t j = 0; j < c.n_idx; ++j) idx[j] = (j * 5 + 3) % c.n_in;  // repeats once n_idx > n_in
    const auto x = random_vec<TestType>(static_cast<size_t>(c.outer * c.n_in * c.inner), seed++);
    std::vector<TestType> y(static_cast<size_t>(c.outer * c.n_idx * c.inner), TestType(-7)), want(y.size());
    index_select<TestType>(c.outer, c.n_in, c.inner, idx.data(), c.n_idx, x.data(), y.data());
    for (int64_t o = 0; o < c.outer; ++o)
      for (int64_t j = 0; j < c.n_idx; ++j)
        for (int64_t i = 0; i < c.inner; ++i)
          want[(o * c.n_idx + j) * c.inner + i] = x[(o * c.n_in + idx[j]) * c.inner + i];
    CHECK(same_bits(y, want));
    // The adjoint: the gathered gradient scattered back.
    const auto gy = random_vec<TestType>(y.size(), seed++);
    std::vector<TestType> gx(x.size(), TestType(-7));
    index_add<TestType>(c.outer, c.n_in, c.inner, idx.data(), c.n_idx, gy.data(), gx.data());
    CHECK(same_bits(gx, naive_index_add(c.outer, c.n_in, c.inner, idx, gy)));
  }
}

TEST_CASE("index_linalg: cross3 of the basis vectors and along an inner axis", "[kernels]") {
  // (outer 1, 3, inner 2): column 0 is e_x x e_y, column 1 is e_y x e_z.
  const std::vector<double> a = {1, 0, 0, 1, 0, 0}, b = {0, 0, 1, 0, 0, 1};
  std::vector<double> c(6, -7);
  cross3<double>(1, 2, a.data(), b.data(), c.data());
  CHECK(c == std::vector<double>{0, 1, 0, 0, 1, 0});
  const std::vector<double> u = {1, 2, 3}, v = {4, 5, 6};
  cross3<double>(1, 1, u.data(), v.data(), c.data());
  CHECK(std::vector<double>(c.begin(), c.begin() + 3) == std::vector<double>{-3, 6, -3});
}

TEMPLATE_TEST_CASE("index_linalg: random cross3 matches the naive formula and is anti-commutative", "[kernels]", float,
                   double) {
  const int64_t outer = 7, inner = 13;
  const auto a = random_vec<TestType>(static_cast<size_t>(outer * 3 * inner), 210);
  const auto b = random_vec<TestType>(a.size(), 211);
  std::vector<TestType> ab(a.size()), ba(a.size()), want(a.size());
  cross3<TestType>(outer, inner, a.data(), b.data(), ab.data());
  cross3<TestType>(outer, inner, b.data(), a.data(), ba.data());
  for (int64_t o = 0; o < outer; ++o)
    for (int64_t i = 0; i < inner; ++i) {
      auto at = [&](const std::vector<TestType>& v, int d) { return v[(o * 3 + d) * inner + i]; };
      for (int d = 0; d < 3; ++d) {
        const int p = (d + 1) % 3, q = (d + 2) % 3;
        want[(o * 3 + d) * inner + i] = at(a, p) * at(b, q) - at(a, q) * at(b, p);
      }
    }
  CHECK(same_bits(ab, want));
  bool anti = true;
  for (size_t i = 0; i < ab.size(); ++i) anti = anti && ab[i] == -ba[i];
  CHECK(anti);
}

TEST_CASE("index_linalg: matmul of a hand-built 2x3 by 3x2, a batch of two and k = 0", "[kernels]") {
  const std::vector<double> a = {1, 2, 3, 4, 5, 6, 1, 0, 0, 0, 1, 0}, b = {7, 8, 9, 10, 11, 12, 1, 2, 3, 4, 5, 6};
  std::vector<double> c(8, -7);
  matmul<double>(2, 2, 3, 2, a.data(), b.data(), c.data());
  CHECK(c == std::vector<double>{58, 64, 139, 154, 1, 2, 3, 4});
  std::vector<double> z(6, -7);
  matmul<double>(1, 2, 0, 3, a.data(), b.data(), z.data());
  CHECK(z == std::vector<double>(6, 0.0));
}

TEMPLATE_TEST_CASE("index_linalg: random matmul at odd sizes matches a naive float64 product", "[kernels]", float,
                   double) {
  struct Case {
    int64_t batch, m, k, n;
  };
  unsigned seed = 220;
  for (const Case& c : std::vector<Case>{{1, 1, 1, 1}, {1, 1, 17, 1}, {3, 5, 7, 9}, {2, 33, 65, 17}, {4, 1, 174, 29}}) {
    INFO("batch " << c.batch << " m " << c.m << " k " << c.k << " n " << c.n);
    const auto a = random_vec<TestType>(static_cast<size_t>(c.batch * c.m * c.k), seed++);
    const auto b = random_vec<TestType>(static_cast<size_t>(c.batch * c.k * c.n), seed++);
    std::vector<TestType> got(static_cast<size_t>(c.batch * c.m * c.n), TestType(-7));
    matmul<TestType>(c.batch, c.m, c.k, c.n, a.data(), b.data(), got.data());
    const auto ref = naive_matmul(c.batch, c.m, c.k, c.n, a, b);
    const double eps = std::numeric_limits<TestType>::epsilon();
    bool all = true;
    for (size_t i = 0; i < got.size(); ++i)
      all = all && std::abs(got[i] - ref.c[i]) <= 2.0 * static_cast<double>(c.k) * eps * ref.scale[i];
    CHECK(all);
  }
}

TEST_CASE("index_linalg: gathers, scatter-adds, cross3 and matmul give identical bits for 1, 2 and 3 threads",
          "[kernels]") {
  const int64_t outer = 5, n = 29, inner = 174, n_idx = 61;
  std::vector<int64_t> idx(n_idx);
  for (int64_t j = 0; j < n_idx; ++j) idx[j] = (j * 7) % n;
  const auto x = random_vec<float>(static_cast<size_t>(outer * n * inner), 230);
  const auto g = random_vec<float>(static_cast<size_t>(outer * n_idx * inner), 231);
  const auto a = random_vec<float>(static_cast<size_t>(3 * 40 * 50), 232), b = random_vec<float>(3 * 50 * 30, 233);
  auto run = [&] {
    std::vector<float> sel(g.size()), add(x.size()), cr(static_cast<size_t>(outer * 3 * 58)), mm(3 * 40 * 30);
    index_select<float>(outer, n, inner, idx.data(), n_idx, x.data(), sel.data());
    index_add<float>(outer, n, inner, idx.data(), n_idx, g.data(), add.data());
    cross3<float>(outer, 58, x.data(), g.data(), cr.data());
    matmul<float>(3, 40, 50, 30, a.data(), b.data(), mm.data());
    return std::vector<std::vector<float>>{sel, add, cr, mm};
  };
  check_same_bits_for_1_2_3_threads(run);
}
