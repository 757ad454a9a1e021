// The fused contact loss (engine/ops.h, kernels/contact_loss.h): one forward kernel for every motion of a
// ragged batch, which also keeps the contact joints' positions relative to the root, and one backward
// kernel for the gradient with respect to the features. A backward that is itself recorded differentiates
// the caller's composite instead (the higher-order fallback). Checked by tests/kernels/test_contact_loss.cpp
// and tests/model/test_contact_loss_fused.cpp (against model/net/kinematics.h's composite, gradchecks).
#include "engine/op_support.h"
#include "kernels/contact_loss.h"

namespace sb::ops {

using detail::dispatch_float;

namespace {

// The chains of the contact joints from the tree (root first, each joint the parent of the next).
kern::ContactChains contact_chains(const ContactLossSpec& spec) {
  kern::ContactChains g;
  const int J = static_cast<int>(spec.parents.size()), nc = static_cast<int>(spec.contacts.size());
  SB_CHECK(J >= 1 && spec.parents[0] < 0, "[contact_loss] expected a tree rooted at joint 0, got {} joints", J);
  SB_CHECK(nc >= 1 && nc <= kern::kContactMaxContacts, "[contact_loss] expected 1..{} contact joints, got {}",
           kern::kContactMaxContacts, nc);
  for (int i = 1; i < J; ++i)
    SB_CHECK(spec.parents[i] >= 0 && spec.parents[i] < i,
             "[contact_loss] joint {} has parent {}; expected a lower index", i, spec.parents[i]);
  g.joints = J;
  g.contacts = nc;
  g.rows_layout = spec.rows_layout;
  g.paper_form = spec.paper_form;
  for (int c = 0; c < nc; ++c) {
    int j = spec.contacts[c];
    SB_CHECK(j >= 0 && j < J, "[contact_loss] contact {} is joint {}; expected 0..{}", c, j, J - 1);
    std::vector<int> chain;
    for (; j >= 0; j = spec.parents[j]) chain.push_back(j);
    SB_CHECK(static_cast<int>(chain.size()) <= kern::kContactMaxPath,
             "[contact_loss] contact {} lies {} joints deep; the fused kernel takes at most {}", c, chain.size(),
             kern::kContactMaxPath);
    g.path_len[c] = static_cast<int>(chain.size());
    for (size_t i = 0; i < chain.size(); ++i) g.path[c][i] = chain[chain.size() - 1 - i];
  }
  return g;
}

}  // namespace

Tensor fused_contact_loss(const Tensor& features, const Segs& segs, const Tensor& offsets, const ContactLossSpec& spec,
                          double scale, std::function<Tensor(const Tensor& features)> composite) {
  const kern::ContactChains g = contact_chains(spec);
  const int64_t C = ragged_channels("contact_loss", features, segs);
  SB_CHECK(C == g.channels(), "[contact_loss] expected {} channels for {} joints and {} contacts, got {}", g.channels(),
           g.joints, g.contacts, features.describe());
  detail::check_same("contact_loss", features, offsets);
  SB_CHECK(offsets.shape() == Shape({segs->count(), g.joints, 3}),
           "[contact_loss] expected offsets ({}, {}, 3), got {}", segs->count(), g.joints, offsets.describe());
  SB_CHECK(composite != nullptr, "[contact_loss] expected a composite for higher-order gradients");
  const Device dev = features.device();
  const DType dt = features.dtype();
  Tensor fc = features.detach().contiguous(), oc = offsets.detach().contiguous();
  Tensor local = empty({segs->total, g.contacts, 3}, dt, dev), seg = empty({segs->count()}, dt, dev);
  Tensor out = empty({}, dt, dev);
  dispatch_float("contact_loss", dt, [&](auto t) {
    using T = decltype(t);
    SB_KERNEL(dev, contact_loss_forward<T>)
    (g, segs->view(dev), fc.data<T>(), oc.data<T>(), static_cast<T>(scale), local.data<T>(), seg.data<T>(),
     out.data<T>());
  });
  return record(
      "contact_loss", out, {features},
      [features, segs, g, fc, oc, local, scale, composite, dev, dt](const Tensor& gout) -> std::vector<Tensor> {
        if (GradMode::enabled()) {
          // Higher order requested: differentiate the composite (exact, slower).
          Tensor v = composite(features);
          return {grad({v}, {features}, {gout}, true, true)[0]};
        }
        Tensor gf = empty(fc.shape(), dt, dev), go = gout.contiguous();
        dispatch_float("contact_loss", dt, [&](auto t) {
          using T = decltype(t);
          SB_KERNEL(dev, contact_loss_backward<T>)
          (g, segs->view(dev), fc.data<T>(), oc.data<T>(), local.data<T>(), go.data<T>(), static_cast<T>(scale),
           gf.data<T>());
        });
        return {reshape(gf, features.shape())};
      });
}

}  // namespace sb::ops
