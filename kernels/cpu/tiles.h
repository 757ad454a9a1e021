// Work splitting shared by the CPU kernels that run over (segment time tile x item) work items
// (kernels/cpu/skeleton_conv.cpp, kernels/cpu/gradient_penalty.cpp): per-thread scratch buffers, the
// dynamically scheduled item loop, and time tiles whose boundaries depend only on the segment lengths
// (the determinism rule of kernels/parallel.h). Checked through those kernels' thread-count tests
// (tests/kernels/test_skeleton_conv.cpp, tests/kernels/test_gradient_penalty.cpp).
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "kernels/parallel.h"
#include "kernels/segments.h"

namespace sb::kern::cpu {

// Per-thread scratch, grown on demand and kept, so a steady training loop allocates nothing. Buffers in
// use at the same time take different slots (per element type).
template <class T>
T* scratch(int slot, size_t n) {
  static thread_local std::vector<T> bufs[4];
  std::vector<T>& b = bufs[slot];
  if (b.size() < n) b.resize(n);
  return b.data();
}

// Items run independently and write disjoint outputs; dynamic scheduling balances uneven entity blocks
// without affecting any value.
template <class F>
void for_each_item(int64_t n, F&& f) {
#ifdef _OPENMP
  if (n > 1 && max_threads() > 1) {
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < n; ++i) f(i);
    return;
  }
#endif
  for (int64_t i = 0; i < n; ++i) f(i);
}

struct Tile {
  int64_t seg, t0, len;
};

// Splits every segment into ceil(L / tile) tiles of near-equal length (a function of L only).
inline const std::vector<Tile>& make_tiles(const Segments& s, int64_t tile) {
  static thread_local std::vector<Tile> tiles;
  tiles.clear();
  for (int64_t k = 0; k < s.count; ++k) {
    const int64_t L = s.len[k], nt = (L + tile - 1) / tile, base = L / nt, extra = L % nt;
    int64_t t0 = 0;
    for (int64_t i = 0; i < nt; ++i) {
      const int64_t len = base + (i < extra ? 1 : 0);
      tiles.push_back({k, t0, len});
      t0 += len;
    }
  }
  return tiles;
}

// Splits every segment into tiles of exactly `tile` frames from its start (tile a multiple of the SIMD chunk),
// the last tile taking the rest; a rest shorter than `min_last` frames joins the tile before it (a
// function of L only). The conv kernels compute whole chunks, so equal-length tiles of a length that is no
// multiple of the chunk would waste frames: 72 frames as 36 + 36 compute 48 + 48, as 64 + 8 compute 64 + 16.
inline const std::vector<Tile>& make_aligned_tiles(const Segments& s, int64_t tile, int64_t min_last) {
  static thread_local std::vector<Tile> tiles;
  tiles.clear();
  for (int64_t k = 0; k < s.count; ++k) {
    const int64_t L = s.len[k];
    int64_t t0 = 0;
    while (L - t0 - tile >= min_last) {  // a full tile, and enough left for a tile of its own after it
      tiles.push_back({k, t0, tile});
      t0 += tile;
    }
    if (L > t0) tiles.push_back({k, t0, L - t0});  // the last: the rest, at most tile + min_last - 1 frames
  }
  return tiles;
}

}  // namespace sb::kern::cpu
