// Host-side geometry of the skeleton convolution (kernels/skeleton_conv.h): the validation every kernel
// runs first and the transposed neighbour lists. Compiled once; the SIMD variants of the kernels
// (kernels/cpu/skeleton_conv.cpp, one object per width) call these. Checked by the error-message cases of
// tests/kernels/test_skeleton_conv.cpp.
#include <algorithm>
#include <vector>

#include "base/check.h"
#include "kernels/skeleton_conv.h"

namespace sb::kern {

// ---- validation -------------------------------------------------------------------------------------

void check_skeleton_conv_geometry(const SkelConvGeom& g, const Segments& s) {
  SB_CHECK(g.entities_out >= 1 && g.entities_in >= 1, "[skeleton_conv] expected at least one entity, got {} out, {} in",
           g.entities_out, g.entities_in);
  SB_CHECK(g.cout_per >= 1 && g.cin_per >= 1, "[skeleton_conv] expected channels per entity >= 1, got {} out, {} in",
           g.cout_per, g.cin_per);
  SB_CHECK(g.ksize >= 1 && g.ksize % 2 == 1, "[skeleton_conv] expected an odd ksize >= 1, got {}", g.ksize);
  SB_CHECK(g.nbr_ptr != nullptr && g.nbr_idx != nullptr, "[skeleton_conv] expected neighbour lists, got null");
  SB_CHECK(g.nbr_ptr[0] == 0, "[skeleton_conv] expected nbr_ptr[0] = 0, got {}", g.nbr_ptr[0]);
  for (int64_t e = 0; e < g.entities_out; ++e) {
    const int32_t b = g.nbr_ptr[e], end = g.nbr_ptr[e + 1];
    SB_CHECK(end >= b, "[skeleton_conv] expected non-decreasing nbr_ptr, got {} then {} at entity {}", b, end, e);
    for (int32_t n = b; n < end; ++n) {
      const int32_t j = g.nbr_idx[n];
      SB_CHECK(j >= 0 && j < g.entities_in, "[skeleton_conv] expected neighbour ids in [0, {}), got {} for entity {}",
               g.entities_in, j, e);
      SB_CHECK(n == b || j > g.nbr_idx[n - 1],
               "[skeleton_conv] expected ascending neighbour ids, got {} after {} for entity {}", j, g.nbr_idx[n - 1],
               e);
    }
  }
  const int32_t nnz = g.nbr_ptr[g.entities_out];
  if (g.rev_ptr != nullptr) {
    // The transposed lists, when given: ascending readers per input entity, each a true reader, as many
    // entries as nbr_idx; together that makes them exactly the transpose.
    SB_CHECK(g.rev_ptr[0] == 0 && g.rev_ptr[g.entities_in] == nnz,
             "[skeleton_conv] expected rev_ptr to run from 0 to {} (the neighbour entries), got {} to {}", nnz,
             g.rev_ptr[0], g.rev_ptr[g.entities_in]);
    for (int64_t j = 0; j < g.entities_in; ++j) {
      const int32_t b = g.rev_ptr[j], end = g.rev_ptr[j + 1];
      SB_CHECK(end >= b, "[skeleton_conv] expected non-decreasing rev_ptr, got {} then {} at entity {}", b, end, j);
      for (int32_t n = b; n < end; ++n) {
        const int32_t e = g.rev_idx[n];
        SB_CHECK(
            e >= 0 && e < g.entities_out && (n == b || e > g.rev_idx[n - 1]) &&
                std::binary_search(g.nbr_idx + g.nbr_ptr[e], g.nbr_idx + g.nbr_ptr[e + 1], static_cast<int32_t>(j)),
            "[skeleton_conv] expected rev_idx to be the transpose of nbr_idx, got reader {} for input entity {}", e, j);
      }
    }
  }
  SB_CHECK(s.count >= 0, "[skeleton_conv] expected a segment count >= 0, got {}", s.count);
  if (s.count == 0) return;
  SB_CHECK(s.len != nullptr && s.start != nullptr, "[skeleton_conv] expected segment lengths and starts, got null");
  const int64_t pad = (g.ksize - 1) / 2;
  int64_t at = 0;
  for (int64_t k = 0; k < s.count; ++k) {
    SB_CHECK(s.len[k] >= pad + 1,
             "[skeleton_conv] expected segments of at least {} frames for ksize {} (reflect padding), got {} frames "
             "in segment {}",
             pad + 1, g.ksize, s.len[k], k);
    SB_CHECK(s.start[k] == at, "[skeleton_conv] expected segment {} to start at {}, got {}", k, at, s.start[k]);
    at += s.len[k];
  }
  SB_CHECK(s.total == at, "[skeleton_conv] expected segments.total = {} (sum of lengths), got {}", at, s.total);
}

void skeleton_conv_reverse_lists(const SkelConvGeom& g, std::vector<int32_t>* rev_ptr, std::vector<int32_t>* rev_idx) {
  rev_ptr->assign(static_cast<size_t>(g.entities_in + 1), 0);
  for (int32_t q = 0; q < g.nbr_ptr[g.entities_out]; ++q) ++(*rev_ptr)[g.nbr_idx[q] + 1];
  for (int64_t j = 0; j < g.entities_in; ++j) (*rev_ptr)[j + 1] += (*rev_ptr)[j];
  rev_idx->assign(static_cast<size_t>((*rev_ptr)[g.entities_in]), 0);
  std::vector<int32_t> fill(rev_ptr->begin(), rev_ptr->end() - 1);
  for (int64_t e = 0; e < g.entities_out; ++e)  // e ascending, so each reader list comes out ascending
    for (int32_t q = g.nbr_ptr[e]; q < g.nbr_ptr[e + 1]; ++q)
      (*rev_idx)[fill[g.nbr_idx[q]]++] = static_cast<int32_t>(e);
}

}  // namespace sb::kern
