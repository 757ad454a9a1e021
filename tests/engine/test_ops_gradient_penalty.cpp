// The critic's gradient penalty: the fused op (SPEC §7 steps 1-3) against the composite (autograd of
// autograd) in value and weight gradients; a WGAN-GP critic whose penalty gradients match finite
// differences of the penalty itself; higher order through the fallback.
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

namespace {

Topology nb(int64_t cout_per, int64_t cin_per) {
  return ConvTopology::from_neighbours({{0, 1, 3}, {0, 1, 2, 3}, {1, 2, 3}, {0, 1, 2, 3}}, 4, cout_per, cin_per, 5);
}

// A small skeleton-conv critic shaped like SPEC §5's: 3 skeleton convs + a plain conv to 1 channel.
std::vector<ops::CriticLayer> small_critic(uint32_t seed, double scale = 0.5) {
  std::vector<Topology> topo = {nb(2, 2), nb(3, 2), nb(3, 3), ConvTopology::dense(1, 12, 5)};
  std::vector<ops::CriticLayer> layers;
  for (size_t l = 0; l < topo.size(); ++l) {
    Tensor w = random_tensor({topo[l]->cout(), topo[l]->cin(), 5}, seed + l, 0.1, 1.0) * scale;
    Tensor b = random_tensor({topo[l]->cout()}, seed + 10 + l) * 0.1;
    layers.push_back({w.detach().clone().set_requires_grad(true), b.detach().clone().set_requires_grad(true), topo[l]});
  }
  return layers;
}

std::vector<ops::CriticLayer> with_weights(const std::vector<ops::CriticLayer>& base, const std::vector<Tensor>& ws) {
  auto layers = base;
  for (size_t l = 0; l < layers.size(); ++l) layers[l].w = ws[l];
  return layers;
}

}  // namespace

TEST_CASE("gradient_penalty: fused value and weight gradients equal the composite", "[ops][gradgrad]") {
  auto layers = small_critic(1);
  Segs s = make_segments({3, 8, 5});
  Tensor x = random_tensor({8 * s->total}, 2);
  std::vector<double> coef = {0.5, 0.25, 0.25};
  Tensor pf = ops::critic_gradient_penalty(x, layers, 0.2, s, coef);
  Tensor pc = ops::critic_gradient_penalty_composite(x, layers, 0.2, s, coef);
  CHECK_THAT(pf.to_vector(), AllClose(pc, 1e-12, 1e-14));
  std::vector<Tensor> ws, bs;
  for (auto& l : layers) ws.push_back(l.w);
  auto gf = grad({pf}, ws);
  auto gc = grad({pc}, ws);
  for (size_t l = 0; l < ws.size(); ++l) CHECK_THAT(gf[l].to_vector(), AllClose(gc[l], 1e-10, 1e-13));
  // Biases get no gradient from the penalty (phi' is piecewise constant).
  for (auto& l : layers) bs.push_back(l.b);
  for (auto& g : grad({pf}, bs, {}, false, true)) CHECK_FALSE(g.defined());
}

TEST_CASE("gradient_penalty: composite over composite convs agrees (independent oracle)", "[ops][gradgrad]") {
  auto layers = small_critic(3);
  Segs s = uniform_segments(2, 6);
  Tensor x = random_tensor({2, 8, 6}, 4);
  Tensor pf = ops::critic_gradient_penalty(x, layers, 0.2, s, {0.5, 0.5});
  // Build the penalty by hand from the composite conv.
  Tensor xt = x.detach().clone().set_requires_grad(true);
  Tensor d = ops::critic_forward(xt, layers, 0.2, s, /*fused=*/false);
  Tensor g = grad({ops::sum(d)}, {xt}, {}, true)[0];
  Tensor pen = ops::mean(ops::mean(ops::square(ops::add(ops::norm_over(g, 1), -1.0)), {1}));
  CHECK_THAT(pf.to_vector(), AllClose(pen, 1e-12, 1e-14));
}

TEST_CASE("WGAN-GP: penalty gradients w.r.t. the critic weights match finite differences", "[gradcheck][gradgrad]") {
  auto base = small_critic(5);
  Segs s = make_segments({3, 6});
  Tensor x = random_tensor({8 * s->total}, 6);
  std::vector<double> coef = {0.5, 0.5};
  std::vector<Tensor> ws;
  for (auto& l : base) ws.push_back(l.w);
  check_gradients(
      [base, x, s, coef](const std::vector<Tensor>& w) {
        return ops::critic_gradient_penalty(x, with_weights(base, w), 0.2, s, coef);
      },
      ws, {1e-6, 1e-5, 1e-8, 3});
  // The full critic loss: -mean D(real) + mean D(fake) + GP, through fused and composite paths.
  Tensor real = random_tensor({8 * s->total}, 7), fake = random_tensor({8 * s->total}, 8);
  for (bool fused : {true, false}) {
    check_gradients(
        [base, x, real, fake, s, coef, fused](const std::vector<Tensor>& w) {
          auto layers = with_weights(base, w);
          Tensor adv = ops::sub(ops::mean(ops::critic_forward(fake, layers, 0.2, s, fused)),
                                ops::mean(ops::critic_forward(real, layers, 0.2, s, fused)));
          Tensor gp = fused ? ops::critic_gradient_penalty(x, layers, 0.2, s, coef)
                            : ops::critic_gradient_penalty_composite(x, layers, 0.2, s, coef);
          return ops::add(adv, gp);
        },
        ws, {1e-6, 1e-5, 1e-8, 2});
  }
}

TEST_CASE("gradient_penalty: third order through the composite fallback", "[gradgrad]") {
  auto base = small_critic(9);
  Segs s = make_segments({4});
  Tensor x = random_tensor({8 * 4}, 10);
  std::vector<Tensor> ws;
  for (auto& l : base) ws.push_back(l.w);
  check_second_order(
      [base, x, s](const std::vector<Tensor>& w) {
        return ops::critic_gradient_penalty(x, with_weights(base, w), 0.2, s, {1.0});
      },
      ws, {1e-6, 1e-4, 1e-7, 2});
}
