// Adam::add_gradient_term (engine/adam.h): a gradient given in two terms updates a parameter to the bits of
// the gradient set to their sum (add), through the multi-tensor update (the second term as
// adam_update_multi's g2) and the per-tensor one, including a masked conv weight and a parameter with the
// second term only; step() and zero_grad() clear the terms; a term for a tensor that is no parameter,
// a mismatched term and a second term given twice are refused with a message naming Adam.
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

template <class T>
std::vector<T> values(const Tensor& t) {
  std::vector<T> v(static_cast<size_t>(t.numel()));
  std::memcpy(v.data(), t.contiguous().raw_data(), v.size() * sizeof(T));
  return v;
}

Tensor random_tensor(const Shape& shape, unsigned seed, DType dt) {
  NoGradGuard ng;
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return from_vector(test::random_vec<double>(static_cast<size_t>(n), seed), shape, dt);
}

// Three parameters: a masked conv weight (runs on the CPU), a vector with both terms, one with only the
// second term. `terms`: through add_gradient_term; else the gradient set to add(first, second).
template <class T>
std::vector<std::vector<T>> train(DType dt, bool terms, bool per_tensor) {
  std::vector<std::vector<int>> nb = {{0, 1}, {0, 1, 2}, {1, 2}};
  const auto shared_topo = ConvTopology::from_neighbours(nb, 3, 2, 2, 5);
  const ConvTopology& topo = *shared_topo;
  const Tensor mask = topo.mask(dt);
  Tensor w = ops::mul(random_tensor({topo.cout(), topo.cin(), topo.ksize}, 1, dt), mask).set_requires_grad(true);
  Tensor b = random_tensor({40000}, 2, dt).set_requires_grad(true);  // several parallel chunks
  Tensor c = random_tensor({7}, 3, dt).set_requires_grad(true);
  Adam opt({w, b, c}, {1e-2, 0.9, 0.999, 1e-8});
  opt.set_mask(w, topo);
  opt.set_per_tensor(per_tensor);
  for (unsigned step = 0; step < 3; ++step) {
    NoGradGuard ng;
    const Tensor w1 = ops::mul(random_tensor(w.shape(), 10 + step, dt), mask);
    const Tensor w2 = ops::mul(random_tensor(w.shape(), 20 + step, dt), mask);
    const Tensor b1 = random_tensor(b.shape(), 30 + step, dt), b2 = random_tensor(b.shape(), 40 + step, dt);
    const Tensor c2 = random_tensor(c.shape(), 50 + step, dt);
    if (terms) {
      w.set_grad(w1);
      opt.add_gradient_term(w, w2);
      b.set_grad(b1);
      opt.add_gradient_term(b, b2);
      opt.add_gradient_term(c, c2);
    } else {
      w.set_grad(ops::add(w1, w2));
      b.set_grad(ops::add(b1, b2));
      c.set_grad(c2);
    }
    opt.step();
    opt.zero_grad();
  }
  std::vector<std::vector<T>> out;
  for (size_t i = 0; i < 3; ++i) {
    const auto& g = opt.groups()[0];
    out.insert(out.end(), {values<T>(g.params[i]), values<T>(g.m[i]), values<T>(g.v[i])});
  }
  return out;
}

}  // namespace

TEST_CASE("adam gradient terms: two terms update to the bits of their sum, multi-tensor and per tensor",
          "[engine][adam]") {
  for (bool per_tensor : {false, true}) {
    INFO((per_tensor ? "per tensor" : "multi-tensor"));
    const auto f_sum = train<float>(DType::F32, false, per_tensor),
               f_terms = train<float>(DType::F32, true, per_tensor);
    REQUIRE(f_sum.size() == f_terms.size());
    for (size_t i = 0; i < f_sum.size(); ++i) CHECK(test::same_bits(f_sum[i], f_terms[i]));
    const auto d_sum = train<double>(DType::F64, false, per_tensor),
               d_terms = train<double>(DType::F64, true, per_tensor);
    for (size_t i = 0; i < d_sum.size(); ++i) CHECK(test::same_bits(d_sum[i], d_terms[i]));
  }
}

TEST_CASE("adam gradient terms: cleared by step and zero_grad, refused for strangers, mismatches and twice",
          "[engine][adam]") {
  Tensor p = random_tensor({5}, 1, DType::F32).set_requires_grad(true);
  Tensor q = random_tensor({5}, 2, DType::F32).set_requires_grad(true);
  const Tensor start = p.clone();
  Adam opt({p}, {1e-2, 0.9, 0.999, 1e-8});
  opt.add_gradient_term(p, random_tensor({5}, 3, DType::F32));
  opt.zero_grad();
  opt.step();  // nothing left to apply
  CHECK(test::same_bits(values<float>(p), values<float>(start)));
  opt.add_gradient_term(p, random_tensor({5}, 3, DType::F32));
  opt.step();
  const auto once = values<float>(p);
  CHECK_FALSE(test::same_bits(once, values<float>(start)));
  opt.step();  // the term went with the first step: the second has no gradient
  CHECK(test::same_bits(values<float>(p), once));
  CHECK_THROWS_WITH(opt.add_gradient_term(q, random_tensor({5}, 4, DType::F32)),
                    Catch::StartsWith("[adam] add_gradient_term"));
  CHECK_THROWS_WITH(opt.add_gradient_term(p, random_tensor({4}, 4, DType::F32)),
                    Catch::StartsWith("[adam] a gradient term"));
  opt.add_gradient_term(p, random_tensor({5}, 4, DType::F32));
  CHECK_THROWS_WITH(opt.add_gradient_term(p, random_tensor({5}, 5, DType::F32)), Catch::StartsWith("[adam] parameter"));
}
