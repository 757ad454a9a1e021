// Differentiable feature decoding, forward kinematics and the contact loss (model/net/kinematics.h).
#include "model/net/kinematics.h"

namespace sb::model {

using namespace sb::ops;

Tensor rotation_from_6d(const Tensor& r6, bool rows_layout) {
  SB_CHECK(r6.dim() >= 1 && r6.size(-1) == 6, "[kinematics] expected (..., 6) rotations, got {}", r6.describe());
  Tensor a, b;
  if (rows_layout) {
    a = slice(r6, -1, 0, 3);
    b = slice(r6, -1, 3, 6);
  } else {
    a = slice(r6, -1, 0, 6, 2);  // R00 R10 R20: the first column
    b = slice(r6, -1, 1, 6, 2);  // R01 R11 R21
  }
  Tensor x = normalize(a, -1, 1e-8);
  Tensor z = normalize(cross(x, b, -1), -1, 1e-8);
  Tensor y = cross(z, x, -1);
  const int64_t ax = rows_layout ? -2 : -1;  // rows of R, or its columns
  return concat({unsqueeze(x, ax), unsqueeze(y, ax), unsqueeze(z, ax)}, ax);
}

Tensor joint_positions(const Tensor& f, const KinematicSkeleton& sk, double begin_x, double begin_z, bool rows_layout) {
  const int J = sk.joints(), nc = static_cast<int>(sk.contacts.size());
  SB_CHECK(f.dim() == 2 && f.size(0) == 6 * (J + nc + 1), "[kinematics] expected features ({}, L), got {}",
           6 * (J + nc + 1), f.describe());
  SB_CHECK(sk.offsets.defined() && sk.offsets.shape() == Shape({J, 3}), "[kinematics] expected offsets ({}, 3)", J);
  const int64_t L = f.size(1);
  // (J*6, L) -> (L, J, 6) -> (L, J, 3, 3)
  Tensor r6 = permute(reshape(slice(f, 0, 0, 6 * J), {J, 6, L}), {2, 0, 1});
  Tensor R = rotation_from_6d(r6, rows_layout);
  const int64_t rb = 6 * (J + nc);
  Tensor dx = squeeze(slice(f, 0, rb, rb + 1), 0), hy = squeeze(slice(f, 0, rb + 1, rb + 2), 0),
         dz = squeeze(slice(f, 0, rb + 2, rb + 3), 0);
  // x_0 = begin, x_t = x_{t-1} + dx_t: begin + cumsum(dx) - dx_0.
  Tensor px = add(sub(cumsum(dx, 0), slice(dx, 0, 0, 1)), begin_x);
  Tensor pz = add(sub(cumsum(dz, 0), slice(dz, 0, 0, 1)), begin_z);
  Tensor root = concat({unsqueeze(px, 1), unsqueeze(hy, 1), unsqueeze(pz, 1)}, 1);  // (L, 3)
  // Depth 0 is the root; depth d: G = G_parent R, P = P_parent + G_parent o, all joints of a depth at once
  // (the same products and sums per joint as a joint-by-joint recursion, so the same bits).
  const FkLevels& lv = sk.levels();
  Tensor G = slice(R, 1, 0, 1);   // (L, 1, 3, 3)
  Tensor P = unsqueeze(root, 1);  // (L, 1, 3)
  std::vector<Tensor> by_depth = {P};
  for (size_t d = 1; d < lv.joints.size(); ++d) {
    Tensor Gp = index_select(G, 1, lv.parent_pos[d]);  // (L, n, 3, 3)
    Tensor Pp = index_select(P, 1, lv.parent_pos[d]);  // (L, n, 3)
    P = add(Pp, squeeze(matmul(Gp, lv.offsets[d]), -1));
    G = matmul(Gp, index_select(R, 1, lv.joints[d]));
    by_depth.push_back(P);
  }
  Tensor all = by_depth.size() == 1 ? by_depth[0] : concat(by_depth, 1);  // (L, J, 3), depth order
  return index_select(all, 1, lv.order);                                  // (L, J, 3), joint order
}

const FkLevels& KinematicSkeleton::levels() const {
  SB_CHECK(offsets.defined(), "[kinematics] the skeleton has no offsets");
  if (levels_ && levels_for_.impl_ptr() == offsets.impl_ptr()) return *levels_;
  const int J = joints();
  std::vector<int> depth(J, 0), pos(J, 0);
  std::vector<std::vector<int64_t>> members(1, std::vector<int64_t>{0});
  for (int i = 1; i < J; ++i) {
    const int p = parents[i];
    SB_CHECK(p >= 0 && p < i, "[kinematics] joint {} has parent {}; expected a lower index", i, p);
    depth[i] = depth[p] + 1;
    if (static_cast<int>(members.size()) <= depth[i]) members.resize(depth[i] + 1);
    pos[i] = static_cast<int>(members[depth[i]].size());
    members[depth[i]].push_back(i);
  }
  auto lv = std::make_shared<FkLevels>();
  const Device dev = offsets.device();
  std::vector<int64_t> order(J);
  int64_t at = 0;
  for (size_t d = 0; d < members.size(); ++d) {
    std::vector<int64_t> ppos;
    for (int64_t j : members[d]) {
      order[j] = at++;
      ppos.push_back(d == 0 ? 0 : pos[parents[j]]);
    }
    Tensor ids = from_indices(members[d]);
    lv->joints.push_back(ids.to(dev));
    lv->parent_pos.push_back(from_indices(ppos).to(dev));
    const int64_t n = static_cast<int64_t>(members[d].size());
    lv->offsets.push_back(reshape(index_select(offsets.detach(), 0, ids), {n, 3, 1}).contiguous());
  }
  lv->order = from_indices(order).to(dev);
  levels_ = lv;
  levels_for_ = offsets;
  return *levels_;
}

Tensor contact_loss(const Tensor& f, const KinematicSkeleton& sk, double begin_x, double begin_z, bool paper_form,
                    bool rows_layout) {
  const int J = sk.joints(), nc = static_cast<int>(sk.contacts.size());
  SB_CHECK(nc > 0, "[contact_loss] the skeleton has no contact joints");
  const int64_t L = f.size(1);
  Tensor pos = joint_positions(f, sk, begin_x, begin_z, rows_layout);
  Tensor total;
  for (int c = 0; c < nc; ++c) {
    Tensor pj = squeeze(slice(pos, 1, sk.contacts[c], sk.contacts[c] + 1), 1);  // (L, 3)
    Tensor label = squeeze(slice(f, 0, 6 * (J + c), 6 * (J + c) + 1), 0);       // (L)
    Tensor term;
    if (L > 1) {
      Tensor step = sub(slice(pj, 0, 1, L), slice(pj, 0, 0, L - 1));  // (L-1, 3)
      Tensor v = norm_over(step, 1);                                  // v_{j,t} for t >= 1; v_{j,0} = 0
      Tensor w = paper_form ? sigmoid(slice(label, 0, 1, L)) : sigmoid(mul(add(slice(label, 0, 1, L), -0.5), 12.0));
      term = sum(mul(paper_form ? square(v) : v, w));
    } else {
      term = zeros({}, f.dtype(), f.device());
    }
    total = total.defined() ? add(total, term) : term;
  }
  return mul(total, 1.0 / static_cast<double>(L * nc));
}

ContactBatch contact_batch(std::vector<KinematicSkeleton> skeletons, std::vector<double> begin_x,
                           std::vector<double> begin_z) {
  SB_CHECK(!skeletons.empty(), "[contact_loss] expected at least one motion");
  SB_CHECK(begin_x.size() == skeletons.size() && begin_z.size() == skeletons.size(),
           "[contact_loss] expected {} begin positions, got {} and {}", skeletons.size(), begin_x.size(),
           begin_z.size());
  std::vector<Tensor> offs;
  for (size_t j = 0; j < skeletons.size(); ++j) {
    const KinematicSkeleton& sk = skeletons[j];
    SB_CHECK(sk.parents == skeletons[0].parents && sk.contacts == skeletons[0].contacts,
             "[contact_loss] motion {} has another joint tree or other contacts than motion 0", j);
    SB_CHECK(sk.offsets.defined() && sk.offsets.shape() == Shape({sk.joints(), 3}),
             "[contact_loss] motion {}: expected offsets ({}, 3)", j, sk.joints());
    offs.push_back(unsqueeze(sk.offsets.detach(), 0));
  }
  ContactBatch b;
  {
    NoGradGuard ng;
    b.offsets = (offs.size() == 1 ? offs[0] : concat(offs, 0)).contiguous();
  }
  b.skeletons = std::move(skeletons);
  b.begin_x = std::move(begin_x);
  b.begin_z = std::move(begin_z);
  return b;
}

Tensor contact_loss_batch(const Tensor& F, const Segs& segs, const ContactBatch& batch, double scale, bool paper_form,
                          bool rows_layout, bool fused) {
  const int64_t n = segs->count();
  SB_CHECK(static_cast<int64_t>(batch.skeletons.size()) == n, "[contact_loss] expected {} motions, got {}", n,
           batch.skeletons.size());
  auto composite = [segs, batch, scale, paper_form, rows_layout](const Tensor& f) {
    const int64_t C = ragged_channels("contact_loss", f, segs);
    Tensor flat = reshape(f, {-1}), total;
    for (int64_t j = 0; j < segs->count(); ++j) {
      const int64_t L = segs->len[j], st = segs->start[j];
      Tensor fj = reshape(slice(flat, 0, C * st, C * (st + L)), {C, L});
      Tensor cj =
          mul(contact_loss(fj, batch.skeletons[j], batch.begin_x[j], batch.begin_z[j], paper_form, rows_layout), scale);
      total = total.defined() ? add(total, cj) : cj;
    }
    return total;
  };
  if (!fused) return composite(F);
  const KinematicSkeleton& sk0 = batch.skeletons[0];
  ContactLossSpec spec{sk0.parents, sk0.contacts, paper_form, rows_layout};
  return fused_contact_loss(F, segs, batch.offsets, spec, scale, composite);
}

}  // namespace sb::model
