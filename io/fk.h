// Forward kinematics in double (SPEC §2 "FK"): G_root = R_root, G_i = G_p R_i, p_i = p_p + G_p o_i, with
// o the skeleton's own scaled offsets and the root placed at its trajectory. The differentiable version
// for the contact loss (engine ops, model layer) must mirror exactly this recursion and joint order.
// Checked by tests/io/test_fk_contacts.cpp (a hand-built two-bone skeleton).
#pragma once
#include <Eigen/Dense>
#include <vector>

#include "io/motion.h"

namespace sb::io {

struct FkResult {
  int frames = 0, joints = 0;
  std::vector<Eigen::Vector3d> positions;  // [t * J + j], metres
  std::vector<Eigen::Matrix3d> globals;    // [t * J + j]
  const Eigen::Vector3d& pos(int t, int j) const { return positions[static_cast<size_t>(t) * joints + j]; }
};

FkResult forward_kinematics(const Skeleton& sk, const Motion& m);
// The check it makes: J rotations and one root position per frame.
void check_fk_sizes(const Skeleton& sk, const Motion& m);

// One frame of it into caller-owned arrays of J globals and positions (the same arithmetic, so the same
// bits): for passes that need a frame or two at a time, not the whole motion's 96 bytes per joint and frame,
// and for the foot fix's IK, which turns a frame's J local rotations `rot` in place.
void forward_kinematics_frame(const Skeleton& sk, const Eigen::Matrix3d* rot, const Eigen::Vector3d& root,
                              Eigen::Matrix3d* globals, Eigen::Vector3d* positions);

// Joint j's world positions over all frames (T x 3).
Eigen::MatrixXd joint_track(const FkResult& fk, int j);

}  // namespace sb::io
