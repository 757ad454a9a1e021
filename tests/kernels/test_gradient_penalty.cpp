// Kernel-level tests of the gradient-penalty seed (kernels/gradient_penalty.h): penalty and seed against
// naive per-frame norms written straight from SPEC §7 (float64 and float32, ragged and single-frame
// segments, a zero-norm frame whose seed is exactly 0), the penalty alone giving the same bits, the
// input checks, and thread-count determinism (also covered with the conv kernels in
// tests/kernels/test_skeleton_conv.cpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "base/check.h"
#include "kernels/gradient_penalty.h"

#include "support/kernel_test.h"

using namespace sb::kern;

namespace {
using sb::test::random_vec;
using sb::test::same_bits;
using sb::test::Seg;
using sb::test::with_threads;

template <class T>
double rel_error(const std::vector<T>& got, const std::vector<double>& ref) {
  double num = 0, den = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    const double d = static_cast<double>(got[i]) - ref[i];
    num += d * d;
    den += ref[i] * ref[i];
  }
  return std::sqrt(num / (den > 0 ? den : 1.0));
}

template <class T>
double tolerance() {
  return sizeof(T) == 8 ? 1e-12 : 1e-5;
}

template <class T, class S>
std::vector<T> cast(const std::vector<S>& v) {
  return std::vector<T>(v.begin(), v.end());
}

}  // namespace

TEST_CASE("gradient_penalty_seed: penalty and seed match naive per-frame norms", "[kernels]") {
  const std::vector<std::vector<int64_t>> lengths = {{3, 7, 12}, {1}, {130, 5}};
  for (const auto& lens : lengths) {
    const Seg p(lens);
    const int64_t C = 11, total = p.total();
    // float-exact inputs, so float32 and float64 start from the same values.
    auto g = cast<double>(random_vec<float>(static_cast<size_t>(C * total), 13));
    for (int64_t c = 0; c < C; ++c) g[c * lens[0] + 0] = 0.0;  // frame 0 of segment 0 has norm 0
    const auto coef = cast<double>(random_vec<float>(lens.size(), 14, 0.5, 2.0));
    std::vector<double> ref_pen(lens.size(), 0.0), ref_seed(g.size(), 0.0);
    for (size_t k = 0; k < lens.size(); ++k) {
      const int64_t L = lens[k];
      for (int64_t t = 0; t < L; ++t) {
        double sq = 0;
        for (int64_t c = 0; c < C; ++c) sq += g[C * p.start[k] + c * L + t] * g[C * p.start[k] + c * L + t];
        const double nrm = std::sqrt(sq);
        ref_pen[k] += (nrm - 1) * (nrm - 1) / L;
        for (int64_t c = 0; c < C; ++c) {
          const size_t n = static_cast<size_t>(C * p.start[k] + c * L + t);
          ref_seed[n] = nrm > 0 ? coef[k] * (2.0 / L) * (nrm - 1) * g[n] / nrm : 0.0;
        }
      }
    }
    auto run = [&](auto tag) {
      using T = decltype(tag);
      const auto gt = cast<T>(g), ct = cast<T>(coef);
      std::vector<T> pen(lens.size(), T(-1)), seed(g.size(), T(-1));
      gradient_penalty_seed<T>(C, p.view(), gt.data(), ct.data(), false, pen.data(), seed.data());
      CHECK(rel_error(pen, ref_pen) < tolerance<T>());
      CHECK(rel_error(seed, ref_seed) < tolerance<T>());
      for (int64_t c = 0; c < C; ++c) CHECK(seed[c * lens[0]] == T(0));
      std::vector<T> pen2(lens.size(), T(-1));
      gradient_penalty_seed<T>(C, p.view(), gt.data(), nullptr, false, pen2.data(), nullptr);  // penalty only
      CHECK(same_bits(pen, pen2));
      // Weighted: coef[k] * penalty[k], one product after the division, as mul(penalty, coef).
      std::vector<T> pen_w(lens.size(), T(-1)), seed_w(g.size(), T(-1)), prod(lens.size());
      gradient_penalty_seed<T>(C, p.view(), gt.data(), ct.data(), true, pen_w.data(), seed_w.data());
      for (size_t k = 0; k < prod.size(); ++k) prod[k] = pen[k] * ct[k];
      CHECK(same_bits(pen_w, prod));
      CHECK(same_bits(seed_w, seed));
    };
    run(double{});
    run(float{});
  }
}

TEST_CASE("gradient_penalty_seed: rejects empty segments, C = 0 and a seed without coef", "[kernels]") {
  const Seg bad({3, 0}), ok({3});
  std::vector<double> g(6, 0.5), coef(2, 1.0), pen(2), seed(6);
  CHECK_THROWS_WITH(gradient_penalty_seed<double>(2, bad.view(), g.data(), coef.data(), false, pen.data(), seed.data()),
                    Catch::Contains("[skeleton_conv] gradient_penalty_seed expected non-empty segments"));
  CHECK_THROWS_WITH(gradient_penalty_seed<double>(0, ok.view(), g.data(), coef.data(), false, pen.data(), seed.data()),
                    Catch::Contains("expected C >= 1"));
  CHECK_THROWS_WITH(gradient_penalty_seed<double>(2, ok.view(), g.data(), nullptr, false, pen.data(), seed.data()),
                    Catch::Contains("expected coef when seed is requested"));
  CHECK_THROWS_WITH(gradient_penalty_seed<double>(2, ok.view(), g.data(), nullptr, true, pen.data(), nullptr),
                    Catch::Contains("expected coef for a weighted penalty"));
}

TEST_CASE("gradient_penalty_seed: bit-identical for 1, 2 and 3 threads", "[kernels]") {
  const Seg s({3, 70, 131, 64, 700});
  const int64_t C = 7;
  const auto g = random_vec<float>(static_cast<size_t>(C * s.total()), 31);
  const auto coef = random_vec<float>(static_cast<size_t>(s.count()), 32, 0.5, 2.0);
  auto run = [&](int threads) {
    std::vector<float> pen(static_cast<size_t>(s.count())), seed(g.size());
    with_threads(threads, [&] {
      gradient_penalty_seed<float>(C, s.view(), g.data(), coef.data(), true, pen.data(), seed.data());
    });
    pen.insert(pen.end(), seed.begin(), seed.end());
    return pen;
  };
  const auto one = run(1);
  CHECK(same_bits(one, run(2)));
  CHECK(same_bits(one, run(3)));
}
