// The modulate op: fused vs composite for every normalisation and SPADE/FiLM, gradchecks (first order
// through the fused kernel, second order through the composite fallback), given statistics.
#include "support/gradcheck.h"
#include "support/matchers.h"

using namespace sb;
using namespace sb::test;
using kern::NormKind;

TEST_CASE("modulate: fused equals composite for every norm and form", "[ops]") {
  Segs s = make_segments({3, 7, 5});
  const int64_t C = 4;
  Tensor h = random_tensor({C * s->total}, 1), g = random_tensor({C * s->total}, 2),
         b = random_tensor({C * s->total}, 3);
  for (auto norm : {NormKind::None, NormKind::Instance, NormKind::Batch})
    for (bool one_plus : {true, false}) {
      ops::ModulateOptions o;
      o.norm = norm;
      o.one_plus = one_plus;
      CHECK_THAT(ops::modulate(h, g, b, s, o).to_vector(),
                 AllClose(ops::modulate_composite(h, g, b, s, o), 1e-12, 1e-12));
    }
}

TEST_CASE("modulate: gradcheck for every norm", "[gradcheck]") {
  Segs s = make_segments({3, 5});
  const int64_t C = 3;
  for (auto norm : {NormKind::None, NormKind::Instance, NormKind::Batch}) {
    ops::ModulateOptions o;
    o.norm = norm;
    check_gradients(
        [s, o](auto& v) { return ops::modulate(v[0], v[1], v[2], s, o); },
        {random_tensor({C * s->total}, 1), random_tensor({C * s->total}, 2), random_tensor({C * s->total}, 3)});
  }
  ops::ModulateOptions film;
  film.one_plus = false;
  film.norm = NormKind::Instance;
  check_gradients(
      [s, film](auto& v) { return ops::modulate(v[0], v[1], v[2], s, film); },
      {random_tensor({C * s->total}, 4), random_tensor({C * s->total}, 5), random_tensor({C * s->total}, 6)});
}

TEST_CASE("modulate: second order via the composite fallback", "[gradgrad]") {
  Segs s = make_segments({3, 4});
  ops::ModulateOptions o;
  o.norm = NormKind::Instance;
  check_second_order([s, o](auto& v) { return ops::modulate(v[0], v[1], v[2], s, o); },
                     {random_tensor({2 * 7}, 1), random_tensor({2 * 7}, 2), random_tensor({2 * 7}, 3)});
}

TEST_CASE("modulate: batch norm with given (running) statistics", "[gradcheck]") {
  Segs s = make_segments({4, 6});
  const int64_t C = 3;
  Tensor h = random_tensor({C * s->total}, 1);
  auto [m, r] = ops::batch_statistics(h, s, 1e-5);
  ops::ModulateOptions train, infer;
  train.norm = infer.norm = NormKind::Batch;
  infer.given_mean = m;
  infer.given_rstd = r;
  Tensor g = random_tensor({C * s->total}, 2), b = random_tensor({C * s->total}, 3);
  CHECK_THAT(ops::modulate(h, g, b, s, infer).to_vector(), AllClose(ops::modulate(h, g, b, s, train), 1e-10, 1e-12));
  check_gradients([s, infer](auto& v) { return ops::modulate(v[0], v[1], v[2], s, infer); }, {h, g, b});
}
