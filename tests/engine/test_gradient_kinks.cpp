// Gradients exactly at leaky_relu's kink (issue 8: a mutated mask `x >= 0` survived every other test,
// since random inputs never hit 0). The convention, the same as PyTorch's, is pinned here: the derivative
// is 1 for x > 0 and the slope for x <= 0, -0 included — for the elementwise op, the fused skeleton conv
// (which reads the mask from its output) and the composite conv.
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

TEST_CASE("leaky_relu: the gradient at exactly 0 (and -0) is the slope", "[ops][kink]") {
  const double s = 0.2;
  for (DType dt : {DType::F64, DType::F32}) {
    INFO(dtype_name(dt));
    Tensor x = from_vector({0.0, -0.0, 1e-30, -1e-30, 2.0, -2.0}, {6}, dt);
    x.set_requires_grad(true);
    ops::sum(ops::leaky_relu(x, s)).backward();
    const std::vector<double> g = x.grad().to_vector();
    const double sf = dt == DType::F32 ? static_cast<double>(static_cast<float>(s)) : s;
    CHECK(g == std::vector<double>{sf, sf, 1.0, sf, 1.0, sf});
    CHECK(ops::leaky_mask(x.detach(), s).to_vector() == std::vector<double>{sf, sf, 1.0, sf, 1.0, sf});
  }
}

TEST_CASE("skeleton_conv with leaky_relu: a pre-activation of exactly 0 takes the slope", "[ops][kink]") {
  // W = 0 makes the pre-activation u = b per output channel: 0 (the kink), positive and negative. The bias
  // gradient is then phi'(b_o) * sum_t g[o, t], exactly, for the fused and the composite paths.
  const double s = 0.2;
  Topology t = ConvTopology::from_neighbours({{0, 1}, {0, 1, 2}, {1, 2}}, 3, 2, 2, 5);
  Segs sg = make_segments({3, 7});
  const std::vector<double> bias{0.0, -0.0, 0.5, -0.5, 0.0, 1e-3};
  const std::vector<double> phi{s, s, 1.0, s, s, 1.0};
  Tensor x = random_tensor({t->cin() * sg->total}, 1);
  Tensor g = random_tensor({t->cout() * sg->total}, 2);
  const std::vector<double> gv = g.to_vector();
  for (bool fused : {true, false}) {
    INFO((fused ? "fused" : "composite"));
    Tensor w = zeros({t->cout(), t->cin(), t->ksize}, DType::F64);
    Tensor b = from_vector(bias, {t->cout()}, DType::F64);
    b.set_requires_grad(true);
    Tensor y = fused ? ops::skeleton_conv(x, w, b, t, sg, s) : ops::skeleton_conv_composite(x, w, b, t, sg, s);
    ops::sum(ops::mul(y, g)).backward();
    const std::vector<double> gb = b.grad().to_vector();
    // gy is laid out per segment as (C, L): channel o of segment k starts at C * start_k + o * L_k.
    for (int64_t o = 0; o < t->cout(); ++o) {
      double sum = 0;
      for (int64_t k = 0; k < sg->count(); ++k)
        for (int64_t f = 0; f < sg->len[k]; ++f) sum += gv[t->cout() * sg->start[k] + o * sg->len[k] + f];
      INFO("channel " << o << " (b = " << bias[o] << ")");
      CHECK(gb[o] == Approx(phi[o] * sum).epsilon(1e-12));
    }
  }
}
