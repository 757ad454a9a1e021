// Gradchecks of reflect padding and its adjoint (engine/ops_pad.cpp) on unequal segment lengths down to
// 3 frames; the adjoint is the transpose.
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

TEST_CASE("reflect_pad: ragged segments, lengths 3, 4 and 7", "[gradcheck][gradgrad]") {
  Segs s = make_segments({3, 4, 7});
  const int64_t C = 2;
  Tensor x = random_tensor({C * s->total}, 1);
  Tensor y = ops::reflect_pad(x, 2, s);
  CHECK(y.numel() == C * (s->total + 12));
  // Segment 0, channel 0: x = [a, b, c] -> [c, b, a, b, c, b, a].
  auto xv = x.to_vector(), yv = y.to_vector();
  CHECK_THAT(std::vector<double>(yv.begin(), yv.begin() + 7),
             AllClose({xv[2], xv[1], xv[0], xv[1], xv[2], xv[1], xv[0]}));
  check_gradients([s](auto& v) { return ops::reflect_pad(v[0], 2, s); }, {x});
  check_second_order([s](auto& v) { return ops::square(ops::reflect_pad(v[0], 2, s)); },
                     {random_tensor({C * s->total}, 2)});
  Segs u = uniform_segments(2, 5);
  Tensor x3 = random_tensor({2, 3, 5}, 3);
  CHECK(ops::reflect_pad(x3, 2, u).shape() == Shape{2, 3, 9});
  CHECK_THROWS_WITH(ops::reflect_pad(random_tensor({4}, 4), 2, make_segments({2, 2})), Catch::Contains("pad + 1"));
}

TEST_CASE("reflect_pad_adjoint: is the transpose and differentiable", "[gradcheck]") {
  Segs s = make_segments({3, 5});
  Tensor x = random_tensor({3 * 8}, 1), g = random_tensor({3 * (8 + 8)}, 2);
  CHECK(std::abs(dot_values(ops::reflect_pad(x, 2, s), g) - dot_values(x, ops::reflect_pad_adjoint(g, 2, s))) < 1e-12);
  check_gradients([s](auto& v) { return ops::reflect_pad_adjoint(v[0], 2, s); }, {g});
}
