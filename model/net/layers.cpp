// Skeleton-conv layers and stacks (model/net/layers.h).
#include "model/net/layers.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "kernels/parallel.h"
#include "kernels/philox_core.h"

namespace sb::model {

namespace {

// U(-1,1) * bound per output row, rows of entity e scaled by 1/sqrt(f_e); masked entries zeroed. Entry i
// of the dense (cout, cin, k) storage takes the stream's Philox uniform number i (what ops::random_uniform
// draws from offset 0), computed in double and rounded once, for the entries the mask keeps only: a
// paper-preset model's dense storage is tens of millions of entries, most of them masked, and the start of
// every training waited on drawing them all. (The model file stores the kept entries alone, and no kernel
// reads the others.) Rows in parallel: each value depends on its own index only.
template <class T>
void fill_masked_weights(const ConvTopology& t, const kern::philox::Key2& key, T* w) {
  const int64_t cin = t.cin(), K = t.ksize, row = cin * K;
  kern::parallel_for(
      t.cout(),
      [&](int64_t o) {
        const int64_t e = o / t.cout_per;
        const int64_t nb = t.nbr_ptr[e + 1] - t.nbr_ptr[e];
        const double bound = 1.0 / std::sqrt(static_cast<double>(nb * t.cin_per * K));
        T* wo = w + o * row;
        std::fill(wo, wo + row, T(0));
        for (int32_t p = t.nbr_ptr[e]; p < t.nbr_ptr[e + 1]; ++p)
          for (int64_t i = t.nbr_idx[p] * t.cin_per * K, end = i + t.cin_per * K; i < end; ++i) {
            const double u = kern::philox::uniform_at<double>(static_cast<uint64_t>(o * row + i), key);
            wo[i] = static_cast<T>((2.0 * u - 1.0) * bound);
          }
      },
      16);
}

Tensor init_weight(const ConvTopology& t, InitStreams& init, DType dtype) {
  const kern::philox::Key2 key = kern::philox::make_key(init.seed, init.take());
  Tensor w = empty({t.cout(), t.cin(), t.ksize}, dtype);
  if (dtype == DType::F64) {
    fill_masked_weights(t, key, w.data<double>());
  } else {
    SB_CHECK(dtype == DType::F32, "[layers] weights are float32 or float64, got {}", dtype_name(dtype));
    fill_masked_weights(t, key, w.data<float>());
  }
  return w;
}

Tensor init_bias(const ConvTopology& t, InitStreams& init, DType dtype) {
  const kern::philox::Key2 key = kern::philox::make_key(init.seed, init.take());
  std::vector<double> b(static_cast<size_t>(t.cout()));
  for (int64_t o = 0; o < t.cout(); ++o) {
    const int64_t e = o / t.cout_per;
    const int64_t nb = t.nbr_ptr[e + 1] - t.nbr_ptr[e];
    const double bound = 1.0 / std::sqrt(static_cast<double>(nb * t.cin_per * t.ksize));
    b[o] = (2.0 * kern::philox::uniform_at<double>(static_cast<uint64_t>(o), key) - 1.0) * bound;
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
