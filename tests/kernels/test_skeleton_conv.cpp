// Kernel-level tests of the skeleton convolution (kernels/skeleton_conv.h, SPEC §3-4, §7): every kernel
// against straightforward dense loops written here (dense weight times an explicit 0/1 mask, explicit
// reflect padding and its adjoint), in float64 (1e-12 relative) and float32 (1e-5 relative, reference in
// double), on tiny hand-written topologies, odd and ragged segment lengths down to L = 3, ksize 5, 3
// and 1, and a dense 1x1-entity conv with one output channel; plus exact zeros outside the mask,
// bit-identical results on 1, 2 and 3 threads, and the error messages.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "base/check.h"
#include "kernels/gradient_penalty.h"
#include "kernels/skeleton_conv.h"
#include "support/kernel_test.h"

using namespace sb::kern;

namespace {

// ---- problem description --------------------------------------------------------------------------

struct Problem {
  std::string name;
  int64_t eo, ei, cpo, cpi, ksize;
  std::vector<int32_t> ptr, idx;  // neighbour lists (CSR)
  std::vector<int64_t> len, start;
  int64_t cout() const { return eo * cpo; }
  int64_t cin() const { return ei * cpi; }
  int64_t pad() const { return (ksize - 1) / 2; }
  int64_t total() const {
    int64_t t = 0;
    for (int64_t l : len) t += l;
    return t;
  }
  SkelConvGeom geom() const { return sb::test::conv_geometry(eo, ei, cpo, cpi, ksize, ptr, idx); }
  Segments segs() const {
    Segments s;
    s.count = static_cast<int64_t>(len.size());
    s.len = len.data();
    s.start = start.data();
    s.total = total();
    return s;
  }
};

// Builds a problem from a neighbour list per output entity and segment lengths.
Problem make_problem(std::string name, int64_t ei, int64_t cpo, int64_t cpi, int64_t ksize,
                     const std::vector<std::vector<int32_t>>& nbrs, std::vector<int64_t> lens) {
  Problem p{std::move(name), static_cast<int64_t>(nbrs.size()), ei, cpo, cpi, ksize, {0}, {}, std::move(lens), {}};
  for (const auto& row : nbrs) {
    p.idx.insert(p.idx.end(), row.begin(), row.end());
    p.ptr.push_back(static_cast<int32_t>(p.idx.size()));
  }
  int64_t at = 0;
  for (int64_t l : p.len) {
    p.start.push_back(at);
    at += l;
  }
  return p;
}

// The geometries every kernel is checked on.
std::vector<Problem> problems() {
  return {
      // 3-entity chain, ragged {3, 7, 12}: the shortest legal segment for ksize 5 next to longer ones.
      make_problem("chain3 k5 ragged", 3, 2, 3, 5, {{0, 1}, {0, 1, 2}, {1, 2}}, {3, 7, 12}),
      // 4 entities, asymmetric lists (entity 1 reads only itself), odd lengths, one multi-tile segment.
      make_problem("star4 k5 odd", 4, 5, 6, 5, {{0, 3}, {1}, {0, 1, 2, 3}, {2}}, {5, 3, 131}),
      // time tiles at their boundaries: 64 + 6 (the shortest last tile of its own for ksize 5), 64 + 64 + 6,
      // 69 (a rest of 5 frames joins the first tile) and 129 (a rest of 1 joins the second: as a tile of its
      // own, the gather of frames 126-127 would read past the second tile's computed frames).
      make_problem("chain3 k5 tiles", 3, 2, 3, 5, {{0, 1}, {0, 1, 2}, {1, 2}}, {70, 134, 69, 129}),
      // an output entity reading nothing, an input entity read by nobody, and > 16 rows per entity.
      make_problem("fan k5 wide", 4, 18, 2, 5, {{0, 2}, {}, {1}, {0, 1, 2}}, {9, 4}),
      // generic tap count (ksize 3).
      make_problem("chain3 k3", 3, 3, 4, 3, {{0, 1}, {0, 1, 2}, {1, 2}}, {2, 17}),
      // FiLM-style ksize 1 (no padding): lengths down to 1, channel counts not a multiple of 4.
      make_problem("tri k1", 3, 4, 5, 1, {{0, 1}, {0, 1, 2}, {2}}, {1, 4, 9}),
      // the critic head: a plain dense conv, 1x1 entities, one output channel.
      make_problem("dense 1x1 cout1", 1, 1, 7, 5, {{0}}, {3, 20, 65}),
  };
}

// ---- random data ------------------------------------------------------------------------------------

std::vector<double> random_vec(size_t n, uint32_t seed, double lo = -1.0, double hi = 1.0) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  std::vector<double> v(n);
  for (double& x : v) {
    x = u(gen);
    if (std::abs(x) < 1e-3) x = 0.5;  // non-zero inputs
  }
  return v;
}

template <class T>
std::vector<T> cast(const std::vector<double>& v) {
  return std::vector<T>(v.begin(), v.end());
}

// Values exactly representable as float, so the float32 run and the float64 reference see the same input.
std::vector<double> float_exact(std::vector<double> v) {
  for (double& x : v) x = static_cast<double>(static_cast<float>(x));
  return v;
}

// ---- naive dense reference (double) -----------------------------------------------------------------

// M[o * Cin + i] = 1 iff input channel i's entity is a neighbour of output channel o's entity.
std::vector<double> dense_mask(const Problem& p) {
  std::vector<double> m(static_cast<size_t>(p.cout() * p.cin()), 0.0);
  for (int64_t o = 0; o < p.cout(); ++o) {
    const int64_t e = o / p.cpo;
    for (int32_t q = p.ptr[e]; q < p.ptr[e + 1]; ++q)
      for (int64_t i = p.idx[q] * p.cpi; i < (p.idx[q] + 1) * p.cpi; ++i) m[o * p.cin() + i] = 1.0;
  }
  return m;
}

// Reflect index of padded frame t (in [-pad, L + pad)) of a segment of length L.
int64_t reflect(int64_t t, int64_t L) { return t < 0 ? -t : (t >= L ? 2 * (L - 1) - t : t); }

// xpad[k][c][t + pad] = x[c, reflect(t)] per segment.
std::vector<std::vector<double>> pad_naive(const Problem& p, int64_t C, const std::vector<double>& x) {
  std::vector<std::vector<double>> out;
  const int64_t P = p.pad();
  for (size_t k = 0; k < p.len.size(); ++k) {
    const int64_t L = p.len[k];
    std::vector<double> seg(static_cast<size_t>(C * (L + 2 * P)));
    for (int64_t c = 0; c < C; ++c)
      for (int64_t t = -P; t < L + P; ++t) seg[c * (L + 2 * P) + t + P] = x[C * p.start[k] + c * L + reflect(t, L)];
    out.push_back(std::move(seg));
  }
  return out;
}

// y = conv(pad(x), W (.) M) + b, no activation.
std::vector<double> conv_naive(const Problem& p, const std::vector<double>& x, const std::vector<double>& w,
                               const double* b) {
  const auto M = dense_mask(p);
  const auto xp = pad_naive(p, p.cin(), x);
  const int64_t K = p.ksize, P = p.pad(), Ci = p.cin(), Co = p.cout();
  std::vector<double> y(static_cast<size_t>(Co * p.total()));
  for (size_t k = 0; k < p.len.size(); ++k) {
    const int64_t L = p.len[k];
    for (int64_t o = 0; o < Co; ++o)
      for (int64_t t = 0; t < L; ++t) {
        double acc = b ? b[o] : 0.0;
        for (int64_t i = 0; i < Ci; ++i)
          for (int64_t m = 0; m < K; ++m)
            acc += w[(o * Ci + i) * K + m] * M[o * Ci + i] * xp[k][i * (L + 2 * P) + t + m];
        y[Co * p.start[k] + o * L + t] = acc;
      }
  }
  return y;
}

double leaky(double v, double slope) { return v > 0 ? v : slope * v; }

// gx = P^T (W^T gy): scatter into the padded grid, then fold the pad frames onto their mirrored sources.
std::vector<double> conv_data_grad_naive(const Problem& p, const std::vector<double>& gy,
                                         const std::vector<double>& w) {
  const auto M = dense_mask(p);
  const int64_t K = p.ksize, P = p.pad(), Ci = p.cin(), Co = p.cout();
  std::vector<double> gx(static_cast<size_t>(Ci * p.total()), 0.0);
  for (size_t k = 0; k < p.len.size(); ++k) {
    const int64_t L = p.len[k];
    std::vector<double> gpad(static_cast<size_t>(Ci * (L + 2 * P)), 0.0);
    for (int64_t o = 0; o < Co; ++o)
      for (int64_t t = 0; t < L; ++t)
        for (int64_t i = 0; i < Ci; ++i)
          for (int64_t m = 0; m < K; ++m)
            gpad[i * (L + 2 * P) + t + m] += w[(o * Ci + i) * K + m] * M[o * Ci + i] * gy[Co * p.start[k] + o * L + t];
    for (int64_t i = 0; i < Ci; ++i)
      for (int64_t t = -P; t < L + P; ++t) gx[Ci * p.start[k] + i * L + reflect(t, L)] += gpad[i * (L + 2 * P) + t + P];
  }
  return gx;
}

// gw[o,i,m] = M sum_t gy[o,t] pad(x)[i,t+m]; gb[o] = sum_t gy[o,t].
void conv_weight_grad_naive(const Problem& p, const std::vector<double>& x, const std::vector<double>& gy,
                            std::vector<double>* gw, std::vector<double>* gb) {
  const auto M = dense_mask(p);
  const auto xp = pad_naive(p, p.cin(), x);
  const int64_t K = p.ksize, P = p.pad(), Ci = p.cin(), Co = p.cout();
  gw->assign(static_cast<size_t>(Co * Ci * K), 0.0);
  gb->assign(static_cast<size_t>(Co), 0.0);
  for (size_t k = 0; k < p.len.size(); ++k) {
    const int64_t L = p.len[k];
    for (int64_t o = 0; o < Co; ++o)
      for (int64_t t = 0; t < L; ++t) {
        const double g = gy[Co * p.start[k] + o * L + t];
        (*gb)[o] += g;
        for (int64_t i = 0; i < Ci; ++i)
          for (int64_t m = 0; m < K; ++m)
            (*gw)[(o * Ci + i) * K + m] += M[o * Ci + i] * g * xp[k][i * (L + 2 * P) + t + m];
      }
  }
}

// ---- comparison -----------------------------------------------------------------------------------

// max |got - ref| / max |ref|.
template <class T>
double rel_error(const std::vector<T>& got, const std::vector<double>& ref) {
  REQUIRE(got.size() == ref.size());
  double err = 0, scale = 0;
  for (size_t n = 0; n < ref.size(); ++n) {
    err = std::max(err, std::abs(static_cast<double>(got[n]) - ref[n]));
    scale = std::max(scale, std::abs(ref[n]));
  }
  return scale > 0 ? err / scale : err;
}

template <class T>
double tolerance() {
  return sizeof(T) == 8 ? 1e-12 : 1e-5;
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

// Every weight entry outside the mask is +0 exactly.
template <class T>
bool masked_entries_zero(const Problem& p, const std::vector<T>& gw) {
  const auto M = dense_mask(p);
  for (int64_t oi = 0; oi < p.cout() * p.cin(); ++oi)
    if (M[oi] == 0.0)
      for (int64_t m = 0; m < p.ksize; ++m) {
        const T v = gw[oi * p.ksize + m];
        if (v != T(0) || std::signbit(v)) return false;
      }
  return true;
}

constexpr double kSlope = 0.2;

// ---- per-kernel checks, templated on the precision ---------------------------------------------------

template <class T>
void check_forward(const Problem& p) {
  const auto x = float_exact(random_vec(static_cast<size_t>(p.cin() * p.total()), 1));
  const auto w = float_exact(random_vec(static_cast<size_t>(p.cout() * p.cin() * p.ksize), 2));
  const auto b = float_exact(random_vec(static_cast<size_t>(p.cout()), 3));
  const auto ref = conv_naive(p, x, w, b.data());
  const auto ref_nob = conv_naive(p, x, w, nullptr);
  std::vector<double> ref_act(ref.size());
  for (size_t n = 0; n < ref.size(); ++n) ref_act[n] = leaky(ref[n], kSlope);
  const auto xt = cast<T>(x), wt = cast<T>(w), bt = cast<T>(b);
  std::vector<T> y(ref.size(), T(-7));
  skeleton_conv_forward<T>(p.geom(), p.segs(), xt.data(), wt.data(), bt.data(), y.data(), false, T(kSlope));
  CHECK(rel_error(y, ref) < tolerance<T>());
  skeleton_conv_forward<T>(p.geom(), p.segs(), xt.data(), wt.data(), bt.data(), y.data(), true, T(kSlope));
  CHECK(rel_error(y, ref_act) < tolerance<T>());
  skeleton_conv_forward<T>(p.geom(), p.segs(), xt.data(), wt.data(), nullptr, y.data(), false, T(kSlope));
  CHECK(rel_error(y, ref_nob) < tolerance<T>());
}

template <class T>
void check_backward_data(const Problem& p) {
  const auto gy = float_exact(random_vec(static_cast<size_t>(p.cout() * p.total()), 4));
  const auto w = float_exact(random_vec(static_cast<size_t>(p.cout() * p.cin() * p.ksize), 5));
  const auto ref = conv_data_grad_naive(p, gy, w);
  const auto gyt = cast<T>(gy), wt = cast<T>(w);
  std::vector<T> gx(ref.size(), T(123));  // overwritten, not accumulated
  skeleton_conv_backward_data<T>(p.geom(), p.segs(), gyt.data(), nullptr, T(0), wt.data(), gx.data());
  CHECK(rel_error(gx, ref) < tolerance<T>());
}

template <class T>
void check_backward_weight(const Problem& p) {
  const auto x = float_exact(random_vec(static_cast<size_t>(p.cin() * p.total()), 6));
  const auto gy = float_exact(random_vec(static_cast<size_t>(p.cout() * p.total()), 7));
  std::vector<double> rgw, rgb;
  conv_weight_grad_naive(p, x, gy, &rgw, &rgb);
  const auto xt = cast<T>(x), gyt = cast<T>(gy);
  std::vector<T> gw(rgw.size(), T(-5)), gb(rgb.size(), T(9));  // garbage: both are overwritten
  skeleton_conv_backward_weight<T>(p.geom(), p.segs(), xt.data(), gyt.data(), nullptr, T(0), gw.data(), gb.data());
  CHECK(rel_error(gw, rgw) < tolerance<T>());
  CHECK(rel_error(gb, rgb) < tolerance<T>());
  CHECK(masked_entries_zero(p, gw));
  std::vector<T> gw2(rgw.size(), T(-5));
  skeleton_conv_backward_weight<T>(p.geom(), p.segs(), xt.data(), gyt.data(), nullptr, T(0), gw2.data(), nullptr);
  CHECK(same_bits(gw, gw2));
}

template <class T>
void check_double_backward(const Problem& p) {
  const size_t nx = static_cast<size_t>(p.cin() * p.total()), ny = static_cast<size_t>(p.cout() * p.total());
  const auto eps = float_exact(random_vec(nx, 8));
  const auto delta = float_exact(random_vec(ny, 9));
  const auto w = float_exact(random_vec(static_cast<size_t>(p.cout() * p.cin() * p.ksize), 10));
  auto u = float_exact(random_vec(ny, 11));
  for (size_t n = 0; n < u.size(); n += 7) u[n] = 0.0;  // phi'(0) is the slope (u > 0 is the active side)
  // Existing gradient: a masked first-order gradient (masked entries exactly 0).
  auto gw0 = float_exact(random_vec(w.size(), 12));
  const auto M = dense_mask(p);
  for (size_t n = 0; n < gw0.size(); ++n)
    if (M[n / p.ksize] == 0.0) gw0[n] = 0.0;  // +0, as backward_weight writes

  std::vector<double> dgw, dgb;
  conv_weight_grad_naive(p, eps, delta, &dgw, &dgb);
  std::vector<double> ref_gw(gw0.size());
  for (size_t n = 0; n < gw0.size(); ++n) ref_gw[n] = gw0[n] + dgw[n];
  auto ref_eps = conv_naive(p, eps, w, nullptr);
  for (size_t n = 0; n < ref_eps.size(); ++n) ref_eps[n] *= u[n] > 0 ? 1.0 : kSlope;

  const auto et = cast<T>(eps), dt = cast<T>(delta), wt = cast<T>(w), ut = cast<T>(u);
  std::vector<T> gw = cast<T>(gw0), eps_out(ny, T(77));
  skeleton_conv_double_backward<T>(p.geom(), p.segs(), et.data(), dt.data(), nullptr, wt.data(), ut.data(), T(kSlope),
                                   true, nullptr, gw.data(), eps_out.data());
  CHECK(rel_error(gw, ref_gw) < tolerance<T>());
  CHECK(rel_error(eps_out, ref_eps) < tolerance<T>());
  CHECK(masked_entries_zero(p, gw));
  // The last layer: no eps_out, no u; the weight part must be the same bits.
  std::vector<T> gw_last = cast<T>(gw0);
  skeleton_conv_double_backward<T>(p.geom(), p.segs(), et.data(), dt.data(), nullptr, wt.data(), nullptr, T(kSlope),
                                   true, nullptr, gw_last.data(), nullptr);
  CHECK(same_bits(gw, gw_last));
  // delta read through phi'(u): the same bits as delta multiplied first.
  std::vector<T> dm(dt.size()), gw_act = cast<T>(gw0), gw_mul = cast<T>(gw0);
  for (size_t n = 0; n < dm.size(); ++n) dm[n] = dt[n] * (ut[n] > T(0) ? T(1) : T(kSlope));
  skeleton_conv_double_backward<T>(p.geom(), p.segs(), et.data(), dt.data(), ut.data(), wt.data(), nullptr, T(kSlope),
                                   true, nullptr, gw_act.data(), nullptr);
  skeleton_conv_double_backward<T>(p.geom(), p.segs(), et.data(), dm.data(), nullptr, wt.data(), nullptr, T(kSlope),
                                   true, nullptr, gw_mul.data(), nullptr);
  CHECK(same_bits(gw_act, gw_mul));
  // Overwriting with a scale (the penalty's fused backward): the bits of zeros, accumulate, then one
  // product per entry, the masked entries included; without a scale the bits of accumulating into zeros.
  for (const double sc : {1.0, -0.75, 3.0}) {
    INFO("scale " << sc);
    const std::vector<T> zero(gw0.size(), T(0)), scale{static_cast<T>(sc)};
    std::vector<T> composite = zero, plain(gw0.size(), T(-9)), fused(gw0.size(), T(-9));
    std::vector<T> fused_out(ny, T(77)), composite_out(ny, T(77));
    skeleton_conv_double_backward<T>(p.geom(), p.segs(), et.data(), dt.data(), ut.data(), wt.data(), ut.data(),
                                     T(kSlope), true, nullptr, composite.data(), composite_out.data());
    skeleton_conv_double_backward<T>(p.geom(), p.segs(), et.data(), dt.data(), ut.data(), wt.data(), nullptr, T(kSlope),
                                     false, nullptr, plain.data(), nullptr);
    CHECK(same_bits(plain, composite));
    for (T& v : composite) v = v * scale[0];
    skeleton_conv_double_backward<T>(p.geom(), p.segs(), et.data(), dt.data(), ut.data(), wt.data(), ut.data(),
                                     T(kSlope), false, scale.data(), fused.data(), fused_out.data());
    CHECK(same_bits(fused, composite));
    CHECK(same_bits(fused_out, composite_out));  // eps_out is not scaled
  }
}

template <class T>
void for_each_problem(void (*check)(const Problem&)) {
  for (const Problem& p : problems()) {
    INFO("problem " << p.name << ", " << (sizeof(T) == 8 ? "float64" : "float32"));
    check(p);
  }
}

// Runs f with the OpenMP team size set to n, then restores 2 threads (the suite's setting).
template <class F>
void with_threads(int n, F&& f) {
#ifdef _OPENMP
  omp_set_num_threads(n);
  f();
  omp_set_num_threads(2);
#else
  (void)n;
  f();
#endif
}

}  // namespace

TEST_CASE("skeleton_conv_forward: ragged segments match dense reference", "[kernels]") {
  for_each_problem<double>(check_forward<double>);
  for_each_problem<float>(check_forward<float>);
}

TEST_CASE("skeleton_conv_backward_data: reflect-pad adjoint matches dense reference", "[kernels]") {
  for_each_problem<double>(check_backward_data<double>);
  for_each_problem<float>(check_backward_data<float>);
}

TEST_CASE("skeleton_conv_backward_weight: matches dense reference, masked entries exactly zero", "[kernels]") {
  for_each_problem<double>(check_backward_weight<double>);
  for_each_problem<float>(check_backward_weight<float>);
}

TEST_CASE("skeleton_conv_double_backward: accumulates the weight gradient and returns phi' * conv", "[kernels]") {
  for_each_problem<double>(check_double_backward<double>);
  for_each_problem<float>(check_double_backward<float>);
}

TEST_CASE("skeleton_conv_backward_data: length-3 segments fold both pads onto the same frames", "[kernels]") {
  // L = 3 with pad 2: frame 1 receives both mirrors and frame 0/2 one each; checked against the naive
  // adjoint with a one-hot output gradient, so a single wrong mirror index shows up as a wrong entry.
  Problem p = make_problem("single k5 L3", 1, 1, 1, 5, {{0}}, {3});
  for (int64_t t = 0; t < 3; ++t) {
    std::vector<double> gy(3, 0.0), w = {1, 10, 100, 1000, 10000};
    gy[t] = 1.0;
    const auto ref = conv_data_grad_naive(p, gy, w);
    std::vector<double> gx(3, -1.0);
    skeleton_conv_backward_data<double>(p.geom(), p.segs(), gy.data(), nullptr, 0.0, w.data(), gx.data());
    INFO("one-hot at frame " << t);
    for (int n = 0; n < 3; ++n) CHECK(gx[n] == ref[n]);
  }
}

TEST_CASE("skeleton_conv kernels: bit-identical results on 1, 2 and 3 threads", "[kernels]") {
  // Several tiles per segment and more items than threads, so every work split is exercised.
  Problem p = make_problem("det", 5, 6, 5, 5, {{0, 1}, {0, 1, 2, 4}, {1, 2, 3}, {2, 3}, {0, 4}, {0, 1, 2, 3, 4}},
                           {3, 70, 131, 64});
  const size_t nx = static_cast<size_t>(p.cin() * p.total()), ny = static_cast<size_t>(p.cout() * p.total());
  const auto x = cast<float>(random_vec(nx, 20)),
             w = cast<float>(random_vec(static_cast<size_t>(p.cout() * p.cin() * 5), 21));
  const auto b = cast<float>(random_vec(static_cast<size_t>(p.cout()), 22)), gy = cast<float>(random_vec(ny, 23));
  const auto u = cast<float>(random_vec(ny, 24)), coef = cast<float>(random_vec(p.len.size(), 25));
  struct Out {
    std::vector<float> y, gx, gw, gb, gw2, eps, pen, seed;
  };
  auto run_all = [&]() {
    Out o{std::vector<float>(ny),
          std::vector<float>(nx),
          std::vector<float>(w.size()),
          std::vector<float>(b.size()),
          std::vector<float>(w.size(), 0.5f),
          std::vector<float>(ny),
          std::vector<float>(p.len.size()),
          std::vector<float>(ny)};
    skeleton_conv_forward<float>(p.geom(), p.segs(), x.data(), w.data(), b.data(), o.y.data(), true, 0.2f);
    skeleton_conv_backward_data<float>(p.geom(), p.segs(), gy.data(), nullptr, 0.f, w.data(), o.gx.data());
    skeleton_conv_backward_weight<float>(p.geom(), p.segs(), x.data(), gy.data(), nullptr, 0.f, o.gw.data(),
                                         o.gb.data());
    skeleton_conv_double_backward<float>(p.geom(), p.segs(), x.data(), gy.data(), nullptr, w.data(), u.data(), 0.2f,
                                         true, nullptr, o.gw2.data(), o.eps.data());
    gradient_penalty_seed<float>(p.cout(), p.segs(), gy.data(), coef.data(), false, o.pen.data(), o.seed.data());
    return o;
  };
  Out ref, two, three;
  with_threads(1, [&] { ref = run_all(); });
  with_threads(2, [&] { two = run_all(); });
  with_threads(3, [&] { three = run_all(); });
  for (const Out* o : {&two, &three}) {
    CHECK(same_bits(o->y, ref.y));
    CHECK(same_bits(o->gx, ref.gx));
    CHECK(same_bits(o->gw, ref.gw));
    CHECK(same_bits(o->gb, ref.gb));
    CHECK(same_bits(o->gw2, ref.gw2));
    CHECK(same_bits(o->eps, ref.eps));
    CHECK(same_bits(o->pen, ref.pen));
    CHECK(same_bits(o->seed, ref.seed));
  }
}

TEST_CASE("skeleton_conv_forward: rejects short segments and bad geometry", "[kernels]") {
  Problem p = make_problem("short", 2, 2, 2, 5, {{0, 1}, {1}}, {3, 2});
  std::vector<double> x(static_cast<size_t>(p.cin() * p.total()), 1.0),
      w(static_cast<size_t>(p.cout() * p.cin() * 5), 1.0), y(static_cast<size_t>(p.cout() * p.total()));
  auto message_of = [&](const Problem& q) {
    try {
      skeleton_conv_forward<double>(q.geom(), q.segs(), x.data(), w.data(), nullptr, y.data(), false, 0.2);
    } catch (const sb::Error& e) {
      return e.message();
    }
    return std::string("no error");
  };
  const std::string short_msg = message_of(p);
  CHECK(short_msg.rfind("[skeleton_conv] expected segments of at least 3 frames", 0) == 0);
  CHECK(short_msg.find("got 2 frames in segment 1") != std::string::npos);
  Problem even = make_problem("even", 2, 2, 2, 4, {{0, 1}, {1}}, {5});
  CHECK(message_of(even).rfind("[skeleton_conv] expected an odd ksize", 0) == 0);
  Problem bad_nbr = make_problem("bad", 2, 2, 2, 5, {{0, 2}, {1}}, {5});
  CHECK(message_of(bad_nbr).rfind("[skeleton_conv] expected neighbour ids in [0, 2)", 0) == 0);
  Problem unsorted = make_problem("unsorted", 2, 2, 2, 5, {{1, 0}, {1}}, {5});
  CHECK(message_of(unsorted).rfind("[skeleton_conv] expected ascending neighbour ids", 0) == 0);
}

TEST_CASE("skeleton_conv weight and data gradients: more than 32 neighbour channels, more than 16 rows", "[kernels]") {
  // The weight gradient splits an output entity's neighbour channels into work items of 32, the data
  // gradient an input entity's rows into passes of 16; the shared problems stay below both. Entity 1
  // reads all 5 inputs (100 channels: items of 32, 32, 32, 4), entity 0 reads 40 (32 + 8), and every input
  // entity has 20 rows (16 + 4); a segment of 70 frames spans two time tiles.
  const Problem p = make_problem("wide k5", 5, 3, 20, 5, {{0, 1}, {0, 1, 2, 3, 4}, {4}, {2, 3}}, {5, 70});
  REQUIRE((p.ptr[2] - p.ptr[1]) * p.cpi > 3 * 32);
  REQUIRE(p.cpi > 16);
  for (const char* precision : {"float64", "float32"}) {
    INFO(precision);
    if (precision[5] == '6') {
      check_backward_weight<double>(p);
      check_backward_data<double>(p);
      check_double_backward<double>(p);
    } else {
      check_backward_weight<float>(p);
      check_backward_data<float>(p);
      check_double_backward<float>(p);
    }
  }
}
