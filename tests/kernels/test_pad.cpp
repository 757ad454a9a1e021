// Kernel-level tests of reflect padding (kernels/pad.h): the SPEC §4 mirror rule, the forward and the
// gather adjoint against naive loops and scatters (bit for bit), ragged segments, error messages and
// thread determinism.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "base/check.h"
#include "kernels/pad.h"

#include "support/kernel_test.h"

using namespace sb::kern;
using namespace sb::test;

namespace {

int64_t naive_reflect(int64_t p, int64_t L, int64_t pad) {
  int64_t m = p - pad;
  if (m < 0) m = -m;
  if (m > L - 1) m = 2 * (L - 1) - m;
  return m;
}

template <class T>
std::vector<T> naive_pad(int64_t C, const Seg& in, int64_t pad, const std::vector<T>& x) {
  std::vector<T> y(C * (in.total() + 2 * pad * static_cast<int64_t>(in.len.size())));
  for (size_t k = 0; k < in.len.size(); ++k) {
    const int64_t L = in.len[k], Lp = L + 2 * pad, ystart = C * (in.start[k] + 2 * pad * int64_t(k));
    for (int64_t c = 0; c < C; ++c)
      for (int64_t p = 0; p < Lp; ++p) y[ystart + c * Lp + p] = x[C * in.start[k] + c * L + naive_reflect(p, L, pad)];
  }
  return y;
}

template <class T>
std::vector<T> naive_pad_scatter(int64_t C, const Seg& in, int64_t pad, const std::vector<T>& gy) {
  std::vector<T> gx(C * in.total(), T(0));
  for (size_t k = 0; k < in.len.size(); ++k) {
    const int64_t L = in.len[k], Lp = L + 2 * pad, ystart = C * (in.start[k] + 2 * pad * int64_t(k));
    for (int64_t c = 0; c < C; ++c)
      for (int64_t p = 0; p < Lp; ++p)
        gx[C * in.start[k] + c * L + naive_reflect(p, L, pad)] += gy[ystart + c * Lp + p];
  }
  return gx;
}

template <class T>
std::vector<T> pad_fwd(int64_t C, const Seg& in, int64_t pad, const std::vector<T>& x) {
  std::vector<T> y(C * (in.total() + 2 * pad * int64_t(in.len.size())), T(-7));
  reflect_pad_forward<T>(C, in.view(), pad, x.data(), y.data());
  return y;
}
template <class T>
std::vector<T> pad_adj(int64_t C, const Seg& in, int64_t pad, const std::vector<T>& gy) {
  std::vector<T> gx(C * in.total(), T(-7));
  reflect_pad_adjoint<T>(C, in.view(), pad, gy.data(), gx.data());
  return gx;
}

}  // namespace

// ---- reflect padding ------------------------------------------------------------------------------------

TEST_CASE("reflect_pad: SPEC mirror rule at length 3 with pad 2", "[kernels]") {
  const std::vector<double> x = {1, 2, 3, 10, 20, 30};  // C = 2, L = 3
  const auto y = pad_fwd(2, Seg({3}), 2, x);
  // x[-2] = x[2], x[-1] = x[1], x[L] = x[L-2], x[L+1] = x[L-3]
  const std::vector<double> want = {3, 2, 1, 2, 3, 2, 1, 30, 20, 10, 20, 30, 20, 10};
  CHECK(y == want);
  // Adjoint of all-ones counts how often each frame is copied: x0 twice, x1 three times, x2 twice.
  const auto g = pad_adj(2, Seg({3}), 2, std::vector<double>(14, 1.0));
  CHECK(g == std::vector<double>{2, 3, 2, 2, 3, 2});
}

TEST_CASE("reflect_pad: forward and adjoint match naive loops, lengths 3, 4, odd, ragged", "[kernels]") {
  struct Case {
    std::vector<int64_t> len;
    int64_t pad;
  };
  const std::vector<Case> cases = {{{3}, 2},        {{4}, 2},   {{5}, 2}, {{7}, 2}, {{9}, 3},
                                   {{2}, 1},        {{1}, 0},   {{6}, 0}, {{4}, 3}, {{3, 4, 5, 8, 3}, 2},
                                   {{11, 3, 7}, 1}, {{5, 9}, 4}};
  unsigned seed = 300;
  for (const auto& cs : cases) {
    const Seg in(cs.len);
    for (int64_t C : {1, 3}) {
      INFO("segments " << cs.len.size() << " first length " << cs.len[0] << " pad " << cs.pad << " C " << C);
      const auto xd = random_vec<double>(C * in.total(), seed++);
      const auto xf = random_vec<float>(C * in.total(), seed++);
      CHECK(same_bits(pad_fwd(C, in, cs.pad, xd), naive_pad(C, in, cs.pad, xd)));
      CHECK(same_bits(pad_fwd(C, in, cs.pad, xf), naive_pad(C, in, cs.pad, xf)));
      const int64_t n_out = C * (in.total() + 2 * cs.pad * int64_t(cs.len.size()));
      const auto gd = random_vec<double>(n_out, seed++);
      const auto gf = random_vec<float>(n_out, seed++);
      CHECK(same_bits(pad_adj(C, in, cs.pad, gd), naive_pad_scatter(C, in, cs.pad, gd)));
      CHECK(same_bits(pad_adj(C, in, cs.pad, gf), naive_pad_scatter(C, in, cs.pad, gf)));
      // Dot-product identity in float64.
      const auto Px = pad_fwd(C, in, cs.pad, xd);
      const auto Ptg = pad_adj(C, in, cs.pad, gd);
      CHECK(std::abs(dot(Px, gd) - dot(xd, Ptg)) <= 1e-12 * abs_dot(Px, gd));
    }
  }
}

TEST_CASE("reflect_pad: rejects segments shorter than pad + 1", "[kernels]") {
  std::vector<double> x(64), y(64);
  const Seg bad({5, 2, 4});
  CHECK_THROWS_WITH(reflect_pad_forward<double>(2, bad.view(), 2, x.data(), y.data()),
                    Catch::Contains("[reflect_pad]") && Catch::Contains("got 2"));
  CHECK_THROWS_AS(reflect_pad_adjoint<double>(2, bad.view(), 2, y.data(), x.data()), sb::Error);
  CHECK_THROWS_AS(reflect_pad_forward<double>(2, Seg({4}).view(), -1, x.data(), y.data()), sb::Error);
  CHECK_NOTHROW(reflect_pad_forward<double>(2, Seg({3}).view(), 2, x.data(), y.data()));
}

TEST_CASE("reflect_pad: bit-identical for 1, 2 and 3 threads", "[kernels]") {
  const Seg in({360, 3, 72, 97});
  const int64_t C = 29, pad = 2;
  const auto x = random_vec<float>(C * in.total(), 9);
  const auto gy = random_vec<float>(C * (in.total() + 2 * pad * 4), 10);
  std::vector<float> y1, g1;
  with_threads(1, [&] { y1 = pad_fwd(C, in, pad, x), g1 = pad_adj(C, in, pad, gy); });
  for (int t : {2, 3}) {
    std::vector<float> y, g;
    with_threads(t, [&] { y = pad_fwd(C, in, pad, x), g = pad_adj(C, in, pad, gy); });
    CHECK(same_bits(y, y1));
    CHECK(same_bits(g, g1));
  }
}
