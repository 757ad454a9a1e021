// Differentiable decoding of motion features (SPEC §2) with engine ops: 6D rotations -> matrices
// (rows or columns layout, Gram-Schmidt with eps 1e-8), the root trajectory integrated from its begin
// position by a cumulative sum, and forward kinematics G_i = G_p R_i, p_i = p_p + G_p o_i — the same
// recursion and joint order as io/fk.h, so the contact loss and the foot-contact fix see the positions
// the exporter writes. The batch form evaluates every motion of a ragged batch at once with the fused
// kernels (engine/ops.h: fused_contact_loss). Checked by tests/model/test_kinematics.cpp (against io's
// double FK, gradchecks) and tests/model/test_contact_loss_fused.cpp (fused against composite).
#pragma once
#include <memory>
#include <vector>

#include "engine/ops.h"

namespace sb::model {

// The joints grouped by depth in the tree, so FK runs one batched step per depth instead of one per joint
// (a few dozen ops per call instead of a few hundred, which is what a GPU step pays for).
struct FkLevels {
  std::vector<Tensor> joints;      // [d], d >= 1: int64 ids of the joints at depth d, ascending
  std::vector<Tensor> parent_pos;  // [d]: int64 position of each one's parent within depth d-1
  std::vector<Tensor> offsets;     // [d]: (n_d, 3, 1) their offsets
  Tensor order;                    // int64 (J): where joint j sits in the depth-ordered concatenation
};

struct KinematicSkeleton {
  std::vector<int> parents;   // kept joints, parents[i] < i
  std::vector<int> contacts;  // joint index of each contact entity, in contact order
  Tensor offsets;             // (J, 3) metres, this motion's own offsets
  int joints() const { return static_cast<int>(parents.size()); }
  // The depth groups for offsets' device and dtype (built on first use; rebuilt if offsets move).
  const FkLevels& levels() const;

 private:
  mutable std::shared_ptr<FkLevels> levels_;
  mutable Tensor levels_for_;  // the offsets tensor levels_ was built from (held, so its identity is unique)
};

// (..., 6) -> (..., 3, 3). rows: r = [R00 R01 R02 R10 R11 R12]; columns: [R00 R01 R10 R11 R20 R21].
Tensor rotation_from_6d(const Tensor& r6, bool rows_layout = true);

// World positions (L, J, 3) of one motion's features (C x L) at its own length.
Tensor joint_positions(const Tensor& features, const KinematicSkeleton& sk, double begin_x, double begin_z,
                       bool rows_layout = true);

// Contact loss of one motion (SPEC §7). every_stage form:
//   (1/(L|F|)) sum_t sum_j v_{j,t} sigmoid(12 (c_{j,t} - 0.5)),  v_{j,0} = 0, v_{j,t} = ||p_{j,t} - p_{j,t-1}||
// paper form (Eq. 3): (1/(L|F|)) sum_j sum_t ||v_{j,t}||^2 sigmoid(c_{j,t}).
Tensor contact_loss(const Tensor& features, const KinematicSkeleton& sk, double begin_x, double begin_z,
                    bool paper_form = false, bool rows_layout = true);

// The motions of a ragged batch as the contact loss sees them: motion j is segment j, with its skeleton
// (one tree for all, each with its own offsets) and begin position.
struct ContactBatch {
  std::vector<KinematicSkeleton> skeletons;  // [j]
  std::vector<double> begin_x, begin_z;      // [j]
  Tensor offsets;                            // (n, J, 3): the skeletons' offsets stacked (the fused kernels read it)
};
// Checks that the skeletons share one tree and contacts, and stacks their offsets (on their device).
ContactBatch contact_batch(std::vector<KinematicSkeleton> skeletons, std::vector<double> begin_x,
                           std::vector<double> begin_z);

// scale * sum_j contact_loss(F_j, skeleton j, begin j), F_j motion j's (C x L_j) block of the flat ragged F
// over segs. fused: one forward and one backward kernel for the whole batch (ops::fused_contact_loss), with
// the per-motion composite as its higher-order fallback; else that composite (the oracle).
Tensor contact_loss_batch(const Tensor& F, const Segs& segs, const ContactBatch& batch, double scale,
                          bool paper_form = false, bool rows_layout = true, bool fused = true);

}  // namespace sb::model
