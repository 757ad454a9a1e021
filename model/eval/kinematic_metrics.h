// The kinematic metrics of SPEC §10 on FK world positions (metres, the clip's frame time): L2 velocity
// (|s_{t+1} - s_t| of the joint speeds s_t = |p_t - p_{t-1}|, s_0 = 0) and L2 acceleration (its next
// difference), their transition windows ([c - 15, c + 15) with c = floor(b) - 1 per switch b, clipped; the
// blending code's centre window c = floor(T'/2) without a switch), the joints they are measured on
// (`l2_joints`, per family), peak jerk (the largest third difference |p_{t+3} - 3p_{t+2} + 3p_{t+1} - p_t|
// in a window) and foot skating (mean horizontal speed of a contact joint over its contact frames).
// Checked by tests/model/test_metrics.cpp (an analytic trajectory, a sliding foot, clipping at both ends).
#pragma once
#include <Eigen/Dense>
#include <cstdint>
#include <string>
#include <vector>

#include "io/fk.h"
#include "io/motion.h"

namespace sb::model {

constexpr int64_t kTransitionHalfWindow = 15;

// J x (T - 1) velocity and J x (T - 2) acceleration curves of the listed joints (rows in list order).
struct SpeedCurves {
  Eigen::MatrixXd velocity, acceleration;
};
SpeedCurves speed_curves(const io::FkResult& fk, const std::vector<int>& joints);

// A frame range [begin, end) of a curve; empty when begin >= end.
struct FrameWindow {
  int64_t begin = 0, end = 0;
  int64_t size() const { return end > begin ? end - begin : 0; }
};
// The window of a switch at b on a curve of `length` frames: [c - 15, c + 15), c = floor(b) - 1, clipped.
FrameWindow switch_window(double b, int64_t length);
// The blending code's one window for a motion of `frames` frames: c = floor((frames - 1) / 2), [c - 15,
// c + 15), clipped to a curve of `length` frames.
FrameWindow centre_window(int64_t frames, int64_t length);
// Mean of curves over all rows and the window's columns (NaN for an empty window).
double window_mean(const Eigen::MatrixXd& curves, FrameWindow w);

// The L2 joints of a skeleton (kept-joint indices). mixamo24: blend_code = Hips, LeftForeArm, RightForeArm,
// LeftToe_End, RightToe_End; anatomical = Hips, LeftHand, RightHand, LeftToeBase, RightToeBase. Other
// families: the root, the wrists (the topmost joints of each chain whose name contains "hand"), and the
// distal foot contacts (contacts with no contact below them).
enum class L2Joints { blend_code, anatomical };  // the option l2_joints and eval's --l2-joints
// "blend_code" | "anatomical"; anything else is "[eval] l2_joints must be blend_code or anatomical, got '...'".
L2Joints parse_l2_joints(const std::string& rule);
std::vector<int> l2_joints(const io::Skeleton& sk, L2Joints rule);

// Third-difference magnitudes |p_{t+3} - 3p_{t+2} + 3p_{t+1} - p_t| (m/frame^3) of every joint, for t in the
// window (clipped to [0, T - 3)); peak_jerk is their maximum (0 for an empty window).
std::vector<double> jerk_values(const io::FkResult& fk, FrameWindow w);
double peak_jerk(const io::FkResult& fk, FrameWindow w);
// The same over the listed joints only (the foot fix's check on the joints a leg moves).
std::vector<double> jerk_values(const io::FkResult& fk, FrameWindow w, const std::vector<int>& joints);
double peak_jerk(const io::FkResult& fk, FrameWindow w, const std::vector<int>& joints);
// The q-quantile (nearest rank on the sorted values) of v; NaN when empty.
double quantile(std::vector<double> v, double q);

// Horizontal speed (m/s) summed over the frames t >= 1 in which contact c is labelled (labels(c, t) > 0.5),
// and how many such frames there were, per contact in the skeleton's contact order; of those, the frames
// whose step (3D, m/frame) exceeds the skeleton's contact threshold, which the sources' own labelling would
// call moving: their share says how much of a skating ratio comes from feet moving faster than a planted
// foot ever does (a stance foot sliding fast, or a label on a swinging foot) rather than from a slow drift.
struct SkateSum {
  double speed_sum = 0;
  int64_t frames = 0;
  double moving_speed_sum = 0;    // over the labelled frames whose step exceeds the contact threshold
  int64_t seen = 0;               // frames t >= 1 looked at, labelled or not
  double mean() const;            // NaN without contact frames
  double labelled_share() const;  // frames / seen: how much of the motion the labels call planted
  double moving_share() const;    // moving_speed_sum / speed_sum; NaN without contact frames
  SkateSum& operator+=(const SkateSum& o);
};
std::vector<SkateSum> foot_skating(const io::Skeleton& sk, const io::FkResult& fk, const Eigen::MatrixXd& labels,
                                   double frame_time);

}  // namespace sb::model
