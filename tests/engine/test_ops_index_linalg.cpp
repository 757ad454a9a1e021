// Gradchecks of batched matmul (with batch broadcasting), cross product and normalize.
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

namespace {
Tensor R(const Shape& s, uint32_t seed) { return random_tensor(s, seed); }
}  // namespace

TEST_CASE("matmul: values, batch broadcasting, gradients", "[gradcheck][gradgrad]") {
  Tensor a = from_vector({1, 2, 3, 4}, {2, 2}, DType::F64), b = from_vector({5, 6, 7, 8}, {2, 2}, DType::F64);
  CHECK_THAT(ops::matmul(a, b).to_vector(), AllClose({19, 22, 43, 50}));
  CHECK_THROWS_WITH(ops::matmul(a, zeros({3, 2}, DType::F64)), Catch::Contains("[matmul]"));
  check_gradients([](auto& x) { return ops::matmul(x[0], x[1]); }, {R({3, 2, 4}, 1), R({4, 5}, 2)});
  check_gradients([](auto& x) { return ops::matmul(x[0], x[1]); }, {R({2, 1, 3, 3}, 3), R({4, 3, 2}, 4)});
  check_second_order([](auto& x) { return ops::matmul(x[0], x[1]); }, {R({2, 3}, 5), R({3, 2}, 6)});
}

TEST_CASE("cross", "[gradcheck][gradgrad]") {
  Tensor x = from_vector({1, 0, 0}, {3}, DType::F64), y = from_vector({0, 1, 0}, {3}, DType::F64);
  CHECK_THAT(ops::cross(x, y, 0).to_vector(), AllClose({0, 0, 1}));
  check_gradients([](auto& v) { return ops::cross(v[0], v[1], 1); }, {R({2, 3, 4}, 1), R({2, 3, 4}, 2)});
  check_second_order([](auto& v) { return ops::cross(v[0], v[1], -1); }, {R({2, 3}, 3), R({2, 3}, 4)});
}

TEST_CASE("normalize", "[gradcheck][gradgrad]") {
  Tensor x = from_vector({3, 4}, {2}, DType::F64);
  CHECK_THAT(ops::normalize(x, 0).to_vector(), AllClose({0.6, 0.8}));
  check_gradients([](auto& v) { return ops::normalize(v[0], -1); }, {R({4, 3}, 1)});
  check_second_order([](auto& v) { return ops::normalize(v[0], 0); }, {R({3, 2}, 2)});
}
