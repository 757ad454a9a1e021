// The fused paths of the training step against the composite paths they replace (engine/fusion.h): the
// gradient penalty's value (weighted penalties from the seed kernel against mul + sum) and its backward
// (each weight gradient overwritten and scaled in the conv kernel against zeros + accumulate + mul),
// segment_mix against its broadcast and three elementwise ops, and the weighted row sums against the
// product and the row sums: bit for bit in float32 and float64, the order of every operation being the
// same. Also the SKELBLEND_FUSED override.
#include "engine/fusion.h"
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

namespace {

Topology nb(int64_t cout_per, int64_t cin_per) {
  return ConvTopology::from_neighbours({{0, 1, 3}, {0, 1, 2, 3}, {1, 2, 3}, {0, 1, 2, 3}}, 4, cout_per, cin_per, 5);
}

std::vector<ops::CriticLayer> critic(DType dt, uint32_t seed) {
  std::vector<Topology> topo = {nb(2, 2), nb(3, 2), nb(3, 3), ConvTopology::dense(1, 12, 5)};
  std::vector<ops::CriticLayer> layers;
  for (size_t l = 0; l < topo.size(); ++l) {
    Tensor w = (random_tensor({topo[l]->cout(), topo[l]->cin(), 5}, seed + l, 0.1, 1.0) * 0.5).to(dt);
    Tensor b = (random_tensor({topo[l]->cout()}, seed + 10 + l) * 0.1).to(dt);
    layers.push_back({w.detach().clone().set_requires_grad(true), b.detach().clone().set_requires_grad(true), topo[l]});
  }
  return layers;
}

// The penalty's weight gradients under an upstream gradient of `up` (a scalar: the loss weight).
std::vector<Tensor> penalty_grads(bool fused, const std::vector<ops::CriticLayer>& layers, const Tensor& x,
                                  const Segs& s, double up) {
  ops::FusedOverride f(fused);
  REQUIRE(ops::fused_paths() == fused);
  Tensor p = ops::mul(ops::critic_gradient_penalty(x, layers, 0.2, s, {0.5, 0.25, 0.25}), up);
  std::vector<Tensor> ws;
  for (auto& l : layers) ws.push_back(l.w);
  return grad({p}, ws);
}

}  // namespace

TEMPLATE_TEST_CASE("fused paths: the gradient penalty's value and weight gradients are the composite's bits",
                   "[ops][gradgrad]", float, double) {
  const DType dt = sizeof(TestType) == 8 ? DType::F64 : DType::F32;
  auto layers = critic(dt, 21);
  Segs s = make_segments({3, 8, 5});
  Tensor x = random_tensor({8 * s->total}, 22).to(dt);
  {
    // The value: the seed kernel's weighted penalties summed, against mul(penalty, coef) then the sum.
    Tensor vf, vc;
    {
      ops::FusedOverride f(true);
      vf = ops::critic_gradient_penalty(x, layers, 0.2, s, {0.5, 0.25, 0.25});
    }
    {
      ops::FusedOverride f(false);
      vc = ops::critic_gradient_penalty(x, layers, 0.2, s, {0.5, 0.25, 0.25});
    }
    CHECK(same_bits(vf, vc));
  }
  for (double up : {1.0, -2.5, 0.0}) {
    INFO("upstream " << up);
    const auto gf = penalty_grads(true, layers, x, s, up), gc = penalty_grads(false, layers, x, s, up);
    REQUIRE(gf.size() == gc.size());
    for (size_t l = 0; l < gf.size(); ++l) {
      INFO("layer " << l);
      CHECK(same_bits(gf[l], gc[l]));
    }
  }
}

TEMPLATE_TEST_CASE("fused paths: segment_mix is the composite interpolation's bits", "[ops]", float, double) {
  const DType dt = sizeof(TestType) == 8 ? DType::F64 : DType::F32;
  Segs s = make_segments({7, 3, 12, 1});
  const int64_t n = 5 * s->total;
  Tensor x = random_tensor({n}, 31).to(dt), y = random_tensor({n}, 32).to(dt);
  for (const int64_t na : {int64_t(4), int64_t(1)}) {
    Tensor a = random_tensor({na}, 33, 0.0, 1.0, true).to(dt);
    INFO("alphas " << na);
    CHECK(same_bits(ops::segment_mix(x, y, a, s), ops::segment_mix_composite(x, y, a, s)));
  }
}

TEMPLATE_TEST_CASE("fused paths: weighted row sums are the bits of the product and the row sums", "[ops]", float,
                   double) {
  const DType dt = sizeof(TestType) == 8 ? DType::F64 : DType::F32;
  // Rows shorter and longer than a reduction chunk (1024), as the critic's two halves and the losses are.
  for (const int64_t n : {int64_t(37), int64_t(2500)}) {
    INFO("row length " << n);
    Tensor x = random_tensor({2 * n}, 41, -1.0, 1.0).to(dt).set_requires_grad(true);
    Tensor w = random_tensor({2 * n}, 42, 0.0, 1.0).to(dt);
    Tensor f = ops::sum(ops::weighted_row_sums(x, w, 2));
    Tensor c = ops::sum(ops::sum(ops::reshape(ops::mul(x, w), {2, n}), {1}));
    CHECK(same_bits(f, c));
    CHECK(same_bits(grad({f}, {x})[0], grad({c}, {x})[0]));
    Tensor fs = ops::weighted_sum(x, w), cs = ops::sum(ops::mul(x, w));
    CHECK(same_bits(fs, cs));
    CHECK(same_bits(grad({fs}, {x})[0], grad({cs}, {x})[0]));
  }
}

TEST_CASE("fused paths: the override nests and restores", "[ops]") {
  const bool base = ops::fused_paths();
  {
    ops::FusedOverride off(false);
    CHECK_FALSE(ops::fused_paths());
    {
      ops::FusedOverride on(true);
      CHECK(ops::fused_paths());
    }
    CHECK_FALSE(ops::fused_paths());
  }
  CHECK(ops::fused_paths() == base);
}
