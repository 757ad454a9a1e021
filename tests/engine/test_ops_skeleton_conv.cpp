// The skeleton_conv op: fused vs composite forward/backward, finite-difference gradchecks (full
// Jacobians on a tiny 4-entity topology, random directions at a bigger shape), second-order checks,
// length-3 and ragged segments, the plain dense conv (critic head) and kernel size 1 (FiLM stacks).
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

namespace {

// A chain 0-1-2 plus a root entity 3 reading everything (a miniature of SPEC §3).
Topology tiny_topology(int64_t cout_per, int64_t cin_per, int64_t k = 5) {
  return ConvTopology::from_neighbours({{0, 1, 3}, {0, 1, 2, 3}, {1, 2, 3}, {0, 1, 2, 3}}, 4, cout_per, cin_per, k);
}

Tensor conv_input(const Topology& t, const Segs& s, uint32_t seed) {
  return random_tensor({t->cin() * s->total}, seed);
}
Tensor conv_weight(const Topology& t, uint32_t seed) { return random_tensor({t->cout(), t->cin(), t->ksize}, seed); }

}  // namespace

TEST_CASE("skeleton_conv: fused forward equals the composite, masked weights ignored", "[ops]") {
  Topology t = tiny_topology(2, 3);
  Segs s = make_segments({3, 6, 11});
  Tensor x = conv_input(t, s, 1), w = conv_weight(t, 2), b = random_tensor({t->cout()}, 3);
  for (auto act : {std::optional<double>(), std::optional<double>(0.2)}) {
    Tensor yf = ops::skeleton_conv(x, w, b, t, s, act);
    Tensor yc = ops::skeleton_conv_composite(x, w, b, t, s, act);
    CHECK_THAT(yf.to_vector(), AllClose(yc, 1e-12, 1e-12));
  }
  // Changing a weight outside the mask changes nothing.
  Tensor w2 = w.clone();
  w2.data<double>()[(0 * t->cin() + 2 * 3) * 5] += 100.0;  // out entity 0 does not read in entity 2
  CHECK(same_bits(ops::skeleton_conv(x, w, b, t, s), ops::skeleton_conv(x, w2, b, t, s)));
}

TEST_CASE("skeleton_conv: full-Jacobian gradcheck, tiny topology, ragged with length 3", "[gradcheck]") {
  Topology t = tiny_topology(1, 2);
  Segs s = make_segments({3, 5});
  check_gradients([t, s](auto& v) { return ops::skeleton_conv(v[0], v[1], v[2], t, s, 0.2); },
                  {conv_input(t, s, 1), conv_weight(t, 2), random_tensor({t->cout()}, 3)});
}

TEST_CASE("skeleton_conv: random-direction gradcheck at a wider shape and uniform batch", "[gradcheck]") {
  Topology t = tiny_topology(5, 6);
  Segs s = uniform_segments(2, 17);
  Tensor x = random_tensor({2, t->cin(), 17}, 1);
  check_gradients([t, s](auto& v) { return ops::skeleton_conv(v[0], v[1], v[2], t, s); },
                  {x, conv_weight(t, 2), random_tensor({t->cout()}, 3)}, {1e-6, 1e-5, 1e-7, 4});
}

TEST_CASE("skeleton_conv: dense conv (critic head) and kernel size 1", "[gradcheck]") {
  Topology head = ConvTopology::dense(1, 6, 5);
  Segs s = make_segments({4, 3});
  check_gradients([head, s](auto& v) { return ops::skeleton_conv(v[0], v[1], v[2], head, s); },
                  {conv_input(head, s, 1), conv_weight(head, 2), random_tensor({1}, 3)});
  Topology film = tiny_topology(2, 2, 1);
  check_gradients([film, s](auto& v) { return ops::skeleton_conv(v[0], v[1], v[2], film, s, 0.2); },
                  {conv_input(film, s, 4), conv_weight(film, 5), random_tensor({film->cout()}, 6)});
}

TEST_CASE("skeleton_conv: second order through the adjoint ops", "[gradgrad]") {
  Topology t = tiny_topology(1, 2);
  Segs s = make_segments({3, 4});
  auto f = [t, s](auto& v) { return ops::square(ops::skeleton_conv(v[0], v[1], Tensor(), t, s, 0.2)); };
  check_second_order(f, {conv_input(t, s, 1), conv_weight(t, 2)});
}

TEST_CASE("skeleton_conv: masked weight gradients are exactly zero", "[ops]") {
  Topology t = tiny_topology(2, 2);
  Segs s = make_segments({6});
  Tensor w = conv_weight(t, 2);
  w.set_requires_grad(true);
  Tensor y = ops::skeleton_conv(conv_input(t, s, 1), w, Tensor(), t, s);
  Tensor g = grad({ops::sum(y)}, {w})[0];
  auto gv = g.to_vector(), mv = t->mask(DType::F64).to_vector();
  for (size_t i = 0; i < gv.size(); ++i)
    if (mv[i] == 0.0) REQUIRE(gv[i] == 0.0);
}

TEST_CASE("skeleton_conv: backward equals the composite's backward", "[ops]") {
  Topology t = tiny_topology(3, 2);
  Segs s = make_segments({3, 9, 4});
  std::vector<Tensor> in = {conv_input(t, s, 1), conv_weight(t, 2), random_tensor({t->cout()}, 3)};
  for (auto& v : in) v.set_requires_grad(true);
  Tensor cot = random_tensor({t->cout() * s->total}, 4);
  auto gf = grad({ops::skeleton_conv(in[0], in[1], in[2], t, s, 0.2)}, in, {cot});
  auto gc = grad({ops::skeleton_conv_composite(in[0], in[1], in[2], t, s, 0.2)}, in, {cot});
  for (int i = 0; i < 3; ++i) CHECK_THAT(gf[i].to_vector(), AllClose(gc[i], 1e-11, 1e-12));
}

TEST_CASE("skeleton_conv: errors name the op and the problem", "[ops]") {
  Topology t = tiny_topology(1, 2);
  Segs s = make_segments({2});
  CHECK_THROWS_WITH(ops::skeleton_conv(conv_input(t, s, 1), conv_weight(t, 2), Tensor(), t, s),
                    Catch::Contains("[skeleton_conv] segment 0 has 2 frames"));
  Segs ok = make_segments({5});
  CHECK_THROWS_WITH(ops::skeleton_conv(conv_input(t, ok, 1), random_tensor({4, 8, 3}, 2), Tensor(), t, ok),
                    Catch::Contains("[skeleton_conv] expected weight (4, 8, 5)"));
}

TEST_CASE("skeleton_conv_backward_data and _backward_weight: gradchecks of the adjoint ops", "[gradcheck]") {
  Topology t = tiny_topology(2, 1);
  Segs s = make_segments({3, 6});
  Shape xs{t->cin() * s->total};
  check_gradients([t, s, xs](auto& v) { return ops::skeleton_conv_backward_data(v[0], v[1], t, s, xs); },
                  {random_tensor({t->cout() * s->total}, 1), conv_weight(t, 2)});
  check_gradients([t, s](auto& v) { return ops::skeleton_conv_backward_weight(v[0], v[1], t, s); },
                  {conv_input(t, s, 3), random_tensor({t->cout() * s->total}, 4)});
}

TEST_CASE("skeleton_conv: second order of the critic's final dense conv", "[gradgrad]") {
  Topology head = ConvTopology::dense(1, 4, 5);
  Segs s = make_segments({3, 5});
  // The GP's shape: a gradient w.r.t. the input of a leaky conv stack, squared, differentiated again.
  auto f = [head, s](auto& v) {
    return ops::square(ops::skeleton_conv(ops::leaky_relu(v[0], 0.2), v[1], v[2], head, s));
  };
  check_second_order(f, {conv_input(head, s, 1), conv_weight(head, 2), random_tensor({1}, 3)});
}

TEST_CASE("skeleton_conv adjoints through the leaky derivative: same bits as the composite product", "[ops]") {
  Topology t = tiny_topology(3, 2);
  Segs s = make_segments({3, 9, 4});
  Shape xs{t->cin() * s->total};
  Tensor g = random_tensor({t->cout() * s->total}, 1), w = conv_weight(t, 2), x = conv_input(t, s, 3);
  Tensor y = random_tensor({t->cout() * s->total}, 4);
  y.data<double>()[5] = 0.0;  // phi'(0) is the slope
  const ops::ConvAct act{y, 0.2};
  Tensor gm = ops::mul(g, ops::leaky_mask(y, 0.2));
  CHECK(same_bits(ops::skeleton_conv_backward_data(g, w, t, s, xs, act),
                  ops::skeleton_conv_backward_data(gm, w, t, s, xs)));
  CHECK(
      same_bits(ops::skeleton_conv_backward_weight(x, g, t, s, act), ops::skeleton_conv_backward_weight(x, gm, t, s)));
  // backward_params: the weight gradient, then the bias gradient (the per-channel sums of gy through phi').
  Tensor both = ops::skeleton_conv_backward_params(x, g, t, s, act);
  const int64_t nw = t->cout() * t->cin() * t->ksize;
  REQUIRE(both.numel() == nw + t->cout());
  CHECK(same_bits(ops::reshape(ops::slice(both, 0, 0, nw), {t->cout(), t->cin(), t->ksize}),
                  ops::skeleton_conv_backward_weight(x, gm, t, s)));
  CHECK_THAT(ops::slice(both, 0, nw, nw + t->cout()).to_vector(),
             AllClose(ops::segment_channel_sum(gm, s, false), 1e-13, 1e-13));
}

TEST_CASE("skeleton_conv adjoints through the leaky derivative and backward_params: gradchecks", "[gradcheck]") {
  Topology t = tiny_topology(2, 1);
  Segs s = make_segments({3, 6});
  Shape xs{t->cin() * s->total};
  Tensor y = random_tensor({t->cout() * s->total}, 7);
  const ops::ConvAct act{y, 0.2};
  check_gradients([t, s, xs, act](auto& v) { return ops::skeleton_conv_backward_data(v[0], v[1], t, s, xs, act); },
                  {random_tensor({t->cout() * s->total}, 1), conv_weight(t, 2)});
  for (const ops::ConvAct& a : {ops::ConvAct{}, act}) {
    check_gradients([t, s, a](auto& v) { return ops::skeleton_conv_backward_weight(v[0], v[1], t, s, a); },
                    {conv_input(t, s, 3), random_tensor({t->cout() * s->total}, 4)});
    check_gradients([t, s, a](auto& v) { return ops::skeleton_conv_backward_params(v[0], v[1], t, s, a); },
                    {conv_input(t, s, 5), random_tensor({t->cout() * s->total}, 6)});
  }
}

TEST_CASE("skeleton_conv: second order with bias and the leaky epilogue (backward_params differentiated)",
          "[gradgrad]") {
  Topology t = tiny_topology(1, 2);
  Segs s = make_segments({3, 4});
  auto f = [t, s](auto& v) { return ops::square(ops::skeleton_conv(v[0], v[1], v[2], t, s, 0.2)); };
  check_second_order(f, {conv_input(t, s, 1), conv_weight(t, 2), random_tensor({t->cout()}, 3)});
}
