// The per-segment mix x a_k + y (1 - a_k) (engine/ops_segment_mix.cpp): known values, finite-difference
// gradients in float64 for x, y and alpha (per segment and shared), and second order through its backward
// (written in ops, so the gradient penalty could differentiate through it).
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

TEST_CASE("segment_mix: known values, alpha per segment and shared", "[ops]") {
  Segs s = make_segments({3, 2});  // C = 2: segment 0 holds 6 values, segment 1 holds 4
  Tensor x = from_vector({1, 2, 3, 4, 5, 6, 10, 20, 30, 40}, {10}, DType::F64);
  Tensor y = from_vector({0, 0, 0, 0, 0, 0, 1, 1, 1, 1}, {10}, DType::F64);
  CHECK_THAT(ops::segment_mix(x, y, from_vector({0.5, 0.25}, {2}, DType::F64), s).to_vector(),
             AllClose({0.5, 1, 1.5, 2, 2.5, 3, 3.25, 5.75, 8.25, 10.75}));
  CHECK_THAT(ops::segment_mix(x, y, from_vector({1.0}, {1}, DType::F64), s).to_vector(),
             AllClose({1, 2, 3, 4, 5, 6, 10, 20, 30, 40}));
  CHECK_THROWS_WITH(ops::segment_mix(x, y, from_vector({0.1, 0.2, 0.3}, {3}, DType::F64), s),
                    Catch::Contains("[segment_mix]"));
  CHECK_THROWS_WITH(ops::segment_mix(x, from_vector({1, 2}, {2}, DType::F64), from_vector({0.5}, {1}, DType::F64), s),
                    Catch::Contains("[segment_mix]"));
}

TEST_CASE("segment_mix: gradients match finite differences, first and second order", "[gradcheck][gradgrad]") {
  Segs s = make_segments({4, 1, 3});
  const int64_t n = 3 * s->total;  // C = 3
  for (const int64_t na : {int64_t(3), int64_t(1)}) {
    INFO("alphas " << na);
    const std::vector<Tensor> in = {random_tensor({n}, 1), random_tensor({n}, 2), random_tensor({na}, 3, 0.1, 0.9)};
    check_gradients([s](const std::vector<Tensor>& v) { return ops::segment_mix(v[0], v[1], v[2], s); }, in);
    check_second_order([s](const std::vector<Tensor>& v) { return ops::segment_mix(v[0], v[1], v[2], s); }, in);
    // The composite oracle's gradients are the same function.
    check_gradients([s](const std::vector<Tensor>& v) { return ops::segment_mix_composite(v[0], v[1], v[2], s); }, in);
  }
}
