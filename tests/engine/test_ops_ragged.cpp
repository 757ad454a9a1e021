// Gradchecks of the ragged time-series ops (reflect padding and its adjoint, linear resampling and its
// adjoint, per-channel segment sums) on unequal segment lengths down to 3 frames; random-number ops.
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

TEST_CASE("resample_linear: ragged up/down sampling and its adjoint", "[gradcheck]") {
  Segs in = make_segments({5, 3, 8}), out = make_segments({7, 4, 6});
  Tensor x = random_tensor({2 * in->total}, 1);
  check_gradients([in, out](auto& v) { return ops::resample_linear(v[0], in, out); }, {x});
  Tensor g = random_tensor({2 * out->total}, 2);
  CHECK(std::abs(dot_values(ops::resample_linear(x, in, out), g) -
                 dot_values(x, ops::resample_linear_adjoint(g, in, out))) < 1e-12);
  check_gradients([in, out](auto& v) { return ops::resample_linear_adjoint(v[0], in, out); }, {g});
  Tensor u = random_tensor({2, 3, 72}, 3);
  CHECK(ops::resample_linear(u, uniform_segments(2, 72), uniform_segments(2, 96)).shape() == Shape{2, 3, 96});
}

TEST_CASE("segment_channel_sum and broadcast", "[gradcheck]") {
  Segs s = make_segments({3, 2});
  Tensor x = from_vector({1, 2, 3, 4, 5, 6, 10, 20, 30, 40}, {10}, DType::F64);  // C = 2
  CHECK_THAT(ops::segment_channel_sum(x, s, true).to_vector(), AllClose({6, 15, 30, 70}));
  CHECK_THAT(ops::segment_channel_sum(x, s, false).to_vector(), AllClose({36, 85}));
  check_gradients([s](auto& v) { return ops::segment_channel_sum(v[0], s, true); }, {random_tensor({10}, 1)});
  check_gradients([s](auto& v) { return ops::segment_channel_broadcast(v[0], s, false, {10}); },
                  {random_tensor({2}, 2)});
}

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
