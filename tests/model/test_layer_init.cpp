// Conv layer initialisation (model/net/layers.cpp): the weights and biases drawn entry by entry equal the
// dense formula they replace (a whole-tensor U(0,1) draw of the stream from offset 0, times the 0/1 mask,
// mapped to U(-bound, bound) per output entity), bit for bit, in float32 and float64, for a skeleton
// topology and a plain one; every masked entry is exactly +0 and no kept one is.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "engine/ops.h"
#include "model/net/layers.h"
#include "model/net/topology.h"

using namespace sb;
using namespace sb::model;

namespace {

// The dense formula: every entry drawn, the mask applied by multiplication.
std::vector<double> dense_weights(const ConvTopology& t, uint64_t seed, uint64_t stream) {
  const int64_t cout = t.cout(), cin = t.cin(), K = t.ksize;
  Tensor off = from_indices({0});
  const std::vector<double> u = ops::random_uniform({cout * cin * K}, seed, stream, off, DType::F64).to_vector();
  const std::vector<double> m = t.mask(DType::F64).to_vector();
  std::vector<double> w(u.size());
  for (int64_t o = 0; o < cout; ++o) {
    const int64_t e = o / t.cout_per, nb = t.nbr_ptr[e + 1] - t.nbr_ptr[e];
    const double bound = 1.0 / std::sqrt(static_cast<double>(nb * t.cin_per * K));
    for (int64_t i = 0; i < cin * K; ++i) {
      const size_t idx = static_cast<size_t>(o * cin * K + i);
      w[idx] = m[idx] * (2.0 * u[idx] - 1.0) * bound;
    }
  }
  return w;
}

std::vector<double> dense_bias(const ConvTopology& t, uint64_t seed, uint64_t stream) {
  Tensor off = from_indices({0});
  const std::vector<double> u = ops::random_uniform({t.cout()}, seed, stream, off, DType::F64).to_vector();
  std::vector<double> b(u.size());
  for (int64_t o = 0; o < t.cout(); ++o) {
    const int64_t e = o / t.cout_per, nb = t.nbr_ptr[e + 1] - t.nbr_ptr[e];
    b[o] = (2.0 * u[o] - 1.0) * (1.0 / std::sqrt(static_cast<double>(nb * t.cin_per * t.ksize)));
  }
  return b;
}

void check_layer(const Topology& topo, DType dtype) {
  InitStreams init;
  init.seed = 20261224;
  init.next = 7;
  const ConvLayer layer(topo, init, dtype);
  REQUIRE(init.next == 9);  // one stream for the weights, one for the bias
  const std::vector<double> w = layer.w.to_vector(), b = layer.b.to_vector();
  const std::vector<double> wd = dense_weights(*topo, 20261224, 7), bd = dense_bias(*topo, 20261224, 8);
  const std::vector<double> mask = topo->mask(DType::F64).to_vector();
  REQUIRE(w.size() == wd.size());
  REQUIRE(b.size() == bd.size());
  int64_t kept = 0, differ = 0, bad_zero = 0;
  for (size_t i = 0; i < w.size(); ++i) {
    // The oracle rounded to the layer's dtype, as the layer rounds once.
    const double want = dtype == DType::F32 ? static_cast<double>(static_cast<float>(wd[i])) : wd[i];
    if (mask[i] != 0) {
      ++kept;
      if (w[i] != want) ++differ;
      if (w[i] == 0) ++bad_zero;
    } else if (!(w[i] == 0 && !std::signbit(w[i]))) {
      ++differ;
    }
  }
  CHECK(kept == topo->masked_weights());
  CHECK(differ == 0);
  CHECK(bad_zero == 0);
  for (size_t i = 0; i < b.size(); ++i) {
    const double want = dtype == DType::F32 ? static_cast<double>(static_cast<float>(bd[i])) : bd[i];
    CHECK(b[i] == want);
  }
}

}  // namespace

TEST_CASE("layer init: entry-by-entry draws equal the dense formula, float32 and float64", "[model]") {
  TopologyOptions o;
  o.neighbour_dist = 2;
  const auto n = neighbour_lists({-1, 0, 1, 2, 0, 4, 5, 0, 7}, {3, 6}, o);
  const Topology skeleton = conv_topology(n, 3, 2, 5);
  REQUIRE(skeleton->masked_weights() < skeleton->cout() * skeleton->cin() * skeleton->ksize);
  const Topology plain = ConvTopology::dense(7, 5, 3);
  for (DType dt : {DType::F32, DType::F64}) {
    INFO(dtype_name(dt));
    check_layer(skeleton, dt);
    check_layer(plain, dt);
  }
}
