// Kernel-level tests of the row reductions and scans (kernels/reduce.h), called directly on raw arrays:
// hand-built sums, norms, maxima (first maximum on ties, NaN wins) and forward / reverse cumulative sums;
// random rows against naive float64 loops at lengths around the kernels' 1024-element chunk and the
// few-long-rows path (n >= 4096); size 0 and 1; and the determinism rule of kernels/parallel.h: 1, 2
// and 3 threads give identical bits, including when the thread count switches a row between the
// per-row and the per-chunk parallel split.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "kernels/reduce.h"

#include "support/kernel_test.h"

using namespace sb::kern;
using namespace sb::test;

namespace {

template <class T>
std::vector<T> rows_of(void (*k)(int64_t, int64_t, const T*, T*, T*), int64_t rows, int64_t n,
                       const std::vector<T>& x) {
  std::vector<T> y(static_cast<size_t>(rows), T(-7)), work(static_cast<size_t>(row_sum_work(rows, n)), T(-7));
  k(rows, n, x.data(), y.data(), work.empty() ? nullptr : work.data());
  return y;
}

// |sum| bound of the rounding of an n-term float sum: n eps sum|x_i|.
template <class T>
double sum_tol(int64_t n) {
  return static_cast<double>(n) * std::numeric_limits<T>::epsilon();
}

}  // namespace

TEST_CASE("reduce: sums, norms and maxima of hand-built rows", "[kernels]") {
  const std::vector<double> x = {1, 2, 3, 4, -3, 4, 0, 0, 2, 7, 7, -1};  // 3 rows of 4
  CHECK(rows_of<double>(sum_rows<double>, 3, 4, x) == std::vector<double>{10, 1, 15});
  CHECK(rows_of<double>(norm_rows<double>, 3, 4, x) == std::vector<double>{std::sqrt(30.0), 5, std::sqrt(103.0)});
  std::vector<double> y(3);
  std::vector<int64_t> arg(3, -1);
  max_rows<double>(3, 4, x.data(), y.data(), arg.data());
  CHECK(y == std::vector<double>{4, 4, 7});
  CHECK(arg == std::vector<int64_t>{3, 1, 1});          // ties: the first maximum
  max_rows<double>(3, 4, x.data(), y.data(), nullptr);  // argmax may be null
  CHECK(y == std::vector<double>{4, 4, 7});
}

TEMPLATE_TEST_CASE("reduce: max_rows takes the first NaN, and a single element", "[kernels]", float, double) {
  const TestType nan = std::numeric_limits<TestType>::quiet_NaN();
  const std::vector<TestType> x = {1, nan, 5, nan, -2};
  TestType y = 0;
  int64_t arg = -1;
  max_rows<TestType>(1, 5, x.data(), &y, &arg);
  CHECK(std::isnan(y));
  CHECK(arg == 1);
  max_rows<TestType>(1, 1, x.data() + 4, &y, &arg);
  CHECK(y == TestType(-2));
  CHECK(arg == 0);
}

TEMPLATE_TEST_CASE("reduce: empty rows sum to 0 and no rows write nothing", "[kernels]", float, double) {
  const std::vector<TestType> none;
  std::vector<TestType> y = {TestType(-7), TestType(-7)};
  sum_rows<TestType>(2, 0, none.data(), y.data(), nullptr);
  CHECK(y == std::vector<TestType>{0, 0});
  norm_rows<TestType>(2, 0, none.data(), y.data(), nullptr);
  CHECK(y == std::vector<TestType>{0, 0});
  y = {TestType(-7)};
  sum_rows<TestType>(0, 5, none.data(), y.data(), nullptr);
  CHECK(y[0] == TestType(-7));
}

TEMPLATE_TEST_CASE("reduce: random rows match naive float64 sums, norms and maxima", "[kernels]", float, double) {
  unsigned seed = 120;
  for (int64_t n : {1, 3, 1023, 1024, 1025, 4095, 4096, 5001}) {
    for (int64_t rows : {1, 2, 5}) {
      INFO("rows " << rows << " n " << n);
      const auto x = random_vec<TestType>(static_cast<size_t>(rows * n), seed++);
      const auto s = rows_of<TestType>(sum_rows<TestType>, rows, n, x);
      const auto nr = rows_of<TestType>(norm_rows<TestType>, rows, n, x);
      std::vector<TestType> mx(static_cast<size_t>(rows));
      std::vector<int64_t> arg(static_cast<size_t>(rows));
      max_rows<TestType>(rows, n, x.data(), mx.data(), arg.data());
      for (int64_t r = 0; r < rows; ++r) {
        double sum = 0, abs_sum = 0, sq = 0;
        int64_t best = 0;
        for (int64_t i = 0; i < n; ++i) {
          const double v = x[r * n + i];
          sum += v, abs_sum += std::abs(v), sq += v * v;
          if (x[r * n + i] > x[r * n + best]) best = i;
        }
        CHECK(std::abs(s[r] - sum) <= sum_tol<TestType>(n) * abs_sum);
        CHECK(std::abs(nr[r] - std::sqrt(sq)) <= sum_tol<TestType>(n) * std::sqrt(sq));
        CHECK(arg[r] == best);
        CHECK(mx[r] == x[r * n + best]);
      }
    }
  }
}

TEST_CASE("reduce: cumsum forward and reverse along the middle axis of a hand-built layout", "[kernels]") {
  // (outer 2, n 3, inner 2)
  const std::vector<double> x = {1, 10, 2, 20, 3, 30, 4, 40, 5, 50, 6, 60};
  std::vector<double> y(12, -7);
  cumsum<double>(2, 3, 2, false, x.data(), y.data());
  CHECK(y == std::vector<double>{1, 10, 3, 30, 6, 60, 4, 40, 9, 90, 15, 150});
  cumsum<double>(2, 3, 2, true, x.data(), y.data());
  CHECK(y == std::vector<double>{6, 60, 5, 50, 3, 30, 15, 150, 11, 110, 6, 60});
  std::vector<double> one = {-7};
  cumsum<double>(1, 1, 1, true, x.data(), one.data());
  CHECK(one[0] == 1);
}

TEMPLATE_TEST_CASE("reduce: cumsum of random data matches a naive running sum bit for bit", "[kernels]", float,
                   double) {
  for (bool reverse : {false, true}) {
    const int64_t outer = 3, n = 257, inner = 5;
    const auto x = random_vec<TestType>(static_cast<size_t>(outer * n * inner), reverse ? 131 : 130);
    std::vector<TestType> y(x.size(), TestType(-7)), want(x.size());
    cumsum<TestType>(outer, n, inner, reverse, x.data(), y.data());
    for (int64_t o = 0; o < outer; ++o)
      for (int64_t in = 0; in < inner; ++in) {
        TestType acc = 0;  // the same additions in the same order
        for (int64_t s = 0; s < n; ++s) {
          const int64_t i = reverse ? n - 1 - s : s, at = (o * n + i) * inner + in;
          acc += x[at];
          want[at] = acc;
        }
      }
    CHECK(same_bits(y, want));
  }
}

TEST_CASE("reduce: sums, norms, maxima and scans give identical bits for 1, 2 and 3 threads", "[kernels]") {
  // rows = 2 < 3 threads with n >= 4096 takes the per-chunk split at 3 threads and the per-row split at
  // 1 and 2: the chunk order fixes the bits either way.
  for (int64_t rows : {1, 2, 7}) {
    const int64_t n = 9000;
    INFO("rows " << rows);
    const auto x = random_vec<float>(static_cast<size_t>(rows * n), 140 + static_cast<unsigned>(rows));
    auto run = [&] {
      std::vector<float> s = rows_of<float>(sum_rows<float>, rows, n, x),
                         nr = rows_of<float>(norm_rows<float>, rows, n, x);
      std::vector<float> mx(static_cast<size_t>(rows)), cs(x.size());
      std::vector<int64_t> arg(static_cast<size_t>(rows));
      max_rows<float>(rows, n, x.data(), mx.data(), arg.data());
      cumsum<float>(rows, 9, n / 9, true, x.data(), cs.data());
      for (auto a : arg) mx.push_back(static_cast<float>(a));
      return std::vector<std::vector<float>>{s, nr, mx, cs};
    };
    check_same_bits_for_1_2_3_threads(run);
  }
}

TEST_CASE("reduce: few long rows split over the chunks need their workspace", "[kernels]") {
  // Two threads and one row of 5000: the per-chunk split, whose partials go to the workspace.
  const std::vector<float> x(5000, 1.0f);
  float y = -7;
  with_threads(2, [&] {
    CHECK_THROWS_WITH(sum_rows<float>(1, 5000, x.data(), &y, nullptr),
                      Catch::StartsWith("[sum_rows] 1 rows of 5000: expected a workspace of 5 partials"));
    std::vector<float> work(static_cast<size_t>(row_sum_work(1, 5000)));
    sum_rows<float>(1, 5000, x.data(), &y, work.data());
  });
  CHECK(y == 5000.0f);
}
