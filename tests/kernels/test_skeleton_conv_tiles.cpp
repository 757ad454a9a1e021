// The register-tiled CUDA skeleton-conv bodies (kernels/skeleton_conv_tiles.h) run on the host, every
// thread of a launch mapped as kernels/cuda/skeleton_conv.cu maps it (rows per thread as its launch picks
// them, weights staged per block or read directly, frame tiles over ragged segments with spare tiles, the
// warp's lane tree of the weight gradient), against the CPU kernels (kernels/cpu/skeleton_conv.cpp): the
// forward and the data gradient add in the CPU's order, so they must give its bits (float64 and float32);
// the weight gradient, and the forward and data gradient with their sums split over several threads, add
// in their own fixed orders (1e-12 / 1e-5 relative norm; the weight gradient also accumulating onto a start).
// Shapes: sparse and Mixamo-like topologies, 5/3/2/1 channels per entity, taps 5 and 1, segments from the
// shortest the padding allows (3) to 700 frames, lengths that leave every tile remainder. The card's
// runs are the parity table's (tests/parity/parity_table.cpp).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "kernels/skeleton_conv.h"
#include "kernels/skeleton_conv_tiles.h"
#include "parity/generators.h"
#include "support/kernel_test.h"

using namespace sb;
using namespace sb::kern;
namespace parity = sb::test::parity;

namespace {

constexpr int F = tiles::kFrames;

tiles::TileGeo tile_geo(const parity::Topology& t, const test::Seg& s) {
  return tiles::TileGeo{t.eo,           t.ei,         t.cpo,        t.cpi,        t.ksize,       (t.ksize - 1) / 2,
                        t.cout(),       t.cin(),      t.ptr.data(), t.idx.data(), t.rptr.data(), t.ridx.data(),
                        s.start.data(), s.len.data(), s.count(),    s.total()};
}

// Staged elements per row as the launch computes them (longest list x channels x taps).
int64_t stage_elems(const parity::Topology& t, bool forward) {
  const std::vector<int32_t>& ptr = forward ? t.ptr : t.rptr;
  int64_t longest = 0;
  for (size_t e = 0; e + 1 < ptr.size(); ++e) longest = std::max<int64_t>(longest, ptr[e + 1] - ptr[e]);
  return longest * (forward ? t.cpi : t.cpo) * t.ksize;
}

int rows_for(int64_t per) {
  for (int r : {5, 3, 2})
    if (per % r == 0) return r;
  return 1;
}

// One forward-like launch on the host: row groups of R, then every tile of the group (threads of a block
// all see the staged rows), its sum split S ways as the card splits it: each split's partial, then split
// 0's value plus the others' in split order.
template <class T, int KS, int R>
void run_conv(const tiles::TileConv<T>& a, bool forward, int64_t rows, int S) {
  constexpr int NF = R * F, NB = tiles::BwdTile<KS, R, F>::kSize;
  const int64_t ntiles = tiles::tile_count(a.g.total, a.g.count, F);
  std::vector<T> sw(static_cast<size_t>(std::max<int64_t>(1, R * a.stage)));
  std::vector<T> part(static_cast<size_t>(S * std::max(NF, NB)));
  for (int64_t r0 = 0; r0 < rows; r0 += R) {
    for (int r = 0; r < R && a.stage; ++r) {
      if (forward)
        tiles::tile_fwd_stage(a, r0 + r, sw.data() + r * a.stage, 0, 1);
      else
        tiles::tile_bwd_stage(a, r0 + r, sw.data() + r * a.stage, 0, 1);
    }
    const T* swp = a.stage ? sw.data() : nullptr;
    for (int64_t tau = 0; tau < ntiles; ++tau) {
      if (forward) {
        T acc[R][F];
        bool live = false;
        for (int sp = S - 1; sp >= 0; --sp) {
          live = tiles::tile_fwd_part<T, KS, R, F>(a, r0, tau, swp, sp, S, acc);
          if (sp > 0) std::copy(&acc[0][0], &acc[0][0] + NF, part.data() + sp * NF);
        }
        if (!live) continue;
        tiles::tile_add_parts<T, NF>(&acc[0][0], part.data(), S, NF);
        tiles::tile_fwd_store<T, R, F>(a, r0, tau, acc);
      } else {
        T acc[NB];
        bool live = false;
        for (int sp = S - 1; sp >= 0; --sp) {
          live = tiles::tile_bwd_part<T, KS, R, F>(a, r0, tau, swp, sp, S, acc);
          if (sp > 0) std::copy(acc, acc + NB, part.data() + sp * NB);
        }
        if (!live) continue;
        tiles::tile_add_parts<T, NB>(acc, part.data(), S, NB);
        tiles::tile_bwd_store<T, KS, R, F>(a, r0, tau, acc);
      }
    }
  }
}

template <class T, int KS>
void run_conv_rows(const tiles::TileConv<T>& a, bool forward, int64_t rows, int R, int S) {
  if (R == 5)
    run_conv<T, KS, 5>(a, forward, rows, S);
  else if (R == 3)
    run_conv<T, KS, 3>(a, forward, rows, S);
  else if (R == 2)
    run_conv<T, KS, 2>(a, forward, rows, S);
  else
    run_conv<T, KS, 1>(a, forward, rows, S);
}

// The weight gradient's units on the host: 32 lanes walk the launch's frame tiles, the lane tree, lane 0's
// store.
template <class T, int KS, int RO, int RI>
void run_weight(const tiles::TileWeight<T>& a) {
  const tiles::TileGeo& g = a.g;
  const int64_t units = static_cast<int64_t>(g.nbr_ptr[g.eo]) * (g.cpo / RO) * (g.cpi / RI);
  const int nlanes = tiles::kLanes;
  for (int64_t u = 0; u < units; ++u) {
    int64_t o0 = 0, i0 = 0;
    tiles::tile_weight_unit<RO, RI>(g, u, &o0, &i0);
    std::vector<T> lanes[RO][RI][KS];
    for (auto& a1 : lanes)
      for (auto& a2 : a1)
        for (auto& v : a2) v.assign(static_cast<size_t>(nlanes), T(0));
    for (int lane = 0; lane < nlanes; ++lane) {
      T acc[RO][RI][KS];
      tiles::tile_weight_partial<T, KS, RO, RI, F>(a, o0, i0, lane, nlanes, acc);
      for (int ro = 0; ro < RO; ++ro)
        for (int ri = 0; ri < RI; ++ri)
          for (int m = 0; m < KS; ++m) lanes[ro][ri][m][static_cast<size_t>(lane)] = acc[ro][ri][m];
    }
    for (int ro = 0; ro < RO; ++ro)
      for (int ri = 0; ri < RI; ++ri)
        for (int m = 0; m < KS; ++m) {
          tiles::tile_weight_store(a, o0 + ro, i0 + ri, m, tiles::tile_lane_tree(lanes[ro][ri][m].data()));
        }
  }
}

template <class T, int KS>
void run_weight_blocks(const tiles::TileWeight<T>& a) {
  const int RO = a.g.cpo % 3 == 0 ? 3 : 1, RI = a.g.cpi % 3 == 0 ? 3 : 1;
  if (RO == 3 && RI == 3)
    run_weight<T, KS, 3, 3>(a);
  else if (RO == 3)
    run_weight<T, KS, 3, 1>(a);
  else if (RI == 3)
    run_weight<T, KS, 1, 3>(a);
  else
    run_weight<T, KS, 1, 1>(a);
}

double rel_err(const std::vector<double>& got, const std::vector<double>& ref) {
  double num = 0, den = 0;
  for (size_t k = 0; k < ref.size(); ++k) {
    num += (got[k] - ref[k]) * (got[k] - ref[k]);
    den += ref[k] * ref[k];
  }
  return den > 0 ? std::sqrt(num / den) : std::sqrt(num);
}

template <class T>
std::vector<double> widen(const std::vector<T>& v) {
  return std::vector<double>(v.begin(), v.end());
}

template <class T>
bool all_finite(const std::vector<T>& v) {
  return std::all_of(v.begin(), v.end(), [](T x) { return std::isfinite(static_cast<double>(x)); });
}

template <class T, int KS>
void check_topology(const parity::Topology& topo, const std::vector<int64_t>& lens, double tol) {
  const test::Seg seg(lens);
  const SkelConvGeom g = topo.host();
  const Segments s = seg.view();
  const size_t nx = static_cast<size_t>(topo.cin() * seg.total()), ny = static_cast<size_t>(topo.cout() * seg.total());
  const size_t nw = static_cast<size_t>(topo.nw());
  const std::vector<T> x = test::random_vec<T>(nx, 1), w = test::random_vec<T>(nw, 2),
                       b = test::random_vec<T>(static_cast<size_t>(topo.cout()), 3), gy = test::random_vec<T>(ny, 4);
  std::vector<T> act = test::random_vec<T>(ny, 5);
  for (size_t k = 0; k < act.size(); k += 7) act[k] = T(0);
  const T slope = T(0.2);
  const tiles::TileGeo tg = tile_geo(topo, seg);
  INFO(topo.name << " lengths " << parity::join(lens));

  // S = 1: the whole sum in one thread, the CPU's order and bits; S > 1: split sums (power-of-two counts
  // the launch picks, 32 beyond the critic head's 27-pair chain so some splits are empty), float rounding.
  for (const int S : {1, 2, 8, 32})
    for (const bool staged : {true, false}) {
      INFO((staged ? "staged weights" : "weights read directly") << ", " << S << " splits");
      // Forward with bias and the leaky epilogue.
      std::vector<T> y_ref(ny), y(ny, T(NAN));
      skeleton_conv_forward<T>(g, s, x.data(), w.data(), b.data(), y_ref.data(), true, slope);
      const tiles::TileConv<T> fa{tg,
                                  x.data(),
                                  w.data(),
                                  b.data(),
                                  nullptr,
                                  y.data(),
                                  tiles::kTileLeaky,
                                  slope,
                                  nullptr,
                                  T(0),
                                  staged ? stage_elems(topo, true) : 0};
      run_conv_rows<T, KS>(fa, true, topo.cout(), rows_for(topo.cpo), S);
      CHECK(all_finite(y));
      if (S == 1)
        CHECK(test::same_bits(y, y_ref));
      else
        CHECK(rel_err(widen(y), widen(y_ref)) <= tol);

      // Data gradient, plain and through the leaky derivative.
      for (const bool through : {false, true}) {
        INFO((through ? "gy through phi'(act)" : "plain gy"));
        std::vector<T> gx_ref(nx), gx(nx, T(NAN));
        skeleton_conv_backward_data<T>(g, s, gy.data(), through ? act.data() : nullptr, slope, w.data(), gx_ref.data());
        const tiles::TileConv<T> da{tg,
                                    gy.data(),
                                    w.data(),
                                    nullptr,
                                    nullptr,
                                    gx.data(),
                                    tiles::kTileIdentity,
                                    T(0),
                                    through ? act.data() : nullptr,
                                    slope,
                                    staged ? stage_elems(topo, false) : 0};
        run_conv_rows<T, KS>(da, false, topo.cin(), rows_for(topo.cpi), S);
        CHECK(all_finite(gx));
        if (S == 1)
          CHECK(test::same_bits(gx, gx_ref));
        else
          CHECK(rel_err(widen(gx), widen(gx_ref)) <= tol);
      }
    }

  // Weight gradient: overwriting inside the mask (the zeros outside are the launch's other blocks), and
  // accumulating onto a start.
  for (const bool through : {false, true}) {
    INFO((through ? "gy through phi'(act)" : "plain gy"));
    std::vector<T> gw_ref(nw), gb_ref(static_cast<size_t>(topo.cout()));
    skeleton_conv_backward_weight<T>(g, s, x.data(), gy.data(), through ? act.data() : nullptr, slope, gw_ref.data(),
                                     gb_ref.data());
    std::vector<T> gw(nw, T(0));
    run_weight_blocks<T, KS>(
        tiles::TileWeight<T>{tg, x.data(), gy.data(), through ? act.data() : nullptr, slope, gw.data(), false});
    CHECK(all_finite(gw));
    CHECK(rel_err(widen(gw), widen(gw_ref)) <= tol);
    const std::vector<T> start = test::random_vec<T>(nw, 6);
    std::vector<T> acc = start;
    run_weight_blocks<T, KS>(
        tiles::TileWeight<T>{tg, x.data(), gy.data(), through ? act.data() : nullptr, slope, acc.data(), true});
    std::vector<double> want = widen(start);
    for (int64_t o = 0; o < topo.cout(); ++o)
      for (int64_t i = 0; i < topo.cin(); ++i)
        if (topo.in_mask(o, i))
          for (int64_t m = 0; m < topo.ksize; ++m) {
            const size_t k = static_cast<size_t>((o * topo.cin() + i) * topo.ksize + m);
            want[k] += static_cast<double>(gw_ref[k]);
          }
    CHECK(rel_err(widen(acc), want) <= tol);
  }
}

template <class T>
void check_all(double tol) {
  // Channels per entity 5, 9 (3 rows), 6 (3), 2 and 1; the critic head (one output entity of one channel).
  const std::vector<parity::Topology> k5 = {
      parity::make_topology("sparse7 5x9 k5", 8, 5, 9, 5, parity::sparse7()),
      parity::make_topology("sparse7 9x6 k5", 8, 9, 6, 5, parity::sparse7()),
      parity::make_topology("mixamo29 9x9 k5", 29, 9, 9, 5, parity::mixamo29()),
      parity::make_topology("sparse7 2x1 k5", 8, 2, 1, 5, parity::sparse7()),
      parity::make_topology("critic head 27 to 1 k5", 1, 1, 27, 5, {{0}}),
  };
  const std::vector<std::vector<int64_t>> lengths = {{3, 17, 64}, {5, 6, 7, 8, 9, 10}, {700}, {72, 72, 96, 96}};
  for (const auto& topo : k5)
    for (const auto& lens : lengths) check_topology<T, 5>(topo, lens, tol);
  const parity::Topology k1 = parity::make_topology("sparse7 3x5 k1", 8, 3, 5, 1, parity::sparse7());
  for (const auto& lens : std::vector<std::vector<int64_t>>{{1, 4, 9}, {1, 2, 3, 5}, {300}})
    check_topology<T, 1>(k1, lens, tol);
}

}  // namespace

TEST_CASE("skeleton conv tiles: the CUDA kernels' tiled bodies on the host equal the CPU kernels, float64",
          "[skeleton_conv][tiles]") {
  check_all<double>(1e-12);
}

TEST_CASE("skeleton conv tiles: the CUDA kernels' tiled bodies on the host equal the CPU kernels, float32",
          "[skeleton_conv][tiles]") {
  check_all<float>(1e-5);
}
