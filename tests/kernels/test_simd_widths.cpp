// The run-time SIMD width of the CPU kernels (kernels/cpu/simd.h): every width this CPU and build support
// gives the same bits as the SSE2 baseline on 1 thread, for every skeleton-conv kernel (forward with and
// without the fused activation, data gradient, weight + bias gradient, double backward), on 1, 2 and 3
// threads, float and double, on geometries whose rows per entity exercise every row-block remainder of
// every width; and a whole training iteration reports bitwise equal losses at every width. Widths the
// CPU lacks are reported and skipped (the baseline always runs).
#include <catch2/catch.hpp>

#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "kernels/cpu/simd.h"
#include "kernels/skeleton_conv.h"
#include "model/train/trainer.h"
#include "support/data.h"
#include "support/kernel_test.h"
#include "tools/clip_arg.h"

using namespace sb;
using namespace sb::kern;
using sb::kern::cpu::SimdWidth;

namespace {

// Restores the width in use when a test ends (also on failure).
struct WidthGuard {
  SimdWidth saved = cpu::simd_width();
  ~WidthGuard() { cpu::set_simd_width(saved); }
};

std::vector<SimdWidth> supported_widths() {
  std::vector<SimdWidth> w;
  for (int i = 0; i < cpu::kSimdWidths; ++i) {
    const auto s = static_cast<SimdWidth>(i);
    if (cpu::simd_supported(s))
      w.push_back(s);
    else
      WARN("SIMD width " << cpu::simd_name(s) << " not supported by this CPU or build: not checked");
  }
  return w;
}

// A random skeleton-like geometry: every output entity reads itself (when it exists on the input side)
// and a few random others, ascending.
struct Geometry {
  int64_t eo, ei, cpo, cpi, ksize;
  std::vector<int32_t> ptr{0}, idx;
  SkelConvGeom geom() const { return sb::test::conv_geometry(eo, ei, cpo, cpi, ksize, ptr, idx); }
};

Geometry random_geometry(int64_t eo, int64_t ei, int64_t cpo, int64_t cpi, int64_t ksize, unsigned seed) {
  Geometry g{eo, ei, cpo, cpi, ksize, {0}, {}};
  std::mt19937 rng(seed);
  for (int64_t e = 0; e < eo; ++e) {
    for (int64_t j = 0; j < ei; ++j)
      if (j == e % ei || rng() % 4 == 0) g.idx.push_back(static_cast<int32_t>(j));
    g.ptr.push_back(static_cast<int32_t>(g.idx.size()));
  }
  return g;
}

// Everything the four kernels write, for one width and thread count.
template <class T>
struct Outputs {
  std::vector<T> y_act, y_lin, gx, gw, gb, gw2, eps_out;
  bool operator==(const Outputs& o) const {
    using test::same_bits;
    return same_bits(y_act, o.y_act) && same_bits(y_lin, o.y_lin) && same_bits(gx, o.gx) && same_bits(gw, o.gw) &&
           same_bits(gb, o.gb) && same_bits(gw2, o.gw2) && same_bits(eps_out, o.eps_out);
  }
};

template <class T>
Outputs<T> run_all(const Geometry& geo, const test::Seg& seg, unsigned seed) {
  const SkelConvGeom g = geo.geom();
  const Segments s = seg.view();
  const size_t Cin = static_cast<size_t>(g.cin()), Cout = static_cast<size_t>(g.cout()),
               L = static_cast<size_t>(s.total);
  const size_t K = static_cast<size_t>(g.ksize);
  const auto x = test::random_vec<T>(Cin * L, seed), w = test::random_vec<T>(Cout * Cin * K, seed + 1),
             b = test::random_vec<T>(Cout, seed + 2), gy = test::random_vec<T>(Cout * L, seed + 3),
             u = test::random_vec<T>(Cout * L, seed + 4), acc0 = test::random_vec<T>(Cout * Cin * K, seed + 5);
  Outputs<T> o;
  o.y_act.assign(Cout * L, T(0));
  o.y_lin.assign(Cout * L, T(0));
  o.gx.assign(Cin * L, T(0));
  o.gw.assign(Cout * Cin * K, T(0));
  o.gb.assign(Cout, T(0));
  o.gw2 = acc0;  // the double backward accumulates into gw
  o.eps_out.assign(Cout * L, T(0));
  skeleton_conv_forward<T>(g, s, x.data(), w.data(), b.data(), o.y_act.data(), true, T(0.2));
  skeleton_conv_forward<T>(g, s, x.data(), w.data(), nullptr, o.y_lin.data(), false, T(0.2));
  skeleton_conv_backward_data<T>(g, s, gy.data(), nullptr, T(0), w.data(), o.gx.data());
  skeleton_conv_backward_weight<T>(g, s, x.data(), gy.data(), nullptr, T(0), o.gw.data(), o.gb.data());
  skeleton_conv_double_backward<T>(g, s, x.data(), gy.data(), nullptr, w.data(), u.data(), T(0.2), true, nullptr,
                                   o.gw2.data(), o.eps_out.data());
  return o;
}

template <class T>
void check_widths_agree(const Geometry& geo, const test::Seg& seg, unsigned seed) {
  WidthGuard guard;
  cpu::set_simd_width(SimdWidth::SSE2);
  Outputs<T> ref;
  test::with_threads(1, [&] { ref = run_all<T>(geo, seg, seed); });
  for (SimdWidth w : supported_widths()) {
    cpu::set_simd_width(w);
    for (int threads : {1, 2, 3}) {
      Outputs<T> got;
      test::with_threads(threads, [&] { got = run_all<T>(geo, seg, seed); });
      INFO("width " << cpu::simd_name(w) << ", " << threads << " thread(s), cout_per " << geo.cpo << ", ksize "
                    << geo.ksize);
      CHECK(got == ref);
    }
  }
}

}  // namespace

TEST_CASE("simd widths: the skeleton-conv kernels give the same bits at every width and thread count",
          "[kernels][simd]") {
  // Ragged segments: two tiles and a tail, one short tile, the shortest segment ksize 5 allows.
  const test::Seg seg({137, 61, 3});
  // Rows per entity 1..9 and 19 (two row blocks of 16 then a remainder) cover every remainder of the
  // 3-, 6- and 9-row blocks; ksize 5 (skeleton layers), 3 (the generic tap loop) and 1 (FiLM stacks).
  for (int64_t cpo : {1, 2, 4, 5, 6, 7, 8, 9, 19}) {
    const Geometry geo = random_geometry(7, 6, cpo, 3, 5, static_cast<unsigned>(10 + cpo));
    check_widths_agree<float>(geo, seg, 100);
  }
  for (int64_t ksize : {1, 3}) check_widths_agree<float>(random_geometry(5, 5, 6, 4, ksize, 3), seg, 200);
  for (int64_t cpo : {3, 9}) check_widths_agree<double>(random_geometry(6, 6, cpo, 4, 5, 4), seg, 300);
  // The critic head: one dense 1x1-entity conv with one output channel.
  check_widths_agree<float>(random_geometry(1, 1, 1, 29, 5, 5), seg, 400);
}

TEST_CASE("simd widths: unknown SKELBLEND_SIMD values and unsupported widths are refused", "[kernels][simd]") {
  CHECK(cpu::simd_supported(SimdWidth::SSE2));
  CHECK(std::string(cpu::simd_name(SimdWidth::AVX2)) == "avx2");
  CHECK(cpu::simd_width_from_name("sse2") == SimdWidth::SSE2);
  CHECK_THROWS_WITH(cpu::simd_width_from_name("avx3"), Catch::Contains("[simd]") && Catch::Contains("avx3"));
  for (SimdWidth w : {SimdWidth::AVX2, SimdWidth::AVX512}) {
    if (cpu::simd_supported(w)) {
      CHECK(cpu::simd_width_from_name(cpu::simd_name(w)) == w);
    } else {
      CHECK_THROWS_WITH(cpu::simd_width_from_name(cpu::simd_name(w)), Catch::Contains("[simd]"));
      CHECK_THROWS_WITH(cpu::set_simd_width(w), Catch::Contains("[simd]"));
    }
  }
}

// Slow (about 8 s per width on the 2-core VM): run it with "[simd]" after touching a SIMD variant.
TEST_CASE("simd widths: a whole training iteration reports the same losses, bit for bit, at every width",
          "[model][simd][slow]") {
  SB_REQUIRE_DATA(dir);
  using namespace sb::model;
  Options o = Options::preset("quick");
  o.set("iterations", "1");
  o.set("stages", "2");
  o.set("critic_steps", "2");
  const auto motions = load_training_motions({cli::parse_clip_arg(dir + "/ganimator/Xia/normal.bvh@0:60"),
                                              cli::parse_clip_arg(dir + "/ganimator/Xia/proud.bvh@0:52")},
                                             o, false);
  WidthGuard guard;
  auto losses = [&](SimdWidth w) {
    cpu::set_simd_width(w);
    Trainer tr(motions, o);
    return tr.iterate();  // the last critic step's losses come after a critic Adam step
  };
  const StepLosses ref = losses(SimdWidth::SSE2);
  for (SimdWidth w : supported_widths()) {
    if (w == SimdWidth::SSE2) continue;
    const StepLosses l = losses(w);
    INFO("width " << cpu::simd_name(w));
    CHECK(std::memcmp(&l.critic, &ref.critic, sizeof(double)) == 0);
    CHECK(std::memcmp(&l.gp, &ref.gp, sizeof(double)) == 0);
    CHECK(std::memcmp(&l.adversarial, &ref.adversarial, sizeof(double)) == 0);
    CHECK(std::memcmp(&l.contact, &ref.contact, sizeof(double)) == 0);
    CHECK(std::memcmp(&l.reconstruction, &ref.reconstruction, sizeof(double)) == 0);
  }
}
