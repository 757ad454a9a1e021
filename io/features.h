// The feature matrix of SPEC §2 "Layout": C = 6E rows (E = J + n_c + 1), T columns.
//   rows 6j..6j+5         6D local rotation of joint j (global for the root)
//   rows 6(J+c)..+5       contact c: [label, 0, 0, 0, 0, 0]
//   rows 6(J+n_c)..+5     [dx_t, y_t, dz_t, 0, 0, 0]: world-frame root velocity (m/frame), absolute height
// dx_0 := dx_1; begin = (x_0, z_0) is kept beside the features; decoding integrates x_t = x_{t-1} + dx_t
// from x_0 = begin_x. No normalisation. Checked by tests/io/test_features.cpp (exact inverse on real files).
#pragma once
#include <Eigen/Dense>

#include "io/motion.h"
#include "io/rotations.h"

namespace sb::io {

Eigen::MatrixXd encode_features(const Skeleton& sk, const Motion& m, const Eigen::MatrixXd& contacts,
                                Rot6d layout = Rot6d::rows);
Eigen::Vector2d begin_position(const Motion& m);  // (x_0, z_0)

struct DecodedMotion {
  Motion motion;             // local rotations (Gram-Schmidt decoded), root integrated from begin
  Eigen::MatrixXd contacts;  // n_c x T: channel 0 of each contact entity (not thresholded)
};
DecodedMotion decode_features(const Skeleton& sk, const Eigen::MatrixXd& features, const Eigen::Vector2d& begin,
                              double frame_time, Rot6d layout = Rot6d::rows);

}  // namespace sb::io
