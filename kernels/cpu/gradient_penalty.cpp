// CPU kernel of the gradient-penalty seed (contract in kernels/gradient_penalty.h): per (segment, time
// tile) work items compute the frames' norms over channels ascending, write the seed and keep a tile
// partial of (||g_t|| - 1)^2; the partials are added in tile order, so the penalty does not depend on
// the thread count. Checked by tests/kernels/test_gradient_penalty.cpp.
#include "kernels/gradient_penalty.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "base/check.h"
#include "kernels/cpu/tiles.h"

namespace sb::kern {

namespace {
constexpr int64_t kTile = 64;  // target frames per time tile (as kernels/cpu/skeleton_conv.cpp)
}  // namespace

using cpu::for_each_item;
using cpu::make_tiles;
using cpu::scratch;
using cpu::Tile;

void check_gradient_penalty_args(int64_t C, const Segments& s, const void* g, const void* coef, bool weighted,
                                 const void* seed) {
  SB_CHECK(C >= 1, "[skeleton_conv] gradient_penalty_seed expected C >= 1, got {}", C);
  SB_CHECK(s.count >= 0 && (s.count == 0 || (s.len && s.start)),
           "[skeleton_conv] gradient_penalty_seed expected segment lengths and starts");
  for (int64_t k = 0; k < s.count; ++k)
    SB_CHECK(s.len[k] >= 1,
             "[skeleton_conv] gradient_penalty_seed expected non-empty segments, got {} frames in segment {}", s.len[k],
             k);
  if (s.count == 0) return;  // nothing is read
  SB_CHECK(g != nullptr, "[skeleton_conv] gradient_penalty_seed expected g, got null");
  SB_CHECK(!seed || coef, "[skeleton_conv] gradient_penalty_seed expected coef when seed is requested");
  SB_CHECK(!weighted || coef, "[skeleton_conv] gradient_penalty_seed expected coef for a weighted penalty");
}

template <class T>
void gradient_penalty_seed(int64_t C, const Segments& s, const T* g, const T* coef, bool weighted, T* penalty,
                           T* seed) {
  check_gradient_penalty_args(C, s, g, coef, weighted, seed);
  if (s.count == 0) return;
  const std::vector<Tile>& tiles = make_tiles(s, kTile);
  const int64_t nt = static_cast<int64_t>(tiles.size());
  T* partial = scratch<T>(2, static_cast<size_t>(nt));
  for_each_item(nt, [&](int64_t it) {
    const Tile& tl = tiles[it];
    const int64_t L = s.len[tl.seg];
    const T* gs = g + C * s.start[tl.seg] + tl.t0;
    T* nrm = scratch<T>(3, static_cast<size_t>(kTile));
    std::fill(nrm, nrm + tl.len, T(0));
    for (int64_t c = 0; c < C; ++c) {  // channels ascending, as a naive norm would
      const T* row = gs + c * L;
#pragma omp simd
      for (int64_t t = 0; t < tl.len; ++t) nrm[t] = nrm[t] + row[t] * row[t];
    }
    T sum = 0;
    for (int64_t t = 0; t < tl.len; ++t) {
      nrm[t] = std::sqrt(nrm[t]);
      sum += (nrm[t] - T(1)) * (nrm[t] - T(1));
    }
    partial[it] = sum;
    if (!seed) return;
    // Scale per frame, 0 where the norm is 0 (the gradient of ||.|| at 0 is taken as 0).
    const T c2 = coef[tl.seg] * (T(2) / static_cast<T>(L));
    for (int64_t t = 0; t < tl.len; ++t) nrm[t] = nrm[t] > T(0) ? c2 * (nrm[t] - T(1)) / nrm[t] : T(0);
    T* out = seed + C * s.start[tl.seg] + tl.t0;
    for (int64_t c = 0; c < C; ++c) {
      const T* row = gs + c * L;
      T* o = out + c * L;
#pragma omp simd
      for (int64_t t = 0; t < tl.len; ++t) o[t] = nrm[t] * row[t];
    }
  });
  if (!penalty) return;
  // Tile partials in tile order: tiles depend only on the lengths.
  for (int64_t it = 0; it < nt;) {
    const int64_t k = tiles[it].seg;
    T sum = 0;
    for (; it < nt && tiles[it].seg == k; ++it) sum += partial[it];
    const T pk = sum / static_cast<T>(s.len[k]);
    penalty[k] = weighted ? pk * coef[k] : pk;
  }
}

SB_INSTANTIATE_CPU_KERNELS(SB_GRADIENT_PENALTY_KERNELS)

}  // namespace sb::kern
