// The optimizer's multi-tensor step (engine/adam.h: one adam_update_multi per group) against its
// per-tensor reference (Adam::set_per_tensor): two groups of parameters of ragged sizes, a masked conv
// weight (element runs), a parameter without a gradient, float and double, three steps — parameters and
// moments bit for bit; a moment replaced by a fresh tensor between steps rebuilds the table (still the
// same bits); a parameter listed twice falls back to the per-tensor update (it is stepped twice, as
// there).
#include <catch2/catch.hpp>

#include <cstring>
#include <vector>

#include "engine/adam.h"
#include "engine/autograd.h"
#include "engine/conv_topology.h"
#include "engine/ops.h"
#include "support/kernel_test.h"

using namespace sb;

namespace {

Tensor random_param(const Shape& shape, unsigned seed, DType dt) {
  int64_t n = 1;
  for (auto d : shape) n *= d;
  return from_vector(test::random_vec<double>(static_cast<size_t>(n), seed), shape, dt).set_requires_grad(true);
}

bool same(const Tensor& a, const Tensor& b) {
  return a.numel() == b.numel() && a.dtype() == b.dtype() &&
         std::memcmp(a.contiguous().raw_data(), b.contiguous().raw_data(),
                     static_cast<size_t>(a.numel()) * dtype_size(a.dtype())) == 0;
}

// Parameters of two optimizers built alike (copies of the same values), each with its gradients.
struct Twin {
  std::vector<Tensor> a, b;
  void add(const Tensor& p) {
    a.push_back(p);
    b.push_back(p.clone().detach().set_requires_grad(true));
  }
};

void check_same_state(const Adam& x, const Adam& y) {
  REQUIRE(x.groups().size() == y.groups().size());
  for (size_t gi = 0; gi < x.groups().size(); ++gi) {
    const auto &gx = x.groups()[gi], &gy = y.groups()[gi];
    for (size_t i = 0; i < gx.params.size(); ++i) {
      INFO("group " << gi << " parameter " << i << " " << gx.params[i].describe());
      CHECK(same(gx.params[i], gy.params[i]));
      CHECK(same(gx.m[i], gy.m[i]));
      CHECK(same(gx.v[i], gy.v[i]));
    }
  }
}

template <class T>
void multi_equals_per_tensor(DType dt) {
  // A chain of 6 entities, 3 output and 2 input channels each: a masked (18, 12, 5) conv weight.
  std::vector<std::vector<int>> nb(6);
  for (int e = 0; e < 6; ++e)
    for (int j = e - 1; j <= e + 1; ++j)
      if (j >= 0 && j < 6) nb[static_cast<size_t>(e)].push_back(j);
  const Topology topo = ConvTopology::from_neighbours(nb, 6, 3, 2, 5);
  const Tensor mask = topo->mask(dt);
  Twin g1, g2;
  {
    NoGradGuard ng;
    g1.add(ops::mul(random_param({18, 12, 5}, 1, dt), mask).detach().set_requires_grad(true));
  }
  g1.add(random_param({1}, 2, dt));
  g1.add(random_param({3, 7}, 3, dt));
  g1.add(random_param({40000}, 4, dt));  // several work items
  g2.add(random_param({5}, 5, dt));      // no gradient, ever
  g2.add(random_param({2049}, 6, dt));
  Adam multi(g1.a, {1e-2, 0.9, 0.999, 1e-8}), each(g1.b, {1e-2, 0.9, 0.999, 1e-8});
  multi.add_param_group(g2.a, {3e-3, 0.5, 0.99, 1e-6});
  each.add_param_group(g2.b, {3e-3, 0.5, 0.99, 1e-6});
  multi.set_mask(g1.a[0], *topo);
  each.set_mask(g1.b[0], *topo);
  each.set_per_tensor(true);
  for (unsigned step = 0; step < 3; ++step) {
    unsigned seed = 100 + 10 * step;
    for (Twin* tw : {&g1, &g2})
      for (size_t i = 0; i < tw->a.size(); ++i, ++seed) {
        if (tw == &g2 && i == 0) continue;
        NoGradGuard ng;
        Tensor g = random_param(tw->a[i].shape(), seed, dt).detach();
        if (tw == &g1 && i == 0) g = ops::mul(g, mask);  // zero outside the mask, as the conv gradients are
        tw->a[i].set_grad(g);
        tw->b[i].set_grad(g.clone());
      }
    if (step == 2) {
      // Fresh moment tensors (same values) between steps: the table must follow them.
      for (Adam* o : {&multi, &each}) o->groups()[0].m[2] = o->groups()[0].m[2].clone();
    }
    multi.step();
    each.step();
  }
  check_same_state(multi, each);
  CHECK(same(g2.a[0], random_param({5}, 5, dt)));  // never had a gradient: untouched
}

}  // namespace

TEST_CASE("adam multi-tensor step: the per-tensor update's bits, two groups, masks and missing gradients", "[ops]") {
  for (int threads : {1, 3}) {
    INFO(threads << " thread(s)");
    test::with_threads(threads, [] {
      multi_equals_per_tensor<float>(DType::F32);
      multi_equals_per_tensor<double>(DType::F64);
    });
  }
}

TEST_CASE("adam multi-tensor step: a parameter listed twice is stepped twice, as per tensor", "[ops]") {
  Tensor p = random_param({9}, 7, DType::F32), q = p.clone().detach().set_requires_grad(true);
  Adam multi({p, p}, {0.1, 0.9, 0.999, 1e-8}), each({q, q}, {0.1, 0.9, 0.999, 1e-8});
  each.set_per_tensor(true);
  p.set_grad(random_param({9}, 8, DType::F32).detach());
  q.set_grad(p.grad().clone());
  multi.step();
  each.step();
  check_same_state(multi, each);
  CHECK_FALSE(same(p, random_param({9}, 7, DType::F32)));
}
