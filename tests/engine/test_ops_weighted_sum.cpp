// The weighted row sums (engine/ops_reduce.cpp weighted_row_sums, weighted_sum): known values, finite-difference
// gradients in float64 for both operands, first and second order, and the refusal of mismatched sizes.
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

TEST_CASE("weighted_row_sums: known values and checks", "[ops]") {
  Tensor x = from_vector({1, 2, 3, 4, 5, 6}, {6}, DType::F64), w = from_vector({1, 0, -1, 2, 2, 0.5}, {6}, DType::F64);
  CHECK_THAT(ops::weighted_row_sums(x, w, 2).to_vector(), AllClose({-2, 21}));
  CHECK_THAT(ops::weighted_row_sums(x, w, 3).to_vector(), AllClose({1, 5, 13}));
  CHECK(ops::weighted_sum(x, w).dim() == 0);
  CHECK(ops::weighted_sum(x, w).item() == 19.0);
  CHECK_THROWS_WITH(ops::weighted_row_sums(x, w, 4), Catch::Contains("[weighted_row_sums]"));
  CHECK_THROWS_WITH(ops::weighted_row_sums(x, from_vector({1, 2}, {2}, DType::F64), 1),
                    Catch::Contains("[weighted_row_sums]"));
}

TEST_CASE("weighted_row_sums: gradients match finite differences, first and second order", "[gradcheck][gradgrad]") {
  const std::vector<Tensor> in = {random_tensor({3, 8}, 1), random_tensor({24}, 2)};
  for (const int64_t rows : {int64_t(1), int64_t(2), int64_t(6)}) {
    INFO("rows " << rows);
    check_gradients([rows](const std::vector<Tensor>& v) { return ops::weighted_row_sums(v[0], v[1], rows); }, in);
    check_second_order([rows](const std::vector<Tensor>& v) { return ops::weighted_row_sums(v[0], v[1], rows); }, in);
  }
  check_gradients([](const std::vector<Tensor>& v) { return ops::weighted_sum(v[0], v[1]); }, in);
}
