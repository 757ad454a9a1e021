// Differentiable feature decoding, forward kinematics and the contact loss (model/kinematics.h).
#include "model/kinematics.h"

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
  std::vector<Tensor> G(J), P(J);
  G[0] = squeeze(slice(R, 1, 0, 1), 1);  // (L, 3, 3)
  P[0] = root;
  for (int i = 1; i < J; ++i) {
    const int p = sk.parents[i];
    SB_CHECK(p >= 0 && p < i, "[kinematics] joint {} has parent {}; expected a lower index", i, p);
    Tensor Ri = squeeze(slice(R, 1, i, i + 1), 1);
    G[i] = matmul(G[p], Ri);
    Tensor oi = reshape(slice(sk.offsets, 0, i, i + 1), {3, 1});
    P[i] = add(P[p], squeeze(matmul(G[p], oi), -1));
  }
  std::vector<Tensor> cols;
  for (auto& p : P) cols.push_back(unsqueeze(p, 1));
  return concat(cols, 1);  // (L, J, 3)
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
    Tensor label = squeeze(slice(f, 0, 6 * (J + c), 6 * (J + c) + 1), 0);        // (L)
    Tensor term;
    if (L > 1) {
      Tensor step = sub(slice(pj, 0, 1, L), slice(pj, 0, 0, L - 1));  // (L-1, 3)
      Tensor v = norm_over(step, 1);                                    // v_{j,t} for t >= 1; v_{j,0} = 0
      Tensor w = paper_form ? sigmoid(slice(label, 0, 1, L)) : sigmoid(mul(add(slice(label, 0, 1, L), -0.5), 12.0));
      term = sum(mul(paper_form ? square(v) : v, w));
    } else {
      term = zeros({}, f.dtype(), f.device());
    }
    total = total.defined() ? add(total, term) : term;
  }
  return mul(total, 1.0 / static_cast<double>(L * nc));
}

}  // namespace sb::model
