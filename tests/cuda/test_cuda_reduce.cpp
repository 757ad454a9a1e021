// Parity of the CUDA row reductions and scans (kernels/cuda/reduce.cu) with their CPU references
// (kernels/cpu/reduce.cpp): rows x n reductions with n = 1 up to long rows split over many chunks, max
// ties (the first maximum wins) and NaNs (the first NaN wins), cumsum both ways. Inputs are random and
// non-zero, GPU outputs start poisoned (NaN). Tolerances (relative error, SB_REQUIRE_PARITY): 1e-5
// (float32) and 1e-12 (float64) for sums and scans; exact (0) for max (single IEEE comparisons).
// Repeated calls must give identical bits. Tag [cuda]: skipped without a GPU, a failure under SKELBLEND_REQUIRE_GPU=1.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include "kernels/reduce.h"

#include "support/cuda.h"
#include "support/kernel_test.h"

namespace kern = sb::kern;
using sb::test::DeviceBuffer;
using sb::test::random_vec;
using sb::test::same_bits;

namespace {

template <class T>
double sum_tol() {
  return sb::test::parity_tol<T>();
}

struct RowsCase {
  int64_t rows, n;
};
// n = 1; short rows (one thread per row); exactly one chunk; just over one chunk (one block per row);
// long rows; and 293 chunks, more than one group of 256 chunk partials.
const std::vector<RowsCase> kRowsCases = {{7, 1}, {1000, 3}, {5, 1024}, {4, 1025}, {3, 5000}, {2, 300000}};

}  // namespace

TEMPLATE_TEST_CASE("cuda sum_rows and norm_rows match the CPU kernels", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  for (const RowsCase& c : kRowsCases) {
    INFO("rows " << c.rows << ", n " << c.n);
    const std::vector<T> x = random_vec<T>(c.rows * c.n, 101 + c.n);
    DeviceBuffer<T> dx(x), dy(c.rows);
    std::vector<T> cpu(c.rows);

    kern::sum_rows<T>(c.rows, c.n, x.data(), cpu.data());
    dy.poison();
    kern::gpu::sum_rows<T>(c.rows, c.n, dx.get(), dy.get());
    const std::vector<T> sum1 = dy.download();
    SB_REQUIRE_PARITY(sum1, cpu, sum_tol<T>());
    dy.poison();
    kern::gpu::sum_rows<T>(c.rows, c.n, dx.get(), dy.get());
    CHECK(same_bits(dy.download(), sum1));

    kern::norm_rows<T>(c.rows, c.n, x.data(), cpu.data());
    dy.poison();
    kern::gpu::norm_rows<T>(c.rows, c.n, dx.get(), dy.get());
    const std::vector<T> norm1 = dy.download();
    SB_REQUIRE_PARITY(norm1, cpu, sum_tol<T>());
    dy.poison();
    kern::gpu::norm_rows<T>(c.rows, c.n, dx.get(), dy.get());
    CHECK(same_bits(dy.download(), norm1));
  }
}

TEMPLATE_TEST_CASE("cuda max_rows: values and first-maximum argmax match the CPU kernel", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  for (const RowsCase& c : kRowsCases) {
    INFO("rows " << c.rows << ", n " << c.n);
    std::vector<T> x = random_vec<T>(c.rows * c.n, 201 + c.n);
    // Ties at the maximum (above the random range): row r holds 2 at three positions, the first of
    // them must win. Positions differ per row and fall in one thread's share and across threads.
    for (int64_t r = 0; r < c.rows && c.n >= 3; ++r) {
      const int64_t first = (r * 7) % (c.n / 3 + 1);
      for (int64_t p : {first, first + 256 < c.n ? first + 256 : c.n - 1, c.n - 1}) x[r * c.n + p] = T(2);
    }
    std::vector<T> cpu(c.rows);
    std::vector<int64_t> cpu_arg(c.rows);
    kern::max_rows<T>(c.rows, c.n, x.data(), cpu.data(), cpu_arg.data());
    DeviceBuffer<T> dx(x), dy(c.rows);
    DeviceBuffer<int64_t> darg(c.rows);
    dy.poison();
    darg.poison();
    kern::gpu::max_rows<T>(c.rows, c.n, dx.get(), dy.get(), darg.get());
    const std::vector<T> gpu = dy.download();
    const std::vector<int64_t> gpu_arg = darg.download();
    SB_REQUIRE_PARITY(gpu, cpu, 0.0);
    CHECK(gpu_arg == cpu_arg);
    if (c.n >= 3) CHECK(gpu_arg[0] == 0);  // row 0's first tie is at position 0
    // Without an argmax output, and again for the same bits.
    dy.poison();
    kern::gpu::max_rows<T>(c.rows, c.n, dx.get(), dy.get(), nullptr);
    CHECK(same_bits(dy.download(), gpu));
  }
}

TEMPLATE_TEST_CASE("cuda max_rows: the first NaN of a row wins as on the CPU", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  const T nan = std::numeric_limits<T>::quiet_NaN();
  for (int64_t n : {int64_t(10), int64_t(5000)}) {  // one thread per row, one block per row
    INFO("n " << n);
    const int64_t rows = 3;
    std::vector<T> x = random_vec<T>(rows * n, 301);
    x[0 * n + 3] = nan;  // row 0: NaNs at 3 and n - 1 (3 wins), a larger number at 5
    x[0 * n + n - 1] = nan;
    x[0 * n + 5] = T(5);
    x[1 * n + n - 1] = nan;  // row 1: only the last element
    std::vector<T> cpu(rows);
    std::vector<int64_t> cpu_arg(rows);
    kern::max_rows<T>(rows, n, x.data(), cpu.data(), cpu_arg.data());
    REQUIRE(cpu_arg[0] == 3);
    REQUIRE(cpu_arg[1] == n - 1);
    DeviceBuffer<T> dx(x), dy(rows);
    DeviceBuffer<int64_t> darg(rows);
    dy.poison();
    darg.poison();
    kern::gpu::max_rows<T>(rows, n, dx.get(), dy.get(), darg.get());
    const std::vector<T> gpu = dy.download();
    CHECK(darg.download() == cpu_arg);
    CHECK(std::isnan(gpu[0]));
    CHECK(std::isnan(gpu[1]));
    CHECK(gpu[2] == cpu[2]);
  }
}

TEMPLATE_TEST_CASE("cuda cumsum: forward and reverse scans match the CPU kernel", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  struct Case {
    int64_t outer, n, inner;
  };
  for (const Case& c : {Case{3, 257, 5}, Case{1, 10007, 1}, Case{4, 1, 3}, Case{1, 2, 10007}}) {
    for (bool reverse : {false, true}) {
      INFO("outer " << c.outer << ", n " << c.n << ", inner " << c.inner << ", reverse " << reverse);
      const int64_t total = c.outer * c.n * c.inner;
      const std::vector<T> x = random_vec<T>(total, 401 + c.n);
      std::vector<T> cpu(total);
      kern::cumsum<T>(c.outer, c.n, c.inner, reverse, x.data(), cpu.data());
      DeviceBuffer<T> dx(x), dy(total);
      dy.poison();
      kern::gpu::cumsum<T>(c.outer, c.n, c.inner, reverse, dx.get(), dy.get());
      const std::vector<T> gpu = dy.download();
      SB_REQUIRE_PARITY(gpu, cpu, sum_tol<T>());
      dy.poison();
      kern::gpu::cumsum<T>(c.outer, c.n, c.inner, reverse, dx.get(), dy.get());
      CHECK(same_bits(dy.download(), gpu));
    }
  }
}
