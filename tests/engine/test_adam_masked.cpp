// Adam over the masked-in entries of a conv weight only (Adam::set_mask, kernels/adam.h
// adam_update_runs): bit-identical parameters and moments to the dense update when the gradient is zero
// outside the mask (what the skeleton-conv weight gradients guarantee), on 1 and 3 threads, float and
// double, with a parameter large enough to split into several parallel chunks; entries outside the mask
// are really skipped; a weight of the wrong shape is refused.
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

Topology skeleton_topology(int64_t entities, int64_t cout_per, int64_t cin_per) {
  // A chain: entity e reads e-1, e, e+1 (so runs merge across neighbours, and rows start at entity 0).
  std::vector<std::vector<int>> nb(static_cast<size_t>(entities));
  for (int e = 0; e < static_cast<int>(entities); ++e)
    for (int j = e - 1; j <= e + 1; ++j)
      if (j >= 0 && j < entities) nb[static_cast<size_t>(e)].push_back(j);
  return ConvTopology::from_neighbours(nb, entities, cout_per, cin_per, 5);
}

template <class T>
std::vector<T> values(const Tensor& t) {
  std::vector<T> v(static_cast<size_t>(t.numel()));
  std::memcpy(v.data(), t.contiguous().raw_data(), v.size() * sizeof(T));
  return v;
}

// Three steps of a dense and a masked Adam on the same start; returns whether p, m and v agree bit for bit.
template <class T>
bool masked_equals_dense(const ConvTopology& topo, DType dt, int threads) {
  const int64_t n = topo.cout() * topo.cin() * topo.ksize;
  const Tensor mask = topo.mask(dt);
  auto masked_random = [&](unsigned seed) {
    NoGradGuard ng;
    Tensor r =
        from_vector(test::random_vec<double>(static_cast<size_t>(n), seed), {topo.cout(), topo.cin(), topo.ksize}, dt);
    return ops::mul(r, mask);  // exact zeros outside the mask, like the initial weights and the weight gradients
  };
  Tensor pd = masked_random(1).set_requires_grad(true), pm = pd.clone().detach().set_requires_grad(true);
  Adam dense({pd}, {1e-2, 0.9, 0.999, 1e-8}), sparse({pm}, {1e-2, 0.9, 0.999, 1e-8});
  sparse.set_mask(pm, topo);
  bool same = true;
  test::with_threads(threads, [&] {
    for (unsigned step = 0; step < 3; ++step) {
      Tensor g = masked_random(10 + step);
      pd.set_grad(g);
      pm.set_grad(g.clone());
      dense.step();
      sparse.step();
    }
    same = test::same_bits(values<T>(pd), values<T>(pm)) &&
           test::same_bits(values<T>(dense.groups()[0].m[0]), values<T>(sparse.groups()[0].m[0])) &&
           test::same_bits(values<T>(dense.groups()[0].v[0]), values<T>(sparse.groups()[0].v[0]));
  });
  return same;
}

}  // namespace

TEST_CASE("adam set_mask: the masked update gives the dense update's bits", "[ops]") {
  const Topology small = skeleton_topology(4, 3, 2);
  const Topology large = skeleton_topology(29, 9, 9);  // 261 x 261 x 5: several chunks of runs
  for (int threads : {1, 3}) {
    INFO(threads << " thread(s)");
    CHECK(masked_equals_dense<float>(*small, DType::F32, threads));
    CHECK(masked_equals_dense<double>(*small, DType::F64, threads));
    CHECK(masked_equals_dense<float>(*large, DType::F32, threads));
  }
}

TEST_CASE("adam set_mask: entries outside the mask are not visited, wrong shapes are refused", "[ops]") {
  const Topology topo = skeleton_topology(3, 2, 1);  // entity 0 reads 0, 1; entity 2 reads 1, 2
  const int64_t n = topo->cout() * topo->cin() * topo->ksize;
  Tensor p = from_vector(std::vector<double>(static_cast<size_t>(n), 1.0), {topo->cout(), topo->cin(), 5}, DType::F32)
                 .set_requires_grad(true);
  Adam opt({p}, {0.1, 0.9, 0.999, 1e-8});
  opt.set_mask(p, *topo);
  // A gradient that is non-zero everywhere (breaking the promise on purpose): only masked-in entries move.
  p.set_grad(from_vector(std::vector<double>(static_cast<size_t>(n), 0.5), {topo->cout(), topo->cin(), 5}, DType::F32));
  opt.step();
  const std::vector<double> after = p.to_vector(), mask = topo->mask(DType::F32).to_vector();
  for (size_t i = 0; i < after.size(); ++i) {
    INFO("entry " << i);
    CHECK((mask[i] == 1.0 ? after[i] < 1.0 : after[i] == 1.0));
  }
  Tensor wrong = from_vector(std::vector<double>(6, 0.0), {2, 3}, DType::F32).set_requires_grad(true);
  CHECK_THROWS_WITH(opt.set_mask(wrong, *topo), Catch::Contains("[adam] set_mask expected a (6, 3, 5) conv weight"));
}
