// Gradchecks (float64, central differences) and forward values of the elementwise ops, including
// broadcasting and odd sizes; second-order checks for the ops the gradient penalty passes through.
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

namespace {
Tensor R(const Shape& s, uint32_t seed, bool positive = false) { return random_tensor(s, seed, 0.2, 1.0, positive); }
}  // namespace

TEST_CASE("add: broadcasting values and gradients", "[gradcheck]") {
  Tensor a = from_vector({1, 2, 3, 4, 5, 6}, {2, 3}, DType::F64);
  Tensor b = from_vector({10, 20, 30}, {3}, DType::F64);
  CHECK_THAT((a + b).to_vector(), AllClose({11, 22, 33, 14, 25, 36}));
  check_gradients([](auto& x) { return ops::add(x[0], x[1]); }, {R({2, 3}, 1), R({3}, 2)});
  check_gradients([](auto& x) { return ops::add(x[0], x[1]); }, {R({4, 1, 3}, 3), R({5, 1}, 4)});
  check_second_order([](auto& x) { return ops::mul(ops::add(x[0], x[1]), x[0]); }, {R({3, 1}, 5), R({1, 5}, 6)});
}

TEST_CASE("sub: broadcasting gradients", "[gradcheck]") {
  check_gradients([](auto& x) { return ops::sub(x[0], x[1]); }, {R({3, 5}, 1), R({1, 5}, 2)});
  check_second_order([](auto& x) { return ops::mul(ops::sub(x[0], x[1]), x[1]); }, {R({2, 3}, 3), R({3}, 4)});
}

TEST_CASE("mul: broadcasting gradients and second order", "[gradcheck][gradgrad]") {
  check_gradients([](auto& x) { return ops::mul(x[0], x[1]); }, {R({2, 3, 4}, 1), R({3, 1}, 2)});
  check_second_order([](auto& x) { return ops::mul(x[0], x[1]); }, {R({2, 3}, 3), R({2, 3}, 4)});
}

TEST_CASE("div: gradients and second order", "[gradcheck][gradgrad]") {
  check_gradients([](auto& x) { return ops::div(x[0], x[1]); }, {R({3, 4}, 1), R({4}, 2, true)});
  check_second_order([](auto& x) { return ops::div(x[0], x[1]); }, {R({3}, 3), R({3}, 4, true)});
}

TEST_CASE("scalar ops: add, mul, rsub", "[gradcheck][gradgrad]") {
  Tensor a = from_vector({1, -2}, {2}, DType::F64);
  CHECK_THAT((a * 3.0 + 1.0).to_vector(), AllClose({4, -5}));
  CHECK_THAT((2.0 - a).to_vector(), AllClose({1, 4}));
  check_gradients([](auto& x) { return ops::rsub(2.0, ops::mul(ops::add(x[0], 0.5), -3.0)); }, {R({7}, 1)});
  check_second_order([](auto& x) { return ops::mul(ops::square(ops::add(x[0], 0.5)), -3.0); }, {R({5}, 2)});
}

TEST_CASE("neg", "[gradcheck]") {
  check_gradients([](auto& x) { return ops::neg(x[0]); }, {R({3, 2}, 1)});
}

TEST_CASE("abs", "[gradcheck]") {
  CHECK_THAT(ops::abs(from_vector({-1.5, 2}, {2}, DType::F64)).to_vector(), AllClose({1.5, 2}));
  check_gradients([](auto& x) { return ops::abs(x[0]); }, {R({9}, 1)});
}

TEST_CASE("exp", "[gradcheck][gradgrad]") {
  check_gradients([](auto& x) { return ops::exp(x[0]); }, {R({4, 3}, 1)});
  check_second_order([](auto& x) { return ops::exp(x[0]); }, {R({5}, 2)});
}

TEST_CASE("log", "[gradcheck][gradgrad]") {
  check_gradients([](auto& x) { return ops::log(x[0]); }, {R({4, 3}, 1, true)});
  check_second_order([](auto& x) { return ops::log(x[0]); }, {R({5}, 2, true)});
}

TEST_CASE("sqrt", "[gradcheck][gradgrad]") {
  check_gradients([](auto& x) { return ops::sqrt(x[0]); }, {R({6}, 1, true)});
  check_second_order([](auto& x) { return ops::sqrt(x[0]); }, {R({5}, 2, true)});
}

TEST_CASE("pow", "[gradcheck][gradgrad]") {
  CHECK_THAT(ops::pow(from_vector({2, 3}, {2}, DType::F64), 3.0).to_vector(), AllClose({8, 27}));
  check_gradients([](auto& x) { return ops::pow(x[0], 2.5); }, {R({6}, 1, true)});
  check_gradients([](auto& x) { return ops::pow(x[0], 2.0); }, {R({6}, 2)});
  check_second_order([](auto& x) { return ops::pow(x[0], 3.0); }, {R({5}, 3)});
}

TEST_CASE("square", "[gradcheck][gradgrad]") {
  check_gradients([](auto& x) { return ops::square(x[0]); }, {R({2, 5}, 1)});
  check_second_order([](auto& x) { return ops::square(x[0]); }, {R({4}, 2)});
}

TEST_CASE("sigmoid", "[gradcheck][gradgrad]") {
  Tensor big = from_vector({-800, 0, 800}, {3}, DType::F64);
  CHECK_THAT(ops::sigmoid(big).to_vector(), AllClose({0, 0.5, 1}));
  check_gradients([](auto& x) { return ops::sigmoid(ops::mul(x[0], 3.0)); }, {R({7}, 1)});
  check_second_order([](auto& x) { return ops::sigmoid(x[0]); }, {R({5}, 2)});
}

TEST_CASE("tanh", "[gradcheck][gradgrad]") {
  check_gradients([](auto& x) { return ops::tanh(x[0]); }, {R({7}, 1)});
  check_second_order([](auto& x) { return ops::tanh(x[0]); }, {R({5}, 2)});
}

TEST_CASE("leaky_relu", "[gradcheck][gradgrad]") {
  CHECK_THAT(ops::leaky_relu(from_vector({-1, 2}, {2}, DType::F64), 0.2).to_vector(), AllClose({-0.2, 2}));
  check_gradients([](auto& x) { return ops::leaky_relu(x[0], 0.2); }, {R({3, 5}, 1)});
  // leaky_relu'' = 0 away from the kink: the second-order check passes through it into a product.
  check_second_order([](auto& x) { return ops::mul(ops::leaky_relu(x[0], 0.2), x[1]); }, {R({6}, 2), R({6}, 3)});
}

TEST_CASE("clamp_min", "[gradcheck]") {
  CHECK_THAT(ops::clamp_min(from_vector({-1, 2}, {2}, DType::F64), 0.5).to_vector(), AllClose({0.5, 2}));
  check_gradients([](auto& x) { return ops::clamp_min(x[0], 0.1); }, {R({8}, 1)});
}

TEST_CASE("reciprocal_or_zero", "[gradcheck][gradgrad]") {
  CHECK_THAT(ops::reciprocal_or_zero(from_vector({0, 2}, {2}, DType::F64)).to_vector(), AllClose({0, 0.5}));
  check_gradients([](auto& x) { return ops::reciprocal_or_zero(x[0]); }, {R({6}, 1)});
  check_second_order([](auto& x) { return ops::reciprocal_or_zero(x[0]); }, {R({4}, 2)});
}

TEST_CASE("where", "[gradcheck]") {
  Tensor m = from_vector({1, 0, 1, 0, 0, 1}, {2, 3}, DType::F64);
  check_gradients([m](auto& x) { return ops::where(m, x[0], x[1]); }, {R({2, 3}, 1), R({3}, 2)});
}

TEST_CASE("elementwise ops: dtype and shape errors name the op", "[ops]") {
  Tensor a = zeros({2, 3}), b = zeros({4}), c = zeros({2, 3}, DType::F64);
  CHECK_THROWS_WITH(ops::add(a, b), Catch::Contains("[add]") && Catch::Contains("do not broadcast"));
  CHECK_THROWS_WITH(ops::mul(a, c), Catch::Contains("[mul] expected matching dtypes"));
  CHECK_THROWS_WITH(ops::exp(from_indices({1, 2})), Catch::Contains("[exp]"));
}

TEST_CASE("elementwise ops: float32 agrees with float64", "[ops]") {
  Tensor x = random_tensor({33}, 5, 0.2, 1.0, true);
  Tensor y64 = ops::sigmoid(ops::log(x) * 2.0 + ops::sqrt(x));
  Tensor y32 = ops::sigmoid(ops::log(x.to(DType::F32)) * 2.0 + ops::sqrt(x.to(DType::F32)));
  CHECK_THAT(y32.to_vector(), AllClose(y64, 1e-6, 1e-7));
}
