// Tensor basics: views share storage and keep strides, factories, host access, dtype/device errors,
// the CUDA device tag in a CPU-only build.
#include "engine/allocator.h"
#include "kernels/cuda_backend.h"
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

TEST_CASE("tensor: views share storage and carry strides", "[tensor]") {
  Tensor a = from_vector({0, 1, 2, 3, 4, 5}, {2, 3}, DType::F64);
  Tensor t = ops::transpose(a, 0, 1);
  CHECK(t.shape() == Shape{3, 2});
  CHECK(t.strides() == Shape{1, 3});
  CHECK_FALSE(t.is_contiguous());
  CHECK(t.impl().storage == a.impl().storage);
  CHECK_THAT(t.contiguous().to_vector(), AllClose({0, 3, 1, 4, 2, 5}));
  Tensor e = ops::expand(from_vector({7}, {1}, DType::F64), {4});
  CHECK(e.strides() == Shape{0});
  CHECK_THAT(e.to_vector(), AllClose({7, 7, 7, 7}));
  Tensor s = ops::slice(a, 1, 1, 3);
  CHECK(s.offset() == 1);
  CHECK_THAT(s.to_vector(), AllClose({1, 2, 4, 5}));
}

TEST_CASE("tensor: factories, dtypes and host access", "[tensor]") {
  CHECK(zeros({2, 2}).dtype() == DType::F32);
  CHECK(ones({3}, DType::F64).to_vector() == std::vector<double>{1, 1, 1});
  CHECK(full({}, 2.5, DType::F64).item() == 2.5);
  CHECK(from_indices({3, 1}).to_std<int64_t>() == std::vector<int64_t>{3, 1});
  CHECK_THROWS_WITH(zeros({2}).data<double>(), Catch::Contains("[tensor] expected float64, got float32[2]"));
  CHECK_THROWS_WITH(zeros({2, 2}).item(), Catch::Contains("[item]"));
  CHECK_THROWS_WITH(Tensor().shape(), Catch::Contains("undefined tensor"));
  Tensor c = zeros({2}, DType::F64).to(DType::F32);
  CHECK(c.dtype() == DType::F32);
}

TEST_CASE("tensor: the CUDA tag without a CUDA build throws 'has no CUDA build'", "[tensor]") {
  if (cuda::available()) {
    Tensor x = from_vector({1, 2}, {2}, DType::F64);
    CHECK_THAT(x.to(Device::CUDA).to(Device::CPU).to_vector(), AllClose({1, 2}));
    return;
  }
#ifdef SKELBLEND_HAS_CUDA
  // A CUDA build on a machine without a GPU (CI): the runtime's error, named, not a crash.
  CHECK_THROWS_WITH(zeros({2}).to(Device::CUDA), Catch::Contains("[cuda]"));
#else
  CHECK_THROWS_WITH(zeros({2}).to(Device::CUDA), Catch::Contains("no CUDA build"));
#endif
}

TEST_CASE("allocator: freed blocks are reused", "[allocator]") {
  { Tensor warm = empty({1000}); }
  const auto before = allocator_stats(Device::CPU);
  { Tensor again = empty({1000}); }
  const auto after = allocator_stats(Device::CPU);
  CHECK(after.system_allocs == before.system_allocs);
  CHECK(after.pool_hits == before.pool_hits + 1);
}
