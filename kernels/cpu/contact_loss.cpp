// CPU kernels of the fused contact loss (contract in kernels/contact_loss.h), the reference of the CUDA
// twins: every frame is computed on its own with kernels/contact_loss_core.h (local positions, then the
// frame's terms, then, for the backward, its gradient), in parallel over frames; the sums fold the terms
// in the CUDA block's lane order and tree, so the thread count never changes a bit. Checked by
// tests/kernels/test_contact_loss.cpp.
#include <cstddef>
#include <vector>

#include "base/check.h"
#include "kernels/contact_loss.h"
#include "kernels/contact_loss_core.h"
#include "kernels/parallel.h"

namespace sb::kern {

void check_contact_loss_args(const ContactChains& g, const Segments& s) {
  SB_CHECK(g.joints >= 1, "[contact_loss] expected at least one joint, got {}", g.joints);
  SB_CHECK(g.contacts >= 1 && g.contacts <= kContactMaxContacts, "[contact_loss] expected 1..{} contacts, got {}",
           kContactMaxContacts, g.contacts);
  for (int c = 0; c < g.contacts; ++c) {
    const int n = g.path_len[c];
    SB_CHECK(n >= 1 && n <= kContactMaxPath, "[contact_loss] contact {}: expected a chain of 1..{} joints, got {}", c,
             kContactMaxPath, n);
    SB_CHECK(g.path[c][0] == 0, "[contact_loss] contact {}: expected the chain to start at the root, got joint {}", c,
             g.path[c][0]);
    for (int i = 0; i < n; ++i)
      SB_CHECK(g.path[c][i] >= 0 && g.path[c][i] < g.joints && (i == 0 || g.path[c][i] > g.path[c][i - 1]),
               "[contact_loss] contact {}: chain entry {} is joint {}; expected ascending joints below {}", c, i,
               g.path[c][i], g.joints);
  }
  SB_CHECK(s.count >= 0 && (s.count == 0 || (s.len && s.start)), "[contact_loss] expected segment lengths and starts");
  for (int64_t k = 0; k < s.count; ++k)
    SB_CHECK(s.len[k] >= 1, "[contact_loss] expected non-empty segments, got {} frames in segment {}", s.len[k], k);
}

template <class T>
void contact_loss_forward(const ContactChains& g, const Segments& s, const T* f, const T* offsets, T scale, T* local,
                          T* seg_loss, T* out) {
  check_contact_loss_args(g, s);
  const int64_t C = g.channels(), nc = g.contacts, J = g.joints;
  // Local positions of every frame (independent).
  for (int64_t k = 0; k < s.count; ++k) {
    const int64_t L = s.len[k], st = s.start[k];
    const T* fk = f + C * st;
    const T* off = offsets + k * J * 3;
    T* loc = local + st * nc * 3;
    parallel_for(
        L,
        [&](int64_t t) {
          const contact::Frame<T> fr{fk, L, t};
          for (int c = 0; c < g.contacts; ++c) contact::contact_local(g, c, fr, off, loc + (t * nc + c) * 3);
        },
        64);
  }
  // The frames' terms, then the sums in the CUDA block's order: lane partials, the fixed tree, segments in order.
  std::vector<T> lanes(kContactThreads);
  T total = T(0);
  for (int64_t k = 0; k < s.count; ++k) {
    const int64_t L = s.len[k], st = s.start[k];
    const T* fk = f + C * st;
    const T* loc = local + st * nc * 3;
    std::vector<T> e(static_cast<size_t>(L), T(0));
    parallel_for(
        L - 1,
        [&](int64_t i) {
          e[static_cast<size_t>(i + 1)] = contact::frame_term(g, {fk, L, i + 1}, loc);
        },
        64);
    for (int lane = 0; lane < kContactThreads; ++lane) {
      T acc = T(0);
      for (int64_t t = 1 + lane; t < L; t += kContactThreads) acc += e[static_cast<size_t>(t)];
      lanes[static_cast<size_t>(lane)] = acc;
    }
    for (int h = kContactThreads / 2; h >= 1; h /= 2)
      for (int lane = 0; lane < h; ++lane) contact::fold_step(lanes.data(), lane, h);
    const T loss = lanes[0] * static_cast<T>(1.0 / static_cast<double>(L * nc));
    seg_loss[k] = loss;
    total += loss;
  }
  out[0] = total * scale;
}

template <class T>
void contact_loss_backward(const ContactChains& g, const Segments& s, const T* f, const T* offsets, const T* local,
                           const T* gout, T scale, T* gf) {
  check_contact_loss_args(g, s);
  const int64_t C = g.channels(), nc = g.contacts, J = g.joints;
  for (int64_t k = 0; k < s.count; ++k) {
    const int64_t L = s.len[k], st = s.start[k];
    const T kappa = gout[0] * scale * static_cast<T>(1.0 / static_cast<double>(L * nc));
    const T* fk = f + C * st;
    const T* off = offsets + k * J * 3;
    const T* loc = local + st * nc * 3;
    T* gk = gf + C * st;
    parallel_for(
        L,
        [&](int64_t t) {
          contact::frame_backward(g, {fk, L, t}, off, loc, kappa, gk);
        },
        32);
  }
}

SB_INSTANTIATE_CPU_KERNELS(SB_CONTACT_LOSS_KERNELS)

}  // namespace sb::kern
