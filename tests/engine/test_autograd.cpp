// The autograd engine itself: grad() vs backward(), accumulation, no_grad, detach, unused inputs,
// create_graph producing differentiable gradients, gradients w.r.t. intermediate tensors.
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

TEST_CASE("autograd: backward accumulates into leaves", "[autograd]") {
  Tensor x = from_vector({1, 2, 3}, {3}, DType::F64);
  x.set_requires_grad(true);
  Tensor y = ops::sum(ops::square(x));
  y.backward();
  CHECK_THAT(x.grad().to_vector(), AllClose({2, 4, 6}));
  ops::sum(x).backward();
  CHECK_THAT(x.grad().to_vector(), AllClose({3, 5, 7}));
  x.zero_grad();
  CHECK_FALSE(x.grad().defined());
}

TEST_CASE("autograd: grad of an intermediate, unused inputs, shared subgraphs", "[autograd]") {
  Tensor x = from_vector({1, 2}, {2}, DType::F64).set_requires_grad(true);
  Tensor u = from_vector({5, 5}, {2}, DType::F64).set_requires_grad(true);
  Tensor h = ops::mul(x, 3.0);
  Tensor y = ops::sum(ops::mul(h, h));  // h used twice through one node
  auto g = grad({y}, {h, x, u}, {}, false, true);
  CHECK_THAT(g[0].to_vector(), AllClose({6, 12}));
  CHECK_THAT(g[1].to_vector(), AllClose({18, 36}));
  CHECK_FALSE(g[2].defined());
  auto g2 = grad({y}, {u});
  CHECK_THAT(g2[0].to_vector(), AllClose({0, 0}));
}

TEST_CASE("autograd: no_grad and detach record nothing", "[autograd]") {
  Tensor x = ones({2}, DType::F64).set_requires_grad(true);
  {
    NoGradGuard ng;
    Tensor y = ops::mul(x, 2.0);
    CHECK_FALSE(y.requires_grad());
  }
  Tensor d = ops::mul(x, 2.0).detach();
  CHECK_FALSE(d.requires_grad());
  CHECK(d.is_leaf());
}

TEST_CASE("autograd: create_graph gives differentiable gradients (x^3)'' = 6x", "[autograd][gradgrad]") {
  Tensor x = from_vector({2.0}, {1}, DType::F64).set_requires_grad(true);
  Tensor y = ops::sum(ops::pow(x, 3.0));
  Tensor g = grad({y}, {x}, {}, true)[0];
  CHECK_THAT(g.to_vector(), AllClose({12}));
  Tensor gg = grad({ops::sum(g)}, {x})[0];
  CHECK_THAT(gg.to_vector(), AllClose({12}));
}

TEST_CASE("autograd: multiple outputs with grad_outputs", "[autograd]") {
  Tensor x = from_vector({1, 2}, {2}, DType::F64).set_requires_grad(true);
  Tensor a = ops::mul(x, 2.0), b = ops::square(x);
  auto g = grad({a, b}, {x}, {from_vector({1, 1}, {2}, DType::F64), from_vector({1, 0}, {2}, DType::F64)});
  CHECK_THAT(g[0].to_vector(), AllClose({4, 2}));
  CHECK_THROWS_WITH(grad({a}, {x}), Catch::Contains("grad_output is needed"));
}
