// The register-tiled bodies of the CUDA skeleton-conv kernels (kernels/cuda/skeleton_conv.cu), written as
// host/device functions of a thread's indices so that a CPU build runs them too: tests/kernels/
// test_skeleton_conv_tiles.cpp maps every thread of a launch on the host, exactly as the card does, and
// compares the results with the CPU kernels (kernels/cpu/skeleton_conv.cpp); the parity table checks the
// card's own runs (tests/parity/parity_table.cpp).
//
// Why tiles. One thread per output value loads an input and a weight for every multiply-add, so the
// kernels were bound by loads, not arithmetic. Here a thread keeps a tile of R channels x F consecutive
// frames of one segment in registers: per (neighbour, channel) it loads the F + K - 1 input values the
// tile's taps cover once (reflected at the segment's ends) and each staged weight once, then does R F K
// multiply-adds from registers.
//
// Frame tiles never span two segments: segment k owns the tiles key_k .. key_{k+1} - 1 with
// key_k = start_k / F + k, which are at least ceil(L_k / F) (floor((s + L) / F) - floor(s / F) >= floor(L / F));
// the spare tiles of a segment do nothing. A launch covers total / F + count + 1 tiles.
//
// Orders. The forward and the data gradient add each output's terms in the order of the per-value kernels
// and of the CPU kernel (bias, neighbours or readers ascending, channels ascending, taps ascending; the data
// gradient's reflect-mirrored terms as separate sums added last), so they give the same bits as those. The
// weight gradient's lanes each sum their own frame tiles in order, then a fixed tree folds the 32 lanes: a
// fixed order on every call (the same bits each time), not the CPU's.
#pragma once
#include <cstdint>

#include "kernels/host_device.h"

#if defined(__CUDA_ARCH__)
#define SB_TILE_UNROLL _Pragma("unroll")
#else
#define SB_TILE_UNROLL
#endif

namespace sb::kern::tiles {

constexpr int kFrames = 4;  // frames per tile (F)
constexpr int kLanes = 32;  // lanes of one weight-gradient unit (a warp)

// Geometry and segment table as the kernels read them (device arrays on the card).
struct TileGeo {
  int64_t eo, ei, cpo, cpi, K, pad, cout, cin;
  const int32_t* nbr_ptr;
  const int32_t* nbr_idx;
  const int32_t* rev_ptr;
  const int32_t* rev_idx;
  const int64_t* start;
  const int64_t* len;
  int64_t count, total;
};

enum TileEpi : int { kTileIdentity = 0, kTileLeaky = 1, kTileLeakyDerivative = 2 };

// Forward-like passes and the data gradient (the fields of kernels/cuda/skeleton_conv.cu's ConvArgs).
template <class T>
struct TileConv {
  TileGeo g;
  const T* src;  // x (forward) or gy (data gradient)
  const T* w;
  const T* b;  // bias or null
  const T* u;  // saved pre-activation (kTileLeakyDerivative)
  T* dst;
  int epi;
  T slope;
  const T* act;  // data gradient: gy read as gy (.) phi'(act) when non-null
  T act_slope;
  int64_t stage;  // staged weights per row (0: read w directly)
};

template <class T>
struct TileWeight {
  TileGeo g;
  const T* x;
  const T* gy;
  const T* act;  // gy read as gy (.) phi'(act) when non-null
  T act_slope;
  T* gw;
  bool accumulate;
  const T* scale = nullptr;  // overwrite only: gw = G (.) *scale (kernels/skeleton_conv.h, double backward)
};

SB_HOST_DEVICE inline int64_t tile_reflect(int64_t t, int64_t L) {
  if (t < 0) return -t;
  if (t >= L) return 2 * (L - 1) - t;
  return t;
}

// Tiles a launch covers (see the header comment).
SB_HOST_DEVICE inline int64_t tile_count(int64_t total, int64_t count, int F) { return total / F + count + 1; }

// The segment owning tile tau: the last k with start[k] / F + k <= tau (keys strictly increase).
SB_HOST_DEVICE inline int64_t tile_segment(const int64_t* start, int64_t count, int64_t tau, int F) {
  int64_t lo = 0, hi = count - 1;
  while (lo < hi) {
    const int64_t mid = lo + (hi - lo + 1) / 2;
    if (start[mid] / F + mid <= tau)
      lo = mid;
    else
      hi = mid - 1;
  }
  return lo;
}

// Tile tau's segment k, start st, length L and first frame t0 (t0 >= L: a spare tile, nothing to do).
struct TilePos {
  int64_t k, st, L, t0;
};
SB_HOST_DEVICE inline TilePos tile_pos(const TileGeo& g, int64_t tau, int F) {
  TilePos p;
  p.k = tile_segment(g.start, g.count, tau, F);
  p.st = g.start[p.k];
  p.L = g.len[p.k];
  p.t0 = (tau - (p.st / F + p.k)) * F;
  return p;
}

// Element k of a gradient read through the fused epilogue's derivative: g[k] (.) phi'(act[k]) when act is
// non-null (one rounding, as mul(g, leaky_mask(act))), else g[k].
template <class T>
SB_HOST_DEVICE inline T tile_masked(const T* g, const T* act, int64_t k, T slope) {
  return act ? g[k] * (act[k] > T(0) ? T(1) : slope) : g[k];
}

// ---- forward: R rows o0 .. o0 + R - 1 of one entity x F frames ------------------------------------------

// Stages output row o's weights in the forward's read order: sw[(n - n0) * cpi * K + c * K + m]. A: these
// kernels' TileConv or the per-value kernels' arguments (kernels/cuda/skeleton_conv.cu), which name the
// geometry and weights alike.
template <class A, class T>
SB_HOST_DEVICE void tile_fwd_stage(const A& a, int64_t o, T* sw, int64_t tid, int64_t nth) {
  const auto& g = a.g;
  const int64_t e = o / g.cpo, n0 = g.nbr_ptr[e], n1 = g.nbr_ptr[e + 1], per = g.cpi * g.K;
  const T* wrow = a.w + o * g.cin * g.K;
  for (int64_t q = tid; q < (n1 - n0) * per; q += nth) {
    const int64_t nl = q / per, r = q % per;
    sw[q] = wrow[static_cast<int64_t>(g.nbr_idx[n0 + nl]) * per + r];
  }
}

// The share of a reduction of length n that split s of S sums: [s n / S, (s + 1) n / S).
SB_HOST_DEVICE inline int64_t split_begin(int64_t n, int s, int S) { return n * s / S; }

// Split s of S of tile tau's sums for rows o0 .. o0 + R - 1: acc = (s == 0 ? bias : 0) plus the terms of
// the flattened (neighbour, channel) pairs u = (n - n0) cpi + c in split s's share, in the order of the
// whole sum (neighbours, channels, taps ascending). Splitting the sum over S threads shortens each
// thread's chain of dependent loads S times where a launch has too few tiles to fill the card; S = 1 is
// the whole sum, the CPU's order and bits. False for a spare tile (nothing to do).
// sw: R staged rows `a.stage` elements apart, or null to read w.
template <class T, int KS, int R, int F>
SB_HOST_DEVICE bool tile_fwd_part(const TileConv<T>& a, int64_t o0, int64_t tau, const T* sw, int s, int S,
                                  T (&acc)[R][F]) {
  constexpr int W = F + KS - 1;
  const TileGeo& g = a.g;
  const TilePos p = tile_pos(g, tau, F);
  if (p.t0 >= p.L) return false;
  const int64_t L = p.L, t0 = p.t0, pad = (KS - 1) / 2;
  int32_t srcw[W];  // reflected source frame of each window position (clamped past the segment's end)
  SB_TILE_UNROLL
  for (int w = 0; w < W; ++w) {
    const int64_t q = t0 - pad + w;
    srcw[w] = static_cast<int32_t>(tile_reflect(q < L - 1 + pad ? q : L - 1 + pad, L));
  }
  const int64_t e = o0 / g.cpo, n0 = g.nbr_ptr[e], n1 = g.nbr_ptr[e + 1], per = g.cpi * KS;
  const T* xs = a.src + g.cin * p.st;
  SB_TILE_UNROLL
  for (int r = 0; r < R; ++r) {
    const T b0 = s == 0 && a.b ? a.b[o0 + r] : T(0);
    SB_TILE_UNROLL
    for (int q = 0; q < F; ++q) acc[r][q] = b0;
  }
  const int64_t nu = (n1 - n0) * g.cpi, u0 = split_begin(nu, s, S), u1 = split_begin(nu, s + 1, S);
  int64_t n = n0 + (g.cpi > 0 ? u0 / g.cpi : 0), c = g.cpi > 0 ? u0 % g.cpi : 0;
  for (int64_t u = u0; u < u1; ++u) {
    const int64_t j = g.nbr_idx[n];
    const T* xr = xs + (j * g.cpi + c) * L;
    T xv[W];
    SB_TILE_UNROLL
    for (int w = 0; w < W; ++w) xv[w] = xr[srcw[w]];
    SB_TILE_UNROLL
    for (int r = 0; r < R; ++r) {
      const T* wc = (sw ? sw + r * a.stage + (n - n0) * per : a.w + (o0 + r) * g.cin * KS + j * per) + c * KS;
      SB_TILE_UNROLL
      for (int m = 0; m < KS; ++m) {
        const T wm = wc[m];
        SB_TILE_UNROLL
        for (int q = 0; q < F; ++q) acc[r][q] = acc[r][q] + wm * xv[q + m];
      }
    }
    if (++c == g.cpi) {
      c = 0;
      ++n;
    }
  }
  return true;
}

// acc += the partials of splits 1 .. S-1, in that order: split s's value (r, q) at part[s * stride + r F + q].
template <class T, int N>
SB_HOST_DEVICE void tile_add_parts(T* acc, const T* part, int S, int64_t stride) {
  for (int s = 1; s < S; ++s) {
    SB_TILE_UNROLL
    for (int k = 0; k < N; ++k) acc[k] = acc[k] + part[s * stride + k];
  }
}

// Writes tile tau's finished sums through the epilogue.
template <class T, int R, int F>
SB_HOST_DEVICE void tile_fwd_store(const TileConv<T>& a, int64_t o0, int64_t tau, const T (&acc)[R][F]) {
  const TileGeo& g = a.g;
  const TilePos p = tile_pos(g, tau, F);
  const int64_t L = p.L, t0 = p.t0;
  SB_TILE_UNROLL
  for (int r = 0; r < R; ++r) {
    SB_TILE_UNROLL
    for (int q = 0; q < F; ++q) {
      if (t0 + q >= L) continue;
      const int64_t out = g.cout * p.st + (o0 + r) * L + t0 + q;
      const T v = acc[r][q];
      T y = v;
      if (a.epi == kTileLeaky)
        y = v > T(0) ? v : a.slope * v;
      else if (a.epi == kTileLeakyDerivative)
        y = a.u[out] > T(0) ? v : a.slope * v;
      a.dst[out] = y;
    }
  }
}

// ---- data gradient: R input rows i0 .. i0 + R - 1 of one entity x F frames --------------------------------

// Stages input column i's weights over its readers: sw[(rl * cpo + r) * K + m] = w[e_rl * cpo + r, i, m].
template <class A, class T>
SB_HOST_DEVICE void tile_bwd_stage(const A& a, int64_t i, T* sw, int64_t tid, int64_t nth) {
  const auto& g = a.g;
  const int64_t j = i / g.cpi, r0 = g.rev_ptr[j], r1 = g.rev_ptr[j + 1], per = g.cpo * g.K;
  for (int64_t q = tid; q < (r1 - r0) * per; q += nth) {
    const int64_t rl = q / per, rem = q % per, r = rem / g.K, m = rem % g.K;
    const int64_t o = static_cast<int64_t>(g.rev_idx[r0 + rl]) * g.cpo + r;
    sw[q] = a.w[(o * g.cin + i) * g.K + m];
  }
}

// gx[i, s] = z(s) + z(-s) (1 <= s <= pad) + z(2L-2-s) (L-1-pad <= s <= L-2), z(q) = sum over readers,
// their channels, taps m of w[o, i, K-1-m] gy[o, q - pad + m] (0 <= q - pad + m < L). The window holds
// gy at t0 - pad .. t0 + F - 1 + pad (0 outside the segment: a finite weight times +0 leaves a sum's bits
// alone). The mirrored sums are short (positions 0 .. pad-1 and L-pad .. L-1 only): ml[s] for s = 1 .. pad
// and mr[d] for s = L-1-d, d = 1 .. pad, kept apart and added to their frame last.
//
// A thread's sums live in one flat array of BwdTile<KS, R, F>::kSize values: z[r][q] at r F + q, ml[r][d]
// at R F + r NM + d, mr[r][d] at R F + R NM + r NM + d (one layout for registers and the split partials).
template <int KS, int R, int F>
struct BwdTile {
  static constexpr int kPad = (KS - 1) / 2, kNM = kPad > 0 ? kPad : 1;
  static constexpr int kZ = 0, kML = R * F, kMR = R * F + R * kNM, kSize = R * F + 2 * R * kNM;
};

// Split s of S of tile tau's sums for input rows i0 .. i0 + R - 1 over the flattened (reader, channel)
// pairs u = (rl - r0) cpo + oc in split s's share (the order of the whole sum; S = 1: the CPU's bits).
// False for a spare tile.
template <class T, int KS, int R, int F>
SB_HOST_DEVICE bool tile_bwd_part(const TileConv<T>& a, int64_t i0, int64_t tau, const T* sw, int s, int S,
                                  T (&acc)[BwdTile<KS, R, F>::kSize]) {
  using BT = BwdTile<KS, R, F>;
  constexpr int W = F + KS - 1, PAD = BT::kPad, NM = BT::kNM;
  const TileGeo& g = a.g;
  const TilePos p = tile_pos(g, tau, F);
  if (p.t0 >= p.L) return false;
  const int64_t L = p.L, t0 = p.t0;
  const bool left = PAD > 0 && t0 <= PAD && t0 + F - 1 >= 1;               // holds some s in [1, pad]
  const bool right = PAD > 0 && t0 + F - 1 >= L - 1 - PAD && t0 <= L - 2;  // holds some s in [L-1-pad, L-2]
  const int64_t j = i0 / g.cpi, r0 = g.rev_ptr[j], r1 = g.rev_ptr[j + 1];
  const T* gyk = a.src + g.cout * p.st;
  const T* ak = a.act ? a.act + g.cout * p.st : nullptr;
  SB_TILE_UNROLL
  for (int k = 0; k < BT::kSize; ++k) acc[k] = T(0);
  const int64_t nu = (r1 - r0) * g.cpo, u0 = split_begin(nu, s, S), u1 = split_begin(nu, s + 1, S);
  int64_t rl = r0 + (g.cpo > 0 ? u0 / g.cpo : 0), oc = g.cpo > 0 ? u0 % g.cpo : 0;
  for (int64_t u = u0; u < u1; ++u) {
    const int64_t e = g.rev_idx[rl];
    const int64_t row = (e * g.cpo + oc) * L;
    const T* gr = gyk + row;
    const T* ar = ak ? ak + row : nullptr;
    T gv[W];
    SB_TILE_UNROLL
    for (int w = 0; w < W; ++w) {
      const int64_t q = t0 - PAD + w;
      gv[w] = q >= 0 && q < L ? tile_masked(gr, ar, q, a.act_slope) : T(0);
    }
    T gl[NM] = {}, grt[NM] = {};
    if (left) {
      SB_TILE_UNROLL
      for (int d = 0; d < PAD; ++d) gl[d] = tile_masked(gr, ar, d, a.act_slope);
    }
    if (right) {
      SB_TILE_UNROLL
      for (int d = 0; d < PAD; ++d) grt[d] = tile_masked(gr, ar, L - PAD + d, a.act_slope);
    }
    SB_TILE_UNROLL
    for (int r = 0; r < R; ++r) {
      const T* wr = sw ? sw + r * a.stage + ((rl - r0) * g.cpo + oc) * KS
                       : a.w + (e * g.cpo * g.cin + i0 + r) * KS + oc * g.cin * KS;
      T wv[KS];
      SB_TILE_UNROLL
      for (int m = 0; m < KS; ++m) wv[m] = wr[KS - 1 - m];
      SB_TILE_UNROLL
      for (int m = 0; m < KS; ++m) {
        SB_TILE_UNROLL
        for (int q = 0; q < F; ++q) acc[BT::kZ + r * F + q] = acc[BT::kZ + r * F + q] + wv[m] * gv[q + m];
      }
      if (left) {
        // z(-s), s = 1 .. pad: taps m >= s + pad read gy[m - s - pad].
        SB_TILE_UNROLL
        for (int sl = 1; sl <= PAD; ++sl) {
          T& v = acc[BT::kML + r * NM + sl - 1];
          SB_TILE_UNROLL
          for (int m = sl + PAD; m < KS; ++m) v = v + wv[m] * gl[m - sl - PAD];
        }
      }
      if (right) {
        // z(2L-2-s), s = L-1-d: taps m <= pad - d read gy[L-1+d-pad+m] = grt[d-1+m].
        SB_TILE_UNROLL
        for (int d = 1; d <= PAD; ++d) {
          T& v = acc[BT::kMR + r * NM + d - 1];
          SB_TILE_UNROLL
          for (int m = 0; m <= PAD - d; ++m) v = v + wv[m] * grt[d - 1 + m];
        }
      }
    }
    if (++oc == g.cpo) {
      oc = 0;
      ++rl;
    }
  }
  return true;
}

// Writes tile tau's finished sums: each frame's z plus its mirrored sums.
template <class T, int KS, int R, int F>
SB_HOST_DEVICE void tile_bwd_store(const TileConv<T>& a, int64_t i0, int64_t tau,
                                   const T (&acc)[BwdTile<KS, R, F>::kSize]) {
  using BT = BwdTile<KS, R, F>;
  constexpr int PAD = BT::kPad, NM = BT::kNM;
  const TileGeo& g = a.g;
  const TilePos p = tile_pos(g, tau, F);
  const int64_t L = p.L, t0 = p.t0;
  SB_TILE_UNROLL
  for (int r = 0; r < R; ++r) {
    SB_TILE_UNROLL
    for (int q = 0; q < F; ++q) {
      const int64_t s = t0 + q;
      if (s >= L) continue;
      T v = acc[BT::kZ + r * F + q];
      SB_TILE_UNROLL
      for (int d = 1; d <= PAD; ++d)
        if (s == d) v = v + acc[BT::kML + r * NM + d - 1];
      SB_TILE_UNROLL
      for (int d = 1; d <= PAD; ++d)
        if (s == L - 1 - d) v = v + acc[BT::kMR + r * NM + d - 1];
      a.dst[g.cin * p.st + (i0 + r) * L + s] = v;
    }
  }
}

// ---- weight gradient: RO output rows x RI input channels of one masked entity pair, all taps ----------------

// Unit u (u < units): nbr_idx entry n = u / (bo * bi), output rows o0 .. o0 + RO - 1 and input channels
// i0 .. i0 + RI - 1 of that entry's entities, bo = cpo / RO and bi = cpi / RI blocks (input blocks fastest).
template <int RO, int RI>
SB_HOST_DEVICE void tile_weight_unit(const TileGeo& g, int64_t u, int64_t* o0, int64_t* i0) {
  const int64_t bo = g.cpo / RO, bi = g.cpi / RI, per = bo * bi, n = u / per, rem = u % per;
  int64_t lo = 0, hi = g.eo - 1;  // the output entity of entry n: the last e with nbr_ptr[e] <= n
  while (lo < hi) {
    const int64_t mid = (lo + hi + 1) / 2;
    if (g.nbr_ptr[mid] <= n)
      lo = mid;
    else
      hi = mid - 1;
  }
  *o0 = lo * g.cpo + (rem / bi) * RO;
  *i0 = static_cast<int64_t>(g.nbr_idx[n]) * g.cpi + (rem % bi) * RI;
}

// Lane `lane`'s partial sums acc[ro][ri][m] of gw[o0 + ro, i0 + ri, m]: the frame tiles lane, lane + nlanes,
// ... of the whole launch (tile_count / tile_pos over every segment, so lanes stay busy however short the
// segments), frames ascending inside a tile (gy is +0 past the segment's end).
template <class T, int KS, int RO, int RI, int F>
SB_HOST_DEVICE void tile_weight_partial(const TileWeight<T>& a, int64_t o0, int64_t i0, int64_t lane, int64_t nlanes,
                                        T (&acc)[RO][RI][KS]) {
  constexpr int W = F + KS - 1, PAD = (KS - 1) / 2;
  const TileGeo& g = a.g;
  SB_TILE_UNROLL
  for (int ro = 0; ro < RO; ++ro) {
    SB_TILE_UNROLL
    for (int ri = 0; ri < RI; ++ri) {
      SB_TILE_UNROLL
      for (int m = 0; m < KS; ++m) acc[ro][ri][m] = T(0);
    }
  }
  const int64_t ntiles = tile_count(g.total, g.count, F);
  for (int64_t tau = lane; tau < ntiles; tau += nlanes) {
    const TilePos p = tile_pos(g, tau, F);
    const int64_t L = p.L, st = p.st, t0 = p.t0;
    if (t0 >= L) continue;
    const T* gk = a.gy + g.cout * st + o0 * L;
    const T* ak = a.act ? a.act + g.cout * st + o0 * L : nullptr;
    const T* xk = a.x + g.cin * st + i0 * L;
    T gv[RO][F];
    SB_TILE_UNROLL
    for (int ro = 0; ro < RO; ++ro) {
      SB_TILE_UNROLL
      for (int q = 0; q < F; ++q)
        gv[ro][q] = t0 + q < L ? tile_masked(gk + ro * L, ak ? ak + ro * L : nullptr, t0 + q, a.act_slope) : T(0);
    }
    int32_t srcw[W];
    SB_TILE_UNROLL
    for (int w = 0; w < W; ++w) {
      const int64_t q = t0 - PAD + w;
      srcw[w] = static_cast<int32_t>(tile_reflect(q < L - 1 + PAD ? q : L - 1 + PAD, L));
    }
    SB_TILE_UNROLL
    for (int ri = 0; ri < RI; ++ri) {
      T xv[W];
      SB_TILE_UNROLL
      for (int w = 0; w < W; ++w) xv[w] = xk[ri * L + srcw[w]];
      SB_TILE_UNROLL
      for (int ro = 0; ro < RO; ++ro) {
        SB_TILE_UNROLL
        for (int m = 0; m < KS; ++m) {
          T s = acc[ro][ri][m];
          SB_TILE_UNROLL
          for (int q = 0; q < F; ++q) s = s + gv[ro][q] * xv[q + m];
          acc[ro][ri][m] = s;
        }
      }
    }
  }
}

// Lane 0's result of the warp's fold of v[0 .. 31] (offsets 16, 8, 4, 2, 1, as __shfl_down_sync adds
// them): the host's picture of the card's tree, for the host twins.
template <class T>
inline T tile_lane_tree(T* v) {
  for (int off = kLanes / 2; off > 0; off /= 2)
    for (int l = 0; l + off < kLanes; ++l) v[l] = v[l] + v[l + off];
  return v[0];
}

template <class T>
SB_HOST_DEVICE void tile_weight_store(const TileWeight<T>& a, int64_t o, int64_t i, int64_t m, T v) {
  T& dst = a.gw[(o * a.g.cin + i) * a.g.K + m];
  dst = a.accumulate ? dst + v : (a.scale ? v * *a.scale : v);
}

}  // namespace sb::kern::tiles

#undef SB_TILE_UNROLL
