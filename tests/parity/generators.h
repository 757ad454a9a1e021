// Input generators of the kernel parity table (tests/parity/parity_table.cpp) and of the GPU tests beside it
// (tests/cuda): random non-zero values, random integers and indices, and skeleton-conv topologies (a sparse
// 7-entity one with every irregular case, a 29-joint Mixamo-like tree) with their transposed lists. Seeded,
// so every run of a case sees the same inputs on every backend.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/skeleton_conv.h"
#include "support/kernel_test.h"

namespace sb::test::parity {

// Random values in [lo, hi), none closer to 0 than 1e-3 (a zero would hide a missing factor).
template <class T>
std::vector<T> nonzero(size_t n, unsigned seed, double lo = -1.0, double hi = 1.0) {
  std::vector<T> v = random_vec<T>(n, seed, lo, hi);
  for (T& x : v)
    if (std::abs(static_cast<double>(x)) < 1e-3) x = T(0.5);
  return v;
}

// Random integers in [-1e6, 1e6] (random_vec's doubles would round to mostly 0, -1 and 1).
inline std::vector<int64_t> random_ints(size_t n, unsigned seed) {
  const std::vector<double> d = random_vec<double>(n, seed, -1e6, 1e6);
  return std::vector<int64_t>(d.begin(), d.end());
}

// Random values of T: floats in [-1, 1), integers as random_ints.
template <class T>
std::vector<T> random_of(size_t n, unsigned seed) {
  if constexpr (std::is_same<T, int64_t>::value)
    return random_ints(n, seed);
  else
    return random_vec<T>(n, seed);
}

// n_idx indices into [0, n) with repeats, unsorted.
inline std::vector<int64_t> random_indices(int64_t n_idx, int64_t n, unsigned seed) {
  const std::vector<double> u = random_vec<double>(static_cast<size_t>(n_idx), seed, 0.0, 1.0);
  std::vector<int64_t> idx(static_cast<size_t>(n_idx));
  for (int64_t j = 0; j < n_idx; ++j) idx[j] = std::min<int64_t>(n - 1, static_cast<int64_t>(u[j] * n));
  return idx;
}

inline int64_t numel(const std::vector<int64_t>& shape) {
  int64_t n = 1;
  for (auto v : shape) n *= v;
  return n;
}
// Row-major strides of a contiguous `shape`.
inline std::vector<int64_t> contiguous_strides(const std::vector<int64_t>& shape) {
  std::vector<int64_t> s(shape.size(), 1);
  for (int d = static_cast<int>(shape.size()) - 2; d >= 0; --d) s[d] = s[d + 1] * shape[d + 1];
  return s;
}
// The elements a strided operand can reach: 1 + sum (shape - 1) stride (0 for an empty shape).
inline int64_t span(const std::vector<int64_t>& shape, const std::vector<int64_t>& stride) {
  int64_t s = 1;
  for (size_t d = 0; d < shape.size(); ++d) {
    if (shape[d] == 0) return 0;
    s += (shape[d] - 1) * stride[d];
  }
  return s;
}

inline std::string join(const std::vector<int64_t>& v, const char* sep = ",") {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + std::to_string(v[i]);
  return s;
}

// ---- skeleton-conv topologies ---------------------------------------------------------------------

// A conv geometry from one neighbour list per output entity, with the transposed lists.
struct Topology {
  std::string name;
  int64_t eo = 0, ei = 0, cpo = 0, cpi = 0, ksize = 0;
  std::vector<int32_t> ptr, idx, rptr, ridx;
  int64_t cout() const { return eo * cpo; }
  int64_t cin() const { return ei * cpi; }
  int64_t nw() const { return cout() * cin() * ksize; }
  // Host lists only, as the CPU kernels take them.
  kern::SkelConvGeom host() const {
    kern::SkelConvGeom g = conv_geometry(eo, ei, cpo, cpi, ksize, ptr, idx);
    g.rev_ptr = rptr.data();
    g.rev_idx = ridx.data();
    return g;
  }
  // Whether weight (o, i, *) is inside the mask.
  bool in_mask(int64_t o, int64_t i) const {
    const int64_t e = o / cpo, j = i / cpi;
    return std::find(idx.begin() + ptr[e], idx.begin() + ptr[e + 1], static_cast<int32_t>(j)) !=
           idx.begin() + ptr[e + 1];
  }
};

inline Topology make_topology(std::string name, int64_t ei, int64_t cpo, int64_t cpi, int64_t ksize,
                              const std::vector<std::vector<int32_t>>& nbrs) {
  Topology t;
  t.name = std::move(name);
  t.eo = static_cast<int64_t>(nbrs.size());
  t.ei = ei;
  t.cpo = cpo;
  t.cpi = cpi;
  t.ksize = ksize;
  t.ptr = {0};
  for (const auto& row : nbrs) {
    t.idx.insert(t.idx.end(), row.begin(), row.end());
    t.ptr.push_back(static_cast<int32_t>(t.idx.size()));
  }
  kern::SkelConvGeom g = t.host();
  g.rev_ptr = g.rev_idx = nullptr;
  kern::skeleton_conv_reverse_lists(g, &t.rptr, &t.ridx);
  return t;
}

// 7 output entities over 8 input entities: entity 1 reads only itself, entity 3 reads nothing, input
// entity 7 is read by nobody, list lengths 0..4.
inline std::vector<std::vector<int32_t>> sparse7() {
  return {{0, 1, 3}, {1}, {0, 2, 5, 6}, {}, {2, 3, 4}, {1, 5, 6}, {0, 6}};
}

// A 29-joint Mixamo-like tree; a joint's neighbourhood is itself, its parent and grandparent, its
// children and grandchildren (3 to 7 entries).
inline std::vector<std::vector<int32_t>> mixamo29() {
  const std::vector<int> parent = {-1, 0,  1, 2,  3,  4,  5,  4, 7,  8,  9,  10, 4, 12, 13,
                                   14, 15, 0, 17, 18, 19, 20, 0, 22, 23, 24, 25, 5, 27};
  std::vector<std::vector<int32_t>> nbrs(parent.size());
  for (int e = 0; e < static_cast<int>(parent.size()); ++e) {
    std::vector<int32_t> row = {e};
    if (parent[e] >= 0) {
      row.push_back(parent[e]);
      if (parent[parent[e]] >= 0) row.push_back(parent[parent[e]]);
    }
    for (int c = 0; c < static_cast<int>(parent.size()); ++c) {
      if (parent[c] != e) continue;
      row.push_back(c);
      for (int d = 0; d < static_cast<int>(parent.size()); ++d)
        if (parent[d] == c) row.push_back(d);
    }
    std::sort(row.begin(), row.end());
    row.erase(std::unique(row.begin(), row.end()), row.end());
    nbrs[e] = row;
  }
  return nbrs;
}

}  // namespace sb::test::parity
