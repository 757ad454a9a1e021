// Kernel-level tests of the id-map modulation (kernels/modulate.h, SPEC §6): the forward and its
// statistics against a naive double-precision loop, the backward against full Jacobians by central finite
// differences in float64 (every NormKind, SPADE and FiLM, computed and given statistics) on tiny ragged
// sizes, null gradient pointers, errors, and bit-identical results for 1, 2 and 3 threads.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "base/check.h"
#include "kernels/modulate.h"

#include "support/kernel_test.h"

using namespace sb::kern;

namespace {
using sb::test::random_vec;
using sb::test::same_bits;
using sb::test::Seg;
using sb::test::with_threads;

const char* norm_name(NormKind n) {
  return n == NormKind::None ? "None" : n == NormKind::Instance ? "Instance" : "Batch";
}

int64_t stats_size(NormKind n, const Seg& s, int64_t C) {
  return n == NormKind::Instance ? s.count() * C : n == NormKind::Batch ? C : 0;
}

// Naive reference in double: statistics straight from their definitions (one-pass sums over the group),
// then out = xhat (1 + gamma or gamma) + beta.
struct NaiveOut {
  std::vector<double> out, mean, rstd;
};
template <class T>
NaiveOut naive_modulate(const ModulateDesc& d, const Seg& s, const std::vector<T>& h, const std::vector<T>& g,
                        const std::vector<T>& b, const std::vector<double>* given_mean = nullptr,
                        const std::vector<double>* given_rstd = nullptr) {
  const int64_t C = d.channels;
  NaiveOut r;
  r.out.resize(h.size());
  const int64_t ns = stats_size(d.norm, s, C);
  r.mean.assign(ns, 0.0);
  r.rstd.assign(ns, 1.0);
  auto at = [&](int64_t k, int64_t c, int64_t t) { return C * s.start[k] + c * s.len[k] + t; };
  auto stat_index = [&](int64_t k, int64_t c) { return d.norm == NormKind::Instance ? k * C + c : c; };
  if (d.norm != NormKind::None) {
    if (d.use_given_stats) {
      r.mean = *given_mean;
      r.rstd = *given_rstd;
    } else {
      std::vector<double> sum(ns, 0.0), cnt(ns, 0.0), sq(ns, 0.0);
      for (int64_t k = 0; k < s.count(); ++k)
        for (int64_t c = 0; c < C; ++c)
          for (int64_t t = 0; t < s.len[k]; ++t) sum[stat_index(k, c)] += h[at(k, c, t)], cnt[stat_index(k, c)] += 1;
      for (int64_t i = 0; i < ns; ++i) r.mean[i] = sum[i] / cnt[i];
      for (int64_t k = 0; k < s.count(); ++k)
        for (int64_t c = 0; c < C; ++c)
          for (int64_t t = 0; t < s.len[k]; ++t) {
            const double dev = h[at(k, c, t)] - r.mean[stat_index(k, c)];
            sq[stat_index(k, c)] += dev * dev;
          }
      for (int64_t i = 0; i < ns; ++i) r.rstd[i] = 1.0 / std::sqrt(sq[i] / cnt[i] + d.eps);
    }
  }
  for (int64_t k = 0; k < s.count(); ++k)
    for (int64_t c = 0; c < C; ++c)
      for (int64_t t = 0; t < s.len[k]; ++t) {
        const int64_t i = at(k, c, t);
        double xhat = h[i];
        if (d.norm != NormKind::None) xhat = (xhat - r.mean[stat_index(k, c)]) * r.rstd[stat_index(k, c)];
        r.out[i] = xhat * (d.one_plus ? 1.0 + g[i] : double(g[i])) + b[i];
      }
  return r;
}

// The kernel's forward as a function of (h, gamma, beta); with given statistics they are passed through.
struct Fwd {
  std::vector<double> out, mean, rstd;
};
Fwd run_forward(const ModulateDesc& d, const Seg& s, const std::vector<double>& h, const std::vector<double>& g,
                const std::vector<double>& b, const std::vector<double>& given_mean = {},
                const std::vector<double>& given_rstd = {}) {
  Fwd f;
  f.out.assign(h.size(), -7.0);
  const int64_t ns = stats_size(d.norm, s, d.channels);
  f.mean = d.use_given_stats ? given_mean : std::vector<double>(ns, -7.0);
  f.rstd = d.use_given_stats ? given_rstd : std::vector<double>(ns, -7.0);
  modulate_forward<double>(d, s.view(), h.data(), g.data(), b.data(), f.out.data(), ns ? f.mean.data() : nullptr,
                           ns ? f.rstd.data() : nullptr);
  return f;
}

std::string describe(const ModulateDesc& d) {
  return std::string("norm ") + norm_name(d.norm) + (d.one_plus ? " SPADE" : " FiLM") +
         (d.use_given_stats ? " given-stats" : "");
}

}  // namespace

TEST_CASE("modulate_forward: matches the naive loop and its statistics, ragged segments", "[kernels]") {
  const Seg s({3, 7, 5});
  const int64_t C = 5, n = C * s.total();
  // Per-channel offsets and scales make the statistics differ from group to group.
  auto h = random_vec<double>(n, 1, -2.0, 3.0);
  const auto g = random_vec<double>(n, 2), b = random_vec<double>(n, 3);
  for (const auto& d : sb::test::modulate_descs(C)) {
    INFO(describe(d));
    const int64_t ns = stats_size(d.norm, s, C);
    const auto gm = random_vec<double>(ns, 4), gr = random_vec<double>(ns, 5, 0.5, 2.0);
    const auto got = run_forward(d, s, h, g, b, gm, gr);
    const auto want = naive_modulate(d, s, h, g, b, &gm, &gr);
    for (size_t i = 0; i < got.out.size(); ++i) REQUIRE(got.out[i] == Approx(want.out[i]).margin(1e-13).epsilon(1e-12));
    for (int64_t i = 0; i < ns; ++i) {
      REQUIRE(got.mean[i] == Approx(want.mean[i]).margin(1e-14).epsilon(1e-13));
      REQUIRE(got.rstd[i] == Approx(want.rstd[i]).epsilon(1e-13));
    }

    // float32 against the same double reference, to float accuracy.
    std::vector<float> hf(h.begin(), h.end()), gf(g.begin(), g.end()), bf(b.begin(), b.end()), of(n);
    std::vector<float> mf(gm.begin(), gm.end()), rf(gr.begin(), gr.end());
    if (!d.use_given_stats) mf.assign(ns, 0.f), rf.assign(ns, 0.f);
    modulate_forward<float>(d, s.view(), hf.data(), gf.data(), bf.data(), of.data(), ns ? mf.data() : nullptr,
                            ns ? rf.data() : nullptr);
    // With given stats the float kernel reads the float-rounded values; the reference uses the same ones.
    const std::vector<double> mr(mf.begin(), mf.end()), rr(rf.begin(), rf.end());
    const auto wantf = naive_modulate(d, s, hf, gf, bf, &mr, &rr);
    for (size_t i = 0; i < of.size(); ++i) REQUIRE(of[i] == Approx(wantf.out[i]).margin(1e-5).epsilon(1e-5));
  }
}

TEST_CASE("modulate_forward: instance norm normalises each segment and channel, batch norm each channel", "[kernels]") {
  const Seg s({4, 6, 9});
  const int64_t C = 3, n = C * s.total();
  const auto h = random_vec<double>(n, 11, -5.0, 9.0);
  const std::vector<double> zero(n, 0.0);
  ModulateDesc d;
  d.channels = C;
  d.one_plus = true;  // gamma = beta = 0: out = N(h)
  d.eps = 0.0;
  d.norm = NormKind::Instance;
  const auto inst = run_forward(d, s, h, zero, zero).out;
  for (int64_t k = 0; k < s.count(); ++k)
    for (int64_t c = 0; c < C; ++c) {
      double m = 0, v = 0;
      for (int64_t t = 0; t < s.len[k]; ++t) m += inst[C * s.start[k] + c * s.len[k] + t];
      m /= s.len[k];
      for (int64_t t = 0; t < s.len[k]; ++t) v += std::pow(inst[C * s.start[k] + c * s.len[k] + t] - m, 2);
      CHECK(std::abs(m) < 1e-14);
      CHECK(v / s.len[k] == Approx(1.0).epsilon(1e-13));
    }
  d.norm = NormKind::Batch;
  const auto bat = run_forward(d, s, h, zero, zero).out;
  for (int64_t c = 0; c < C; ++c) {
    double m = 0, v = 0;
    for (int64_t k = 0; k < s.count(); ++k)
      for (int64_t t = 0; t < s.len[k]; ++t) m += bat[C * s.start[k] + c * s.len[k] + t];
    m /= s.total();
    for (int64_t k = 0; k < s.count(); ++k)
      for (int64_t t = 0; t < s.len[k]; ++t) v += std::pow(bat[C * s.start[k] + c * s.len[k] + t] - m, 2);
    CHECK(std::abs(m) < 1e-14);
    CHECK(v / s.total() == Approx(1.0).epsilon(1e-13));
  }
}

TEST_CASE("modulate_backward: full Jacobians match central finite differences in float64", "[kernels]") {
  // Tiny ragged sizes so every Jacobian entry is checked: J_h (through the statistics), J_gamma, J_beta.
  const Seg s({3, 7, 5});
  const int64_t C = 4, n = C * s.total();
  const auto h0 = random_vec<double>(n, 21, -1.5, 2.0);
  const auto g0 = random_vec<double>(n, 22), b0 = random_vec<double>(n, 23);
  const double step = 1e-6;
  for (const auto& d : sb::test::modulate_descs(C)) {
    INFO(describe(d));
    const int64_t ns = stats_size(d.norm, s, C);
    const auto gm = random_vec<double>(ns, 24), gr = random_vec<double>(ns, 25, 0.5, 2.0);
    const auto base = run_forward(d, s, h0, g0, b0, gm, gr);
    // Rows of the Jacobians from the backward: gout = e_j.
    std::vector<double> Jh(n * n), Jg(n * n), Jb(n * n);
    for (int64_t j = 0; j < n; ++j) {
      std::vector<double> go(n, 0.0), gh(n, -7), gg(n, -7), gb(n, -7);
      go[j] = 1.0;
      modulate_backward<double>(d, s.view(), h0.data(), g0.data(), go.data(), ns ? base.mean.data() : nullptr,
                                ns ? base.rstd.data() : nullptr, gh.data(), gg.data(), gb.data());
      for (int64_t i = 0; i < n; ++i) Jh[j * n + i] = gh[i], Jg[j * n + i] = gg[i], Jb[j * n + i] = gb[i];
    }
    // Columns from central differences of the forward (given statistics stay fixed: they are inputs).
    auto check_input = [&](int which, const std::vector<double>& J) {
      for (int64_t i = 0; i < n; ++i) {
        auto hp = h0, gp = g0, bp = b0, hm = h0, gmn = g0, bm = b0;
        auto& xp = which == 0 ? hp : which == 1 ? gp : bp;
        auto& xm = which == 0 ? hm : which == 1 ? gmn : bm;
        xp[i] += step;
        xm[i] -= step;
        const auto fp = run_forward(d, s, hp, gp, bp, gm, gr).out;
        const auto fm = run_forward(d, s, hm, gmn, bm, gm, gr).out;
        for (int64_t j = 0; j < n; ++j) {
          const double fd = (fp[j] - fm[j]) / (2 * step);
          INFO("input " << which << " i " << i << " output j " << j);
          REQUIRE(J[j * n + i] == Approx(fd).margin(2e-7).epsilon(1e-6));
        }
      }
    };
    check_input(0, Jh);
    check_input(1, Jg);
    check_input(2, Jb);
  }
}

TEST_CASE("modulate_backward: random-direction check at a larger ragged shape, and null outputs", "[kernels]") {
  const Seg s({31, 3, 17, 64});
  const int64_t C = 12, n = C * s.total();
  const auto h = random_vec<double>(n, 31, -1.0, 2.0), g = random_vec<double>(n, 32), b = random_vec<double>(n, 33);
  const auto go = random_vec<double>(n, 34);
  const auto vh = random_vec<double>(n, 35), vg = random_vec<double>(n, 36), vb = random_vec<double>(n, 37);
  for (const auto& d : sb::test::modulate_descs(C)) {
    INFO(describe(d));
    const int64_t ns = stats_size(d.norm, s, C);
    const auto gm = random_vec<double>(ns, 38), gr = random_vec<double>(ns, 39, 0.5, 2.0);
    const auto base = run_forward(d, s, h, g, b, gm, gr);
    const double* M = ns ? base.mean.data() : nullptr;
    const double* R = ns ? base.rstd.data() : nullptr;
    std::vector<double> gh(n), gg(n), gb(n);
    modulate_backward<double>(d, s.view(), h.data(), g.data(), go.data(), M, R, gh.data(), gg.data(), gb.data());
    // d/de <go, f(h + e vh, g + e vg, b + e vb)> at e = 0 equals <gh, vh> + <gg, vg> + <gb, vb>.
    const double e = 1e-6;
    auto along = [&](double sgn) {
      std::vector<double> hp(n), gp(n), bp(n);
      for (int64_t i = 0; i < n; ++i)
        hp[i] = h[i] + sgn * e * vh[i], gp[i] = g[i] + sgn * e * vg[i], bp[i] = b[i] + sgn * e * vb[i];
      const auto f = run_forward(d, s, hp, gp, bp, gm, gr).out;
      double l = 0;
      for (int64_t i = 0; i < n; ++i) l += go[i] * f[i];
      return l;
    };
    const double fd = (along(1) - along(-1)) / (2 * e);
    double an = 0;
    for (int64_t i = 0; i < n; ++i) an += gh[i] * vh[i] + gg[i] * vg[i] + gb[i] * vb[i];
    CHECK(an == Approx(fd).epsilon(1e-7));

    // Any gradient pointer may be null; the others are unchanged.
    std::vector<double> gh2(n), gg2(n), gb2(n);
    modulate_backward<double>(d, s.view(), h.data(), g.data(), go.data(), M, R, gh2.data(), nullptr, nullptr);
    modulate_backward<double>(d, s.view(), h.data(), g.data(), go.data(), M, R, nullptr, gg2.data(), nullptr);
    modulate_backward<double>(d, s.view(), h.data(), g.data(), go.data(), M, R, nullptr, nullptr, gb2.data());
    CHECK(same_bits(gh2, gh));
    CHECK(same_bits(gg2, gg));
    CHECK(same_bits(gb2, gb));
  }
}

TEST_CASE("modulate: given statistics equal to the computed ones reproduce the training forward and gh", "[kernels]") {
  // use_given_stats treats mean/rstd as constants: same forward, but gh loses the statistics' terms.
  const Seg s({5, 6});
  const int64_t C = 6, n = C * s.total();
  const auto h = random_vec<double>(n, 41), g = random_vec<double>(n, 42), b = random_vec<double>(n, 43);
  const auto go = random_vec<double>(n, 44);
  for (NormKind nk : {NormKind::Instance, NormKind::Batch}) {
    INFO(norm_name(nk));
    ModulateDesc d;
    d.channels = C;
    d.norm = nk;
    const auto train = run_forward(d, s, h, g, b);
    ModulateDesc di = d;
    di.use_given_stats = true;
    const auto infer = run_forward(di, s, h, g, b, train.mean, train.rstd);
    CHECK(same_bits(infer.out, train.out));
    std::vector<double> gh_t(n), gh_i(n), gg_t(n), gg_i(n);
    modulate_backward<double>(d, s.view(), h.data(), g.data(), go.data(), train.mean.data(), train.rstd.data(),
                              gh_t.data(), gg_t.data(), nullptr);
    modulate_backward<double>(di, s.view(), h.data(), g.data(), go.data(), train.mean.data(), train.rstd.data(),
                              gh_i.data(), gg_i.data(), nullptr);
    CHECK(same_bits(gg_i, gg_t));
    // Constant statistics: gh = go (1 + gamma) rstd exactly.
    const int64_t stride = nk == NormKind::Instance ? 1 : 0;
    for (int64_t k = 0; k < s.count(); ++k)
      for (int64_t c = 0; c < C; ++c)
        for (int64_t t = 0; t < s.len[k]; ++t) {
          const int64_t i = C * s.start[k] + c * s.len[k] + t, si = stride * k * C + c;
          REQUIRE(gh_i[i] == go[i] * (1.0 + g[i]) * train.rstd[si]);
        }
    // The training gradient removes the mean direction: gh sums to zero over each normalisation group.
    for (int64_t c = 0; c < C; ++c) {
      double total = 0;
      for (int64_t k = 0; k < s.count(); ++k) {
        double seg = 0;
        for (int64_t t = 0; t < s.len[k]; ++t) seg += gh_t[C * s.start[k] + c * s.len[k] + t];
        if (nk == NormKind::Instance) CHECK(std::abs(seg) < 1e-12);
        total += seg;
      }
      CHECK(std::abs(total) < 1e-12);
    }
  }
}

TEST_CASE("modulate: rejects missing statistics and bad descriptors", "[kernels]") {
  const Seg s({3, 4});
  std::vector<double> x(2 * 7, 0.5), o(2 * 7);
  ModulateDesc d;
  d.channels = 2;
  d.norm = NormKind::Batch;
  d.use_given_stats = true;
  CHECK_THROWS_WITH(modulate_forward<double>(d, s.view(), x.data(), x.data(), x.data(), o.data(), nullptr, nullptr),
                    Catch::Contains("[modulate]"));
  d.use_given_stats = false;
  CHECK_THROWS_AS(modulate_backward<double>(d, s.view(), x.data(), x.data(), x.data(), nullptr, nullptr, o.data(),
                                            nullptr, nullptr),
                  sb::Error);
  d.norm = static_cast<NormKind>(7);
  CHECK_THROWS_AS(modulate_forward<double>(d, s.view(), x.data(), x.data(), x.data(), o.data(), nullptr, nullptr),
                  sb::Error);
  // Computed statistics may be discarded (null) in the forward.
  d.norm = NormKind::Instance;
  CHECK_NOTHROW(modulate_forward<double>(d, s.view(), x.data(), x.data(), x.data(), o.data(), nullptr, nullptr));
}

TEST_CASE("modulate: bit-identical for 1, 2 and 3 threads", "[kernels]") {
  const Seg s({360, 301, 72, 3});
  const int64_t C = 58, n = C * s.total();
  const auto h = random_vec<float>(n, 51, -1.0, 3.0), g = random_vec<float>(n, 52), b = random_vec<float>(n, 53);
  const auto go = random_vec<float>(n, 54);
  for (const auto& d0 : sb::test::modulate_descs(C)) {
    if (d0.use_given_stats) continue;  // covered: the given-stats paths are elementwise
    INFO(describe(d0));
    const int64_t ns = stats_size(d0.norm, s, C);
    auto run = [&](std::vector<float>& out, std::vector<float>& m, std::vector<float>& r, std::vector<float>& gh,
                   std::vector<float>& gg, std::vector<float>& gb) {
      out.assign(n, 0), m.assign(ns, 0), r.assign(ns, 0), gh.assign(n, 0), gg.assign(n, 0), gb.assign(n, 0);
      modulate_forward<float>(d0, s.view(), h.data(), g.data(), b.data(), out.data(), ns ? m.data() : nullptr,
                              ns ? r.data() : nullptr);
      modulate_backward<float>(d0, s.view(), h.data(), g.data(), go.data(), ns ? m.data() : nullptr,
                               ns ? r.data() : nullptr, gh.data(), gg.data(), gb.data());
    };
    std::vector<float> o1, m1, r1, gh1, gg1, gb1;
    with_threads(1, [&] { run(o1, m1, r1, gh1, gg1, gb1); });
    for (int t : {2, 3}) {
      std::vector<float> o, m, r, gh, gg, gb;
      with_threads(t, [&] { run(o, m, r, gh, gg, gb); });
      CHECK(same_bits(o, o1));
      CHECK(same_bits(m, m1));
      CHECK(same_bits(r, r1));
      CHECK(same_bits(gh, gh1));
      CHECK(same_bits(gg, gg1));
      CHECK(same_bits(gb, gb1));
    }
  }
}
