// Skeleton-conv layers and stacks (model/net/layers.h).
#include "model/net/layers.h"

#include <cmath>

namespace sb::model {

namespace {

// U(-1,1) * bound per output row, rows of entity e scaled by 1/sqrt(f_e); masked entries zeroed.
Tensor init_weight(const ConvTopology& t, InitStreams& init, DType dtype) {
  const int64_t cout = t.cout(), cin = t.cin(), K = t.ksize;
  Tensor off = from_indices({0});
  std::vector<double> u = ops::random_uniform({cout * cin * K}, init.seed, init.take(), off, DType::F64).to_vector();
  Tensor mask = t.mask(DType::F64);
  std::vector<double> m = mask.to_vector();
  std::vector<double> w(u.size());
  for (int64_t e = 0; e < t.entities_out; ++e) {
    const int64_t nb = t.nbr_ptr[e + 1] - t.nbr_ptr[e];
    const double bound = 1.0 / std::sqrt(static_cast<double>(nb * t.cin_per * K));
    for (int64_t o = e * t.cout_per; o < (e + 1) * t.cout_per; ++o)
      for (int64_t i = 0; i < cin * K; ++i) {
        const size_t idx = static_cast<size_t>(o * cin * K + i);
        w[idx] = m[idx] * (2.0 * u[idx] - 1.0) * bound;
      }
  }
  return from_vector(w, {cout, cin, K}, dtype);
}

Tensor init_bias(const ConvTopology& t, InitStreams& init, DType dtype) {
  Tensor off = from_indices({0});
  std::vector<double> u = ops::random_uniform({t.cout()}, init.seed, init.take(), off, DType::F64).to_vector();
  std::vector<double> b(u.size());
  for (int64_t e = 0; e < t.entities_out; ++e) {
    const int64_t nb = t.nbr_ptr[e + 1] - t.nbr_ptr[e];
    const double bound = 1.0 / std::sqrt(static_cast<double>(nb * t.cin_per * t.ksize));
    for (int64_t o = e * t.cout_per; o < (e + 1) * t.cout_per; ++o) b[o] = (2.0 * u[o] - 1.0) * bound;
  }
  return from_vector(b, {t.cout()}, dtype);
}

}  // namespace

ConvLayer::ConvLayer(Topology t, InitStreams& init, DType dtype) : topo(std::move(t)) {
  NoGradGuard ng;
  w = init_weight(*topo, init, dtype);
  b = init_bias(*topo, init, dtype);
  w.set_requires_grad(true);
  b.set_requires_grad(true);
}

Tensor ConvLayer::forward(const Tensor& x, const Segs& segs, std::optional<double> act) const {
  return ops::skeleton_conv(x, w, b, topo, segs, act);
}

ConvStack::ConvStack(const std::vector<Topology>& topologies, InitStreams& init, DType dtype) {
  SB_CHECK(!topologies.empty(), "[model] a conv stack needs at least one layer");
  for (auto& t : topologies) layers.emplace_back(t, init, dtype);
}

Tensor ConvStack::forward(const Tensor& x, const Segs& segs) const {
  Tensor a = x;
  for (size_t l = 0; l < layers.size(); ++l) {
    const bool last = l + 1 == layers.size();
    a = layers[l].forward(a, segs, last ? std::nullopt : std::optional<double>(kLeakySlope));
  }
  return a;
}

std::vector<Tensor> ConvStack::parameters() const {
  std::vector<Tensor> p;
  for (auto& l : layers) {
    p.push_back(l.w);
    p.push_back(l.b);
  }
  return p;
}

std::vector<ops::CriticLayer> ConvStack::as_critic() const {
  std::vector<ops::CriticLayer> c;
  for (auto& l : layers) c.push_back({l.w, l.b, l.topo});
  return c;
}

}  // namespace sb::model
