// The fused contact loss (SPEC §7): 6D rotations -> matrices, forward kinematics along each contact
// joint's chain, foot velocities weighted by the sigmoid of the contact label, and the sums over frames,
// contacts and motions, for every motion (segment) of a ragged feature tensor in one forward kernel and
// one backward kernel. The arithmetic of a frame is kernels/contact_loss_core.h, which both backends
// compile. Checked by tests/kernels/test_contact_loss.cpp (against the composite of model/net/kinematics.h,
// thread determinism), tests/model/test_contact_loss_fused.cpp (gradcheck, training losses) and on the GPU
// by tests/parity/parity_table.cpp.
#pragma once
#include <cstdint>

#include "kernels/host_device.h"
#include "kernels/kernel_list.h"
#include "kernels/segments.h"

namespace sb::kern {

// The chains of the contact joints, passed by value (host arrays, copied into the CUDA launch's
// parameters). Features of segment k are the (C x L_k) block of kernels/segments.h with
// C = 6 (J + contacts + 1): joint j's 6D rotation in channels 6j..6j+5, contact c's label in channel
// 6 (J + c), the root's dx, height and dz in channels 6 (J + contacts) + 0, 1, 2.
constexpr int kContactMaxContacts = 8;
constexpr int kContactMaxPath = 24;   // joints on a chain, root and contact joint included
constexpr int kContactThreads = 512;  // the forward's one block; its sum tree is the CPU's too (a power of two)
struct ContactChains {
  int64_t joints = 0;  // J
  int contacts = 0;    // nc, 1..kContactMaxContacts
  // Chain of contact c: path_len[c] joints path[c][0] = 0 (the root), ..., path[c][path_len[c] - 1] = its
  // joint, each the parent of the next.
  int path_len[kContactMaxContacts] = {};
  int path[kContactMaxContacts][kContactMaxPath] = {};
  bool rows_layout = true;  // 6D layout: [R00 R01 R02 R10 R11 R12], else columns [R00 R01 R10 R11 R20 R21]
  bool paper_form = false;  // Eq. 3: ||v||^2 sigmoid(c); else ||v|| sigmoid(12 (c - 0.5))
  SB_HOST_DEVICE int64_t channels() const { return 6 * (joints + contacts + 1); }
};

// The host-side checks both backends run first: chains within the bounds above and rooted at joint 0,
// a well-formed host table of non-empty segments. Defined in kernels/cpu/contact_loss.cpp.
void check_contact_loss_args(const ContactChains& g, const Segments& s);

// contact_loss_forward: for segment k of length L (offsets: (count, J, 3), segment k's joint offsets),
//   seg_loss[k] = 1/(L nc) sum_{t>=1} sum_c g(v_{c,t}) w(label_{c,t}),  v_{c,t} = ||p_c(t) - p_c(t-1)||,
//   g(v) = v, w = sigmoid(12 (label - 0.5)) (every_stage) or g(v) = v^2, w = sigmoid(label) (paper),
//   out[0] = scale * sum_k seg_loss[k] (segments in order), and local (total x nc x 3) the contact joints'
//   positions relative to the root at every frame (what the backward reads). The root's begin position
//   cancels in every velocity, so it is no argument. Sums: per segment, each of kContactThreads lanes adds
//   its frames t = 1 + lane, 1 + lane + kContactThreads, ... in order, the lanes meet in a fixed tree; then
//   the segments are added in order.
// contact_loss_backward: gf (C x total) = d(gout[0] * out[0]) / d features, every element written (0 where
//   out does not depend on it). gout is one element (a device pointer on the GPU, read there).
#define SB_CONTACT_LOSS_KERNELS(X, T)                                                                                  \
  X(T, FLOATS, void, contact_loss_forward, "contact_loss",                                                             \
    (const ContactChains& g, const Segments& s, const T* f, const T* offsets, T scale, T* local, T* seg_loss, T* out)) \
  X(T, FLOATS, void, contact_loss_backward, "contact_loss",                                                            \
    (const ContactChains& g, const Segments& s, const T* f, const T* offsets, const T* local, const T* gout, T scale,  \
     T* gf))

SB_DECLARE_CPU_KERNELS(SB_CONTACT_LOSS_KERNELS)
namespace gpu {
SB_DECLARE_GPU_KERNELS(SB_CONTACT_LOSS_KERNELS)
}  // namespace gpu

}  // namespace sb::kern
