// Gradchecks and values of views, concatenation, gathers, cumsum, casts; odd sizes and strided inputs.
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

namespace {
Tensor R(const Shape& s, uint32_t seed) { return random_tensor(s, seed); }
}  // namespace

TEST_CASE("reshape", "[gradcheck]") {
  Tensor a = from_vector({1, 2, 3, 4, 5, 6}, {2, 3}, DType::F64);
  CHECK(ops::reshape(a, {3, -1}).shape() == Shape{3, 2});
  CHECK_THROWS_WITH(ops::reshape(a, {4, 2}), Catch::Contains("[reshape]"));
  check_gradients([](auto& x) { return ops::reshape(ops::transpose(x[0], 0, 1), {-1}); }, {R({3, 4}, 1)});
}

TEST_CASE("permute and transpose", "[gradcheck]") {
  Tensor a = from_vector({1, 2, 3, 4, 5, 6}, {2, 3}, DType::F64);
  CHECK_THAT(ops::transpose(a, 0, 1).to_vector(), AllClose({1, 4, 2, 5, 3, 6}));
  check_gradients([](auto& x) { return ops::permute(x[0], {2, 0, 1}); }, {R({2, 3, 4}, 1)});
}

TEST_CASE("slice", "[gradcheck]") {
  Tensor a = from_vector({0, 1, 2, 3, 4, 5, 6}, {7}, DType::F64);
  CHECK_THAT(ops::slice(a, 0, 1, 6, 2).to_vector(), AllClose({1, 3, 5}));
  CHECK_THAT(ops::slice(a, 0, -3, 7).to_vector(), AllClose({4, 5, 6}));
  CHECK_THROWS_WITH(ops::slice(a, 0, 3, 9), Catch::Contains("[slice]"));
  check_gradients([](auto& x) { return ops::slice(x[0], 1, 1, 5, 2); }, {R({3, 6}, 1)});
  check_second_order([](auto& x) { return ops::square(ops::slice(x[0], 0, 1, 4)); }, {R({5}, 2)});
}

TEST_CASE("expand", "[gradcheck]") {
  check_gradients(
      [](auto& x) {
        return ops::mul(ops::expand(x[0], {4, 3, 2}), x[1]);
      },
      {R({3, 1}, 1), R({4, 3, 2}, 2)});
}

TEST_CASE("concat", "[gradcheck]") {
  Tensor a = from_vector({1, 2}, {1, 2}, DType::F64), b = from_vector({3, 4, 5, 6}, {2, 2}, DType::F64);
  CHECK_THAT(ops::concat({a, b}, 0).to_vector(), AllClose({1, 2, 3, 4, 5, 6}));
  CHECK_THAT(ops::concat({a, ops::slice(b, 0, 0, 1)}, 1).to_vector(), AllClose({1, 2, 3, 4}));
  check_gradients([](auto& x) { return ops::concat({x[0], x[1], x[0]}, 1); }, {R({2, 3, 2}, 1), R({2, 1, 2}, 2)});
}

TEST_CASE("index_select", "[gradcheck]") {
  Tensor a = from_vector({1, 2, 3, 4, 5, 6}, {3, 2}, DType::F64);
  CHECK_THAT(ops::index_select(a, 0, from_indices({2, 0, 2})).to_vector(), AllClose({5, 6, 1, 2, 5, 6}));
  CHECK_THROWS_WITH(ops::index_select(a, 0, from_indices({3})), Catch::Contains("[index_select]"));
  check_gradients([](auto& x) { return ops::index_select(x[0], 1, from_indices({3, 0, 3, 1})); }, {R({2, 5, 2}, 1)});
}

TEST_CASE("index_add", "[gradcheck]") {
  Tensor a = from_vector({1, 2, 3}, {3}, DType::F64);
  CHECK_THAT(ops::index_add(a, 0, from_indices({1, 1, 0}), 3).to_vector(), AllClose({3, 3, 0}));
  check_gradients([](auto& x) { return ops::index_add(x[0], 0, from_indices({2, 0, 2}), 4); }, {R({3, 2}, 1)});
}

TEST_CASE("slice_scatter", "[gradcheck][gradgrad]") {
  check_gradients([](auto& x) { return ops::slice_scatter(x[0], {2, 7}, 1, 1, 3); }, {R({2, 2}, 1)});
  // step 1 is a block copy into zeros, not an index_add: same values, and its backward is a slice.
  Tensor a = from_vector({1, 2, 3, 4, 5, 6}, {2, 3}, DType::F64);
  CHECK_THAT(ops::slice_scatter(a, {2, 5}, 1, 1, 1).to_vector(), AllClose({0, 1, 2, 3, 0, 0, 4, 5, 6, 0}));
  CHECK_THAT(ops::slice_scatter(a, {4, 3}, 0, 2, 1).to_vector(), AllClose({0, 0, 0, 0, 0, 0, 1, 2, 3, 4, 5, 6}));
  check_gradients([](auto& x) { return ops::slice_scatter(x[0], {3, 8, 2}, 1, 2, 1); }, {R({3, 5, 2}, 1)});
  check_second_order([](auto& x) { return ops::square(ops::slice_scatter(x[0], {6}, 0, 1, 1)); }, {R({4}, 2)});
  CHECK_THROWS_WITH(ops::slice_scatter(a, {2, 3}, 1, 1, 1), Catch::Contains("does not fit"));
}

TEST_CASE("cumsum", "[gradcheck][gradgrad]") {
  Tensor a = from_vector({1, 2, 3}, {3}, DType::F64);
  CHECK_THAT(ops::cumsum(a, 0).to_vector(), AllClose({1, 3, 6}));
  CHECK_THAT(ops::cumsum(a, 0, true).to_vector(), AllClose({6, 5, 3}));
  check_gradients([](auto& x) { return ops::cumsum(x[0], 1); }, {R({2, 7, 3}, 1)});
  check_second_order([](auto& x) { return ops::square(ops::cumsum(x[0], 0)); }, {R({5}, 2)});
}

TEST_CASE("contiguous and cast", "[gradcheck]") {
  check_gradients([](auto& x) { return ops::contiguous(ops::transpose(x[0], 0, 1)); }, {R({3, 2}, 1)});
  check_gradients([](auto& x) { return ops::cast(ops::mul(ops::cast(x[0], DType::F32), 2.0), DType::F64); },
                  {R({4}, 2)}, {1e-3, 1e-3, 1e-4});
}
