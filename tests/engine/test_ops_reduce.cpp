// Gradchecks of the reductions: sum and mean over axes, max, the L2 norm over one axis (gradient 0 at
// 0) and sum_to; second order for sum/mean over time and the norm over channels (the GP's chain).
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

namespace {
Tensor R(const Shape& s, uint32_t seed) { return random_tensor(s, seed); }
}  // namespace

TEST_CASE("sum: over axes, keepdim, all", "[gradcheck][gradgrad]") {
  Tensor a = from_vector({1, 2, 3, 4, 5, 6}, {2, 3}, DType::F64);
  CHECK_THAT(ops::sum(a, {0}).to_vector(), AllClose({5, 7, 9}));
  CHECK_THAT(ops::sum(a, {1}, true).to_vector(), AllClose({6, 15}));
  CHECK(ops::sum(a, {1}, true).shape() == Shape{2, 1});
  CHECK(ops::sum(a).item() == 21);
  check_gradients([](auto& x) { return ops::sum(x[0], {0, 2}); }, {R({3, 4, 5}, 1)});
  check_gradients([](auto& x) { return ops::sum(x[0], {-1}, true); }, {R({3, 7}, 2)});
  check_second_order([](auto& x) { return ops::sum(ops::square(x[0]), {1}); }, {R({2, 5}, 3)});
}

TEST_CASE("sum: long rows are deterministic and accurate", "[ops]") {
  Tensor x = random_tensor({1, 100003}, 9);
  double ref = 0;
  for (double v : x.to_vector()) ref += v;
  CHECK(std::abs(ops::sum(x).item() - ref) < 1e-9);
}

TEST_CASE("mean: over time and all", "[gradcheck][gradgrad]") {
  Tensor a = from_vector({1, 2, 3, 4, 5, 6}, {2, 3}, DType::F64);
  CHECK_THAT(ops::mean(a, {1}).to_vector(), AllClose({2, 5}));
  CHECK(ops::mean(a).item() == 3.5);
  check_gradients([](auto& x) { return ops::mean(x[0], {2}); }, {R({2, 3, 5}, 1)});
  check_second_order([](auto& x) { return ops::mean(ops::square(x[0]), {1}); }, {R({2, 4}, 2)});
}

TEST_CASE("max: values, first maximum, gradient", "[gradcheck]") {
  Tensor a = from_vector({1, 5, 5, 4, 2, 6}, {2, 3}, DType::F64);
  CHECK_THAT(ops::max(a, 1).to_vector(), AllClose({5, 6}));
  CHECK_THAT(ops::max(a, 0).to_vector(), AllClose({4, 5, 6}));
  check_gradients([](auto& x) { return ops::max(x[0], 1); }, {R({4, 5}, 1)});
  check_gradients([](auto& x) { return ops::max(x[0], 0, true); }, {R({3, 2, 2}, 2)});
}

TEST_CASE("norm_over: values, gradient zero at zero, second order", "[gradcheck][gradgrad]") {
  Tensor a = from_vector({3, 0, 4, 0}, {2, 2}, DType::F64);
  CHECK_THAT(ops::norm_over(a, 0).to_vector(), AllClose({5, 0}));
  Tensor z = a.detach().clone();
  z.set_requires_grad(true);
  Tensor g = grad({ops::sum(ops::norm_over(z, 0))}, {z})[0];
  CHECK_THAT(g.to_vector(), AllClose({0.6, 0, 0.8, 0}));
  check_gradients([](auto& x) { return ops::norm_over(x[0], 1); }, {R({3, 6}, 1)});
  check_gradients([](auto& x) { return ops::norm_over(x[0], 0, true); }, {R({5, 2, 3}, 2)});
  check_second_order([](auto& x) { return ops::norm_over(x[0], 1); }, {R({2, 4}, 3)});
}

TEST_CASE("gradient-penalty chain: (||g|| - 1)^2 averaged over time", "[gradcheck][gradgrad]") {
  auto chain = [](auto& x) { return ops::mean(ops::square(ops::add(ops::norm_over(x[0], 1), -1.0)), {1}); };
  check_gradients(chain, {R({2, 6, 5}, 1)});
  check_second_order(chain, {R({2, 4, 3}, 2)});
}

TEST_CASE("sum_to: reduces broadcast dimensions", "[gradcheck]") {
  Tensor a = ones({2, 3, 4}, DType::F64);
  CHECK(ops::sum_to(a, {3, 1}).shape() == Shape{3, 1});
  CHECK_THAT(ops::sum_to(a, {3, 1}).to_vector(), AllClose({8, 8, 8}));
  check_gradients([](auto& x) { return ops::sum_to(x[0], {1, 4}); }, {R({3, 2, 4}, 1)});
}
