// The random-number ops (engine/ops_random.cpp): counter offsets, dtypes, the uniform range and the
// offset tensor check.
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

TEST_CASE("random_normal and random_uniform: counter offsets and dtypes", "[ops]") {
  Tensor off = from_indices({0});
  Tensor a = ops::random_normal({1000}, 1337, 3, off);
  Tensor b = ops::random_normal({1000}, 1337, 3, off);
  CHECK(same_bits(a, b));
  ops::advance_offset(off, 1000);
  Tensor c = ops::random_normal({1000}, 1337, 3, off);
  CHECK_FALSE(same_bits(a, c));
  Tensor d64 = ops::random_normal({1000}, 1337, 3, from_indices({0}), DType::F64);
  CHECK(same_bits(a, d64.to(DType::F32)));
  Tensor u = ops::random_uniform({5000}, 7, 0, from_indices({0}));
  for (double v : u.to_vector()) REQUIRE((v >= 0.0 && v < 1.0));
  CHECK_THROWS_WITH(ops::random_normal({2}, 1, 0, zeros({1})),
                    Catch::Contains("[random_normal] expected a one-element int64"));
}
