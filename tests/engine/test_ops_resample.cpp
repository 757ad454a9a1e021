// Gradchecks of linear resampling and its adjoint (engine/ops_resample.cpp), ragged up- and
// down-sampling; the adjoint is the transpose.
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;

TEST_CASE("resample_linear: ragged up/down sampling and its adjoint", "[gradcheck]") {
  Segs in = make_segments({5, 3, 8}), out = make_segments({7, 4, 6});
  Tensor x = random_tensor({2 * in->total}, 1);
  check_gradients([in, out](auto& v) { return ops::resample_linear(v[0], in, out); }, {x});
  Tensor g = random_tensor({2 * out->total}, 2);
  CHECK(std::abs(dot_values(ops::resample_linear(x, in, out), g) -
                 dot_values(x, ops::resample_linear_adjoint(g, in, out))) < 1e-12);
  check_gradients([in, out](auto& v) { return ops::resample_linear_adjoint(v[0], in, out); }, {g});
  Tensor u = random_tensor({2, 3, 72}, 3);
  CHECK(ops::resample_linear(u, uniform_segments(2, 72), uniform_segments(2, 96)).shape() == Shape{2, 3, 96});
}
