// Pyramid lengths (SPEC §5) and level resampling (SPEC §4 linear, align_corners = False), plus the
// inference-length extension of SPEC §9. Checked by tests/io/test_pyramid.cpp against the SPEC's table.
#pragma once
#include <Eigen/Dense>
#include <vector>

namespace sb::io {

enum class PyramidRate { ganimator, blend_code };  // 4/3 in integer arithmetic | x1.333 in double

// All levels of pyr(T), coarse to fine: L_1 = floor(T/5), then L <- floor(4L/3) (+1 if unchanged) until a
// value >= T, which is replaced by T. Throws when L_1 < 3.
std::vector<int> pyramid_lengths(int T, PyramidRate rate = PyramidRate::ganimator);
// S = min(stages, min_k |pyr(T_k)|).
int stage_count(const std::vector<int>& lengths, int stages = 7, PyramidRate rate = PyramidRate::ganimator);
// The S finest levels of pyr(T) (training: longer pyramids drop their coarsest levels).
std::vector<int> training_levels(int T, int S, PyramidRate rate = PyramidRate::ganimator);
// SPEC §9: pyr(T_out) limited to S levels; shorter pyramids are extended at the coarse end by
// L <- floor(3L/4) while L >= 3; throws, stating the minimum length, when S levels cannot be reached.
std::vector<int> inference_levels(int T_out, int S, PyramidRate rate = PyramidRate::ganimator);

// Linear resampling along columns (C x L_in -> C x L_out), SPEC §4, in double: the plain-matrix
// statement of the rule (tests/io/test_pyramid.cpp). Not the differentiable, ragged engine op
// ops::resample_linear (engine/ops.h), which training and inference use.
Eigen::MatrixXd resample_frames_linear(const Eigen::MatrixXd& x, int L_out);

}  // namespace sb::io
