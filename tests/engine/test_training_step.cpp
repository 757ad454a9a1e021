// Engine properties a training step relies on, checked on a miniature WGAN-GP step (skeleton-conv
// generator and critic, Philox noise, fused gradient penalty, two Adams):
//  - Adam matches a hand-computed update;
//  - the step gives identical bits on 1, 2 and 3 threads;
//  - after a warm-up step, a step takes no new memory from the system (pooled allocator);
//  - SKELBLEND_CHECK_NUMERICS names the first op that produces a NaN.
#include <omp.h>

#include "engine/adam.h"
#include "engine/allocator.h"
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

TEST_CASE("adam: one and two steps against hand-computed values", "[ops]") {
  Tensor p = from_vector({1.0, -2.0}, {2}, DType::F64).set_requires_grad(true);
  Adam opt({p}, {0.1, 0.9, 0.999, 1e-8});
  p.set_grad(from_vector({0.5, -1.0}, {2}, DType::F64));
  opt.step();
  // t = 1: m = 0.1 g, v = 0.001 g^2, m_hat = g, v_hat = g^2: p -= 0.1 * g / (|g| + 1e-8)
  CHECK_THAT(p.to_vector(), AllClose({1.0 - 0.1 * 0.5 / (0.5 + 1e-8), -2.0 + 0.1 * 1.0 / (1.0 + 1e-8)}, 1e-14));
  const double p1 = p.to_vector()[0];
  p.set_grad(from_vector({0.25, 0.0}, {2}, DType::F64));
  opt.step();
  const double m = 0.9 * 0.05 + 0.1 * 0.25, v = 0.999 * 0.00025 + 0.001 * 0.0625;
  const double expected = p1 - (0.1 / (1 - 0.81)) * m / (std::sqrt(v) / std::sqrt(1 - 0.998001) + 1e-8);
  CHECK(std::abs(p.to_vector()[0] - expected) < 1e-14);
  CHECK(opt.step_count().to_vector()[0] == 2);
  Adam none({p});
  p.zero_grad();
  Tensor before = p.clone();
  none.step();  // no gradient: untouched
  CHECK(same_bits(p, before));
}

namespace {

Topology topo3(int64_t cout_per, int64_t cin_per) {
  return ConvTopology::from_neighbours({{0, 1, 2}, {0, 1, 2}, {1, 2}}, 3, cout_per, cin_per, 5);
}

struct MiniGan {
  Segs segs = make_segments({9, 12});
  Topology g1 = topo3(4, 2), g2 = topo3(2, 4), d1 = topo3(3, 2), d2 = topo3(3, 3), head = ConvTopology::dense(1, 9, 5);
  std::vector<Tensor> gp, dp;
  Tensor real, offset = from_indices({0});
  Adam gopt, dopt;

  static Tensor param(const Topology& t, uint32_t seed) {
    return (random_tensor({t->cout(), t->cin(), t->ksize}, seed, 0.05, 0.5) * 0.5)
        .detach()
        .clone()
        .set_requires_grad(true);
  }
  static Tensor bias(int64_t n, uint32_t seed) {
    return (random_tensor({n}, seed) * 0.1).detach().clone().set_requires_grad(true);
  }

  MiniGan() {
    gp = {param(g1, 1), bias(g1->cout(), 2), param(g2, 3), bias(g2->cout(), 4)};
    dp = {param(d1, 5), bias(d1->cout(), 6), param(d2, 7), bias(d2->cout(), 8), param(head, 9), bias(1, 10)};
    real = random_tensor({6 * segs->total}, 11);
    gopt = Adam(gp, {1e-3, 0.9, 0.999, 1e-8});
    dopt = Adam(dp, {1e-3, 0.9, 0.999, 1e-8});
  }
  std::vector<ops::CriticLayer> critic() const {
    return {{dp[0], dp[1], d1}, {dp[2], dp[3], d2}, {dp[4], dp[5], head}};
  }
  Tensor generate() {
    Tensor z = ops::random_normal({6 * segs->total}, 1337, 1, offset, DType::F64);
    ops::advance_offset(offset, z.numel());
    Tensor h = ops::skeleton_conv(z, gp[0], gp[1], g1, segs, 0.2);
    return ops::add(ops::skeleton_conv(h, gp[2], gp[3], g2, segs), z);
  }
  void step() {
    // Critic step.
    Tensor fake = generate().detach();
    Tensor alpha = ops::random_uniform({1}, 1337, 2, offset, DType::F64);
    ops::advance_offset(offset, 1);
    Tensor xt = ops::add(ops::mul(real, alpha), ops::mul(fake, ops::rsub(1.0, alpha)));
    auto layers = critic();
    Tensor ld = ops::add(ops::sub(ops::mean(ops::critic_forward(fake, layers, 0.2, segs)),
                                  ops::mean(ops::critic_forward(real, layers, 0.2, segs))),
                         ops::critic_gradient_penalty(xt, layers, 0.2, segs, {0.5, 0.5}));
    dopt.zero_grad();
    ld.backward();
    dopt.step();
    // Generator step.
    Tensor lg = ops::neg(ops::mean(ops::critic_forward(generate(), critic(), 0.2, segs)));
    gopt.zero_grad();
    lg.backward();
    gopt.step();
    dopt.zero_grad();
  }
};

std::vector<Tensor> run_steps(int threads, int steps) {
  const int prev = omp_get_max_threads();
  omp_set_num_threads(threads);
  MiniGan gan;
  for (int i = 0; i < steps; ++i) gan.step();
  omp_set_num_threads(prev);
  std::vector<Tensor> all = gan.gp;
  all.insert(all.end(), gan.dp.begin(), gan.dp.end());
  return all;
}

}  // namespace

TEST_CASE("training step: identical bits on 1, 2 and 3 threads", "[determinism]") {
  auto a = run_steps(1, 3), b = run_steps(2, 3), c = run_steps(3, 3);
  for (size_t i = 0; i < a.size(); ++i) {
    INFO("parameter " << i);
    CHECK(same_bits(a[i], b[i]));
    CHECK(same_bits(a[i], c[i]));
  }
  // And the step did move the parameters.
  MiniGan fresh;
  CHECK_FALSE(same_bits(a[0], fresh.gp[0]));
}

TEST_CASE("training step: no new system allocations after warm-up", "[allocator]") {
  MiniGan gan;
  gan.step();
  gan.step();
  const AllocatorStats before = allocator_stats(Device::CPU);
  for (int i = 0; i < 3; ++i) gan.step();
  const AllocatorStats after = allocator_stats(Device::CPU);
  CHECK(after.system_allocs == before.system_allocs);
  CHECK(after.pool_hits > before.pool_hits);
}

TEST_CASE("SKELBLEND_CHECK_NUMERICS: the first op producing NaN throws, naming it", "[ops]") {
  const bool prev = check_numerics_enabled();
  set_check_numerics(true);
  Tensor x = from_vector({-1.0, 4.0}, {2}, DType::F64);
  CHECK_THROWS_WITH(ops::sqrt(x), Catch::Contains("[sqrt] produced 1 NaN/Inf") && Catch::Contains("float64[2]"));
  CHECK_NOTHROW(ops::sqrt(ops::abs(x)));
  set_check_numerics(false);
  CHECK_NOTHROW(ops::sqrt(x));
  set_check_numerics(prev);
}
