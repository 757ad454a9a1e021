// The CPU-only stand-ins of the CUDA twins (kernels/cuda/no_cuda.cpp, generated from each family's list in
// kernels/kernel_list.h): in a build without nvcc every family's gpu:: kernel throws "[op] has no CUDA
// build" naming its op, before touching any pointer (they are null here). In a CUDA build the twins are
// real kernels and this test has nothing to check (tests/cuda/ covers them).
#include <catch2/catch.hpp>

#include <cstdint>

#include "kernels/adam.h"
#include "kernels/cuda_backend.h"
#include "kernels/elementwise.h"
#include "kernels/gradient_penalty.h"
#include "kernels/index_linalg.h"
#include "kernels/modulate.h"
#include "kernels/pad.h"
#include "kernels/random.h"
#include "kernels/reduce.h"
#include "kernels/resample.h"
#include "kernels/segment_reduce.h"
#include "kernels/skeleton_conv.h"

using namespace sb::kern;

TEST_CASE("no_cuda: every kernel family's CUDA twin throws 'has no CUDA build', naming its op, in a CPU-only build",
          "[kernels]") {
  if (sb::cuda::compiled()) {
    SUCCEED("CUDA build: the twins are real kernels (tests/cuda)");
    return;
  }
  const Segments s{};
  const SkelConvGeom g{};
  const ModulateDesc d{};
  float* f = nullptr;
  int64_t* i = nullptr;
  const auto no_build = [](const char* op) { return Catch::Equals(std::string("[") + op + "] has no CUDA build"); };
  CHECK_THROWS_WITH(gpu::adam_update<float>(1, f, f, f, f, i, AdamHyper{}), no_build("adam_update"));
  CHECK_THROWS_WITH(gpu::increment_step(i), no_build("increment_step"));
  CHECK_THROWS_WITH(gpu::unary<double>(UnaryOp::Exp, 1, nullptr, nullptr, 0.0), no_build("unary"));
  CHECK_THROWS_WITH(gpu::copy_strided<int64_t>(1, i, i, i, i), no_build("copy_strided"));
  CHECK_THROWS_WITH(gpu::convert<float>(1, f, static_cast<double*>(nullptr)), no_build("convert"));
  CHECK_THROWS_WITH(gpu::count_nonfinite<float>(1, f), no_build("count_nonfinite"));
  CHECK_THROWS_WITH(gpu::fill<int64_t>(1, i, 0.0), no_build("fill"));
  CHECK_THROWS_WITH(gpu::gradient_penalty_seed<float>(1, s, f, f, f, f), no_build("skeleton_conv"));
  CHECK_THROWS_WITH(gpu::matmul<double>(1, 1, 1, 1, nullptr, nullptr, nullptr), no_build("matmul"));
  CHECK_THROWS_WITH(gpu::modulate_backward<float>(d, s, f, f, f, f, f, f, f, f), no_build("modulate_backward"));
  CHECK_THROWS_WITH(gpu::reflect_pad_adjoint<float>(1, s, 1, f, f), no_build("reflect_pad_adjoint"));
  CHECK_THROWS_WITH(gpu::random_normal<double>(nullptr, 1, 0, 0, i), no_build("random_normal"));
  CHECK_THROWS_WITH(gpu::add_to_counter(i, 1), no_build("add_to_counter"));
  CHECK_THROWS_WITH(gpu::max_rows<float>(1, 1, f, f, i), no_build("max_rows"));
  CHECK_THROWS_WITH(gpu::resample_linear_forward<float>(1, s, s, f, f), no_build("resample_linear"));
  CHECK_THROWS_WITH(gpu::segment_channel_broadcast<double>(1, s, true, nullptr, nullptr),
                    no_build("segment_channel_broadcast"));
  CHECK_THROWS_WITH(gpu::skeleton_conv_double_backward<float>(g, s, f, f, f, f, 0.2f, f, f), no_build("skeleton_conv"));
}
