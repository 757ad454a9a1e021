// Pose distance in body heights: each frame as its joints' world positions relative to the root, turned
// about +Y so that the root's heading is 0 (model/infer/crossfade.h's heading), divided by the skeleton's body
// height; two frames are as far apart as the mean over joints of the Euclidean distance of their
// positions. Unlike the SPEC §10 patch costs on 6D features (where every model so far covers 100 %),
// this reads in centimetres of a real body, so it tells a close copy from a loose one. Used by `eval`
// (the nearest-pose distance of each part to the clip it plays and to the other clips, and pose coverage)
// and by the robust foot fix's final check. Checked by tests/model/test_pose_distance.cpp.
#pragma once
#include <Eigen/Dense>
#include <vector>

#include "io/fk.h"
#include "io/motion.h"

namespace sb::model {

// A clip frame counts as covered by an output part when some frame of the part is within this distance.
constexpr double kPoseCoverageThreshold = 0.05;  // body heights (about 8.5 cm on a 1.7 m body)

// The height of the rest pose (every rotation the identity): top minus bottom joint along +Y, or the
// largest extent of the rest pose's box when it is flat (a quadruped lying along +Z); never below 1 mm.
double body_height(const io::Skeleton& sk);

// 3J x T: column t holds frame t's root-relative, heading-free joint positions divided by `height`.
Eigen::MatrixXd pose_frames(const io::FkResult& fk, double height);

// Distance of column i of a to column u of b (same joint count): mean over joints of |a_j - b_j|.
double pose_distance(const Eigen::MatrixXd& a, int i, const Eigen::MatrixXd& b, int u);

// For every column of a, the distance to its nearest column of b, and for every column of b, to its
// nearest column of a. Threaded over rows with OpenMP; exact minima, so independent of the thread count.
struct NearestPoses {
  std::vector<double> a_to_b, b_to_a;
};
NearestPoses nearest_poses(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);

}  // namespace sb::model
