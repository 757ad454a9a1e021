// The patch metrics of SPEC §10 on feature sequences, in FP64: per-frame costs c(s, u) = |f^A_s - f^B_u|,
// window costs gc(i, j, k) = sum_t c(i+t, k+t) read off diagonal prefix sums, coverage in both directions
// (window 30, threshold 2.0), the global diversity DP (segments of >= 30 frames copied from the GT) and
// local diversity (window 15). Each kernel is O(La·Lb); the cost and window kernels are threaded with
// OpenMP over independent rows, the DP (sequential in its frames) is not, and patch_scores_batch runs
// whole (generated, GT) pairs in parallel. Every result is written to its own slot and combined in index
// order (min is exact), so the numbers do not depend on the thread count. Checked by tests/model/test_metrics.cpp
// (self-coverage, shifted copies, the DP against brute force on a toy cost matrix); speed in bench/bench_eval.cpp.
#pragma once
#include <Eigen/Dense>
#include <cstdint>
#include <vector>

namespace sb::model {

constexpr int64_t kCoverageWindow = 30;
constexpr double kCoverageThreshold = 2.0;
constexpr int64_t kLocalWindow = 15;
constexpr int64_t kDpMinSegment = 30;

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// f_t = all channels but the root block (the last 6 rows); `orthonormalise` re-encodes every joint's 6D
// through its Gram-Schmidt rotation (eval_feats = orthonormalised); contact blocks stay raw.
Eigen::MatrixXd eval_features(const Eigen::MatrixXd& features, int joints, bool orthonormalise = false);

// Diagonal prefix sums of the frame costs of A (d x La) against B (d x Lb): P is (La+1) x (Lb+1) with
// P(0, .) = P(., 0) = 0 and P(i+1, k+1) = P(i, k) + c(i, k).
struct WindowCosts {
  RowMatrix P;
  int64_t rows() const { return P.rows() - 1; }  // La
  int64_t cols() const { return P.cols() - 1; }  // Lb
  // gc(i, j, k): A's frames [i, j) against B's [k, k + j - i).
  double gc(int64_t i, int64_t j, int64_t k) const { return P(j, k + j - i) - P(i, k); }
  // The reverse direction: B's frames [i, j) against A's [k, k + j - i).
  double gc_rev(int64_t i, int64_t j, int64_t k) const { return P(k + j - i, j) - P(k, i); }
};
// The frame costs alone (La x Lb), and the prefix sums built from them.
RowMatrix frame_costs(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);
WindowCosts window_costs(const RowMatrix& costs);
WindowCosts window_costs(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);

// For each window start i = 0 .. n - w - 1 of A (of B when `from_b`), min over k of gc(i, i + w, k) / w,
// k = 0 .. m - w over the other sequence. Empty when n <= w or m < w.
std::vector<double> best_window_costs(const WindowCosts& wc, int64_t w, bool from_b);

struct WindowCount {
  int64_t hits = 0, windows = 0;
  double percent() const;  // 100 · hits / windows (NaN without windows)
};
// Windows whose best cost is below the threshold.
WindowCount count_below(const std::vector<double>& best, double threshold);

// The global diversity DP over A (generated) against B (GT): G(0) = 0, G(l) = inf for 0 < l < min_segment,
// G(i) = min over l <= i - min_segment and k of G(l) + gc(l, i, k). Returns G(La) (the total; divide by La for
// the per-frame value), +inf when no partition into copyable segments exists.
double global_diversity_total(const WindowCosts& wc, int64_t min_segment = kDpMinSegment);

// Everything one (generated, GT) pair contributes: both coverages (window 30, threshold 2), local
// diversity window costs (window 15) and the DP total (+inf when infeasible).
struct PatchScores {
  WindowCount gt2gen, gen2gt;
  double local_sum = 0;
  int64_t local_windows = 0;
  double dp_total = 0;
};
PatchScores patch_scores(const Eigen::MatrixXd& gen, const Eigen::MatrixXd& gt);
// Many pairs, in parallel over pairs (each pair's kernels then run on one thread); results in input order.
std::vector<PatchScores> patch_scores_batch(const std::vector<const Eigen::MatrixXd*>& gens,
                                            const std::vector<const Eigen::MatrixXd*>& gts);

}  // namespace sb::model
