// Parity of the CUDA gathers, scatter-adds, cross product and batched GEMM (kernels/cuda/index_linalg.cu)
// with their CPU references (kernels/cpu/index_linalg.cpp): index_add with repeated indices, matmul with
// sizes off the tile. Inputs are random and non-zero, GPU outputs start poisoned (NaN). Tolerances
// (relative error, SB_REQUIRE_PARITY): 1e-5 (float32) and 1e-12 (float64) for sums and GEMM; exact (0)
// for gathers and the cross product (single IEEE operations). Repeated calls must give identical bits.
// Tag [cuda]: skipped without a GPU, a failure under SKELBLEND_REQUIRE_GPU=1.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#include "kernels/index_linalg.h"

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

// n_idx indices into [0, n) with repeats, unsorted, each below n.
std::vector<int64_t> random_indices(int64_t n_idx, int64_t n, unsigned seed) {
  const std::vector<double> u = random_vec<double>(n_idx, seed, 0.0, 1.0);
  std::vector<int64_t> idx(n_idx);
  for (int64_t j = 0; j < n_idx; ++j) idx[j] = std::min<int64_t>(n - 1, static_cast<int64_t>(u[j] * n));
  return idx;
}

struct IndexCase {
  int64_t outer, n, inner, n_idx;
};

}  // namespace

TEMPLATE_TEST_CASE("cuda index_select: gathers match the CPU kernel", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  for (const IndexCase& c : {IndexCase{3, 11, 7, 15}, IndexCase{1, 257, 1, 10007}, IndexCase{5, 1, 3, 4}}) {
    INFO("outer " << c.outer << ", n_in " << c.n << ", inner " << c.inner << ", n_idx " << c.n_idx);
    std::vector<int64_t> idx = random_indices(c.n_idx, c.n, 501);
    idx[0] = c.n - 1;
    idx[c.n_idx - 1] = 0;
    const std::vector<T> x = random_vec<T>(c.outer * c.n * c.inner, 502);
    const int64_t total = c.outer * c.n_idx * c.inner;
    std::vector<T> cpu(total);
    kern::index_select<T>(c.outer, c.n, c.inner, idx.data(), c.n_idx, x.data(), cpu.data());
    DeviceBuffer<int64_t> didx(idx);
    DeviceBuffer<T> dx(x), dy(total);
    dy.poison();
    kern::gpu::index_select<T>(c.outer, c.n, c.inner, didx.get(), c.n_idx, dx.get(), dy.get());
    const std::vector<T> gpu = dy.download();
    SB_REQUIRE_PARITY(gpu, cpu, 0.0);
    CHECK(same_bits(gpu, cpu));
  }
}

TEMPLATE_TEST_CASE("cuda index_add: repeated indices sum like the CPU kernel", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  // Many sources per output (40 into 11), outputs no index reaches (zeros), one output receiving
  // everything, and a ragged long axis.
  for (const IndexCase& c :
       {IndexCase{3, 11, 7, 40}, IndexCase{2, 20, 1, 3}, IndexCase{1, 1, 5, 300}, IndexCase{1, 257, 3, 10007}}) {
    INFO("outer " << c.outer << ", n_out " << c.n << ", inner " << c.inner << ", n_idx " << c.n_idx);
    const std::vector<int64_t> idx = random_indices(c.n_idx, c.n, 601);
    const std::vector<T> x = random_vec<T>(c.outer * c.n_idx * c.inner, 602);
    const int64_t total = c.outer * c.n * c.inner;
    std::vector<T> cpu(total);
    kern::index_add<T>(c.outer, c.n, c.inner, idx.data(), c.n_idx, x.data(), cpu.data());
    DeviceBuffer<int64_t> didx(idx);
    DeviceBuffer<T> dx(x), dy(total);
    dy.poison();
    kern::gpu::index_add<T>(c.outer, c.n, c.inner, didx.get(), c.n_idx, dx.get(), dy.get());
    const std::vector<T> gpu = dy.download();
    SB_REQUIRE_PARITY(gpu, cpu, sum_tol<T>());
    dy.poison();
    kern::gpu::index_add<T>(c.outer, c.n, c.inner, didx.get(), c.n_idx, dx.get(), dy.get());
    CHECK(same_bits(dy.download(), gpu));
  }
}

TEMPLATE_TEST_CASE("cuda cross3: cross products along the middle axis match the CPU kernel", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  const std::vector<std::pair<int64_t, int64_t>> shapes = {{1, 1}, {5, 257}, {10007, 1}};  // (outer, inner)
  for (const auto& [outer, inner] : shapes) {
    INFO("outer " << outer << ", inner " << inner);
    const int64_t total = outer * 3 * inner;
    const std::vector<T> a = random_vec<T>(total, 701), b = random_vec<T>(total, 702);
    std::vector<T> cpu(total);
    kern::cross3<T>(outer, inner, a.data(), b.data(), cpu.data());
    DeviceBuffer<T> da(a), db(b), dc(total);
    dc.poison();
    kern::gpu::cross3<T>(outer, inner, da.get(), db.get(), dc.get());
    SB_REQUIRE_PARITY(dc.download(), cpu, 0.0);
  }
}

TEMPLATE_TEST_CASE("cuda matmul: batched GEMM off the tile sizes matches the CPU kernel", "[cuda]", float, double) {
  SB_REQUIRE_CUDA();
  using T = TestType;
  struct Case {
    int64_t batch, m, k, n;
  };
  for (const Case& c :
       {Case{1, 1, 1, 1}, Case{3, 17, 33, 9}, Case{1, 33, 70, 50}, Case{2, 40, 300, 20}, Case{2, 3, 0, 4}}) {
    INFO("batch " << c.batch << ", m " << c.m << ", k " << c.k << ", n " << c.n);
    const std::vector<T> a = random_vec<T>(c.batch * c.m * c.k, 801), b = random_vec<T>(c.batch * c.k * c.n, 802);
    const int64_t total = c.batch * c.m * c.n;
    std::vector<T> cpu(total);
    kern::matmul<T>(c.batch, c.m, c.k, c.n, a.data(), b.data(), cpu.data());
    DeviceBuffer<T> da(a), db(b), dc(total);
    dc.poison();
    kern::gpu::matmul<T>(c.batch, c.m, c.k, c.n, da.get(), db.get(), dc.get());
    const std::vector<T> gpu = dc.download();
    SB_REQUIRE_PARITY(gpu, cpu, sum_tol<T>());
    dc.poison();
    kern::gpu::matmul<T>(c.batch, c.m, c.k, c.n, da.get(), db.get(), dc.get());
    CHECK(same_bits(dc.download(), gpu));
  }
}
