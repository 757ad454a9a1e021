// Patch metrics of SPEC §10 (model/eval/patch_metrics.h).
#include "model/eval/patch_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "base/check.h"
#include "io/rotations.h"

namespace sb::model {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
// Rows of A per cost block: fixed, so each block's product is the same whatever the thread count.
constexpr int64_t kCostBlock = 64;
}  // namespace

Eigen::MatrixXd eval_features(const Eigen::MatrixXd& features, int joints, bool orthonormalise) {
  SB_CHECK(features.rows() >= 6 && features.rows() % 6 == 0, "[eval] features have {} channels, not a multiple of 6",
           features.rows());
  SB_CHECK(joints >= 0 && 6 * joints <= features.rows() - 6, "[eval] {} joints do not fit {} channels", joints,
           features.rows());
  Eigen::MatrixXd f = features.topRows(features.rows() - 6);
  if (orthonormalise)
    for (Eigen::Index t = 0; t < f.cols(); ++t)
      for (int j = 0; j < joints; ++j) {
        Eigen::Matrix<double, 6, 1> r = f.block<6, 1>(6 * j, t);
        f.block<6, 1>(6 * j, t) = io::matrix_to_6d(io::sixd_to_matrix(r));
      }
  return f;
}

RowMatrix frame_costs(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  SB_CHECK(a.rows() == b.rows(), "[eval] feature sizes differ: {} vs {} channels", a.rows(), b.rows());
  const int64_t La = a.cols(), Lb = b.cols();
  RowMatrix c(La, Lb);
  // |x - y|^2 = |x|^2 + |y|^2 - 2 x.y, the dot products by blocked matrix products (the O(La·Lb·d) part).
  Eigen::VectorXd na(La), nb(Lb);
  for (int64_t i = 0; i < La; ++i) na(i) = a.col(i).squaredNorm();
  for (int64_t k = 0; k < Lb; ++k) nb(k) = b.col(k).squaredNorm();
  const int64_t blocks = (La + kCostBlock - 1) / kCostBlock;
#pragma omp parallel for schedule(dynamic)
  for (int64_t blk = 0; blk < blocks; ++blk) {
    const int64_t i0 = blk * kCostBlock, n = std::min(kCostBlock, La - i0);
    Eigen::MatrixXd dots = a.middleCols(i0, n).transpose() * b;
    for (int64_t i = 0; i < n; ++i)
      for (int64_t k = 0; k < Lb; ++k) c(i0 + i, k) = std::sqrt(std::max(0.0, na(i0 + i) + nb(k) - 2.0 * dots(i, k)));
  }
  return c;
}

namespace {
// P's border (row 0 and column 0) is zero; the interior is written row by row, so it needs no zero fill
// (a memset of a few MiB per pair was a tenth of an evaluation's time).
void reset_prefix(WindowCosts& wc, int64_t La, int64_t Lb) {
  if (wc.P.rows() != La + 1 || wc.P.cols() != Lb + 1) wc.P.resize(La + 1, Lb + 1);
  wc.P.row(0).setZero();
  for (int64_t i = 1; i <= La; ++i) wc.P(i, 0) = 0;
}
// Adds one row of frame costs to the previous prefix row: each diagonal is an independent running sum.
inline void add_prefix_row(WindowCosts& wc, int64_t i, const double* c, int64_t Lb) {
  const double* prev = &wc.P(i, 0);
  double* row = &wc.P(i + 1, 0);
  for (int64_t k = 0; k < Lb; ++k) row[k + 1] = prev[k] + c[k];
}
// The window costs of one pair on the calling thread, without storing the La x Lb cost matrix: the same
// 64-row block products and cost formula as frame_costs (so the same bits), each block's rows folded
// into the prefix sums as soon as they exist. `wc` is reused across pairs (no page faults per pair).
void fill_window_costs_serial(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, WindowCosts& wc) {
  SB_CHECK(a.rows() == b.rows(), "[eval] feature sizes differ: {} vs {} channels", a.rows(), b.rows());
  const int64_t La = a.cols(), Lb = b.cols();
  reset_prefix(wc, La, Lb);
  Eigen::VectorXd na(La), nb(Lb);
  for (int64_t i = 0; i < La; ++i) na(i) = a.col(i).squaredNorm();
  for (int64_t k = 0; k < Lb; ++k) nb(k) = b.col(k).squaredNorm();
  Eigen::MatrixXd dots;
  std::vector<double> c(static_cast<size_t>(Lb));
  for (int64_t i0 = 0; i0 < La; i0 += kCostBlock) {
    const int64_t n = std::min(kCostBlock, La - i0);
    dots.noalias() = a.middleCols(i0, n).transpose() * b;
    for (int64_t i = 0; i < n; ++i) {
      for (int64_t k = 0; k < Lb; ++k) c[k] = std::sqrt(std::max(0.0, na(i0 + i) + nb(k) - 2.0 * dots(i, k)));
      add_prefix_row(wc, i0 + i, c.data(), Lb);
    }
  }
}
}  // namespace

WindowCosts window_costs(const RowMatrix& costs) {
  const int64_t La = costs.rows(), Lb = costs.cols();
  WindowCosts wc;
  reset_prefix(wc, La, Lb);
  for (int64_t i = 0; i < La; ++i) add_prefix_row(wc, i, &costs(i, 0), Lb);
  return wc;
}

WindowCosts window_costs(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) { return window_costs(frame_costs(a, b)); }

std::vector<double> best_window_costs(const WindowCosts& wc, int64_t w, bool from_b) {
  SB_CHECK(w >= 1, "[eval] window must be >= 1 frame, got {}", w);
  const int64_t n = from_b ? wc.cols() : wc.rows(), m = from_b ? wc.rows() : wc.cols();
  if (n <= w || m < w) return {};
  std::vector<double> best(static_cast<size_t>(n - w), kInf);
  const double inv = 1.0 / static_cast<double>(w);
  if (from_b) {
    // B's window [i, i + w) against A's [k, k + w): P(k + w, i + w) - P(k, i). Walked row by row (k outer,
    // i inner) so every read is contiguous; each thread owns a fixed range of i, and min is exact, so the
    // result does not depend on the thread count.
    constexpr int64_t kChunk = 256;
    const int64_t chunks = (n - w + kChunk - 1) / kChunk;
#pragma omp parallel for schedule(static)
    for (int64_t ch = 0; ch < chunks; ++ch) {
      const int64_t i0 = ch * kChunk, i1 = std::min(n - w, i0 + kChunk);
      double* out = best.data();
      for (int64_t k = 0; k <= m - w; ++k) {
        const double* hi = &wc.P(k + w, w);
        const double* lo = &wc.P(k, 0);
        for (int64_t i = i0; i < i1; ++i) out[i] = std::min(out[i], hi[i] - lo[i]);
      }
    }
  } else {
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < n - w; ++i) {
      double b = kInf;
      const double* hi = &wc.P(i + w, w);
      const double* lo = &wc.P(i, 0);
      for (int64_t k = 0; k <= m - w; ++k) b = std::min(b, hi[k] - lo[k]);
      best[static_cast<size_t>(i)] = b;
    }
  }
  for (double& v : best) v *= inv;
  return best;
}

double WindowCount::percent() const {
  return windows > 0 ? 100.0 * static_cast<double>(hits) / static_cast<double>(windows)
                     : std::numeric_limits<double>::quiet_NaN();
}

WindowCount count_below(const std::vector<double>& best, double threshold) {
  WindowCount c;
  c.windows = static_cast<int64_t>(best.size());
  for (double v : best) c.hits += v < threshold ? 1 : 0;
  return c;
}

double global_diversity_total(const WindowCosts& wc, int64_t min_segment) {
  SB_CHECK(min_segment >= 1, "[eval] DP segments must be >= 1 frame, got {}", min_segment);
  const int64_t La = wc.rows(), Lb = wc.cols();
  if (La < min_segment || Lb < min_segment) return kInf;
  // G(i) = min_{l, k} G(l) + P(i, k + i - l) - P(l, k). With d = k - l (the diagonal),
  // G(i) = min_d [P(i, i + d) + M_d], M_d = min over the admissible l (l <= i - min_segment, l + d in [0, Lb])
  // of G(l) - P(l, l + d); M_d is updated once per new l, so the DP is O(La·(La + Lb)) instead of O(La²·Lb).
  std::vector<double> G(static_cast<size_t>(La + 1), kInf), M(static_cast<size_t>(La + Lb + 1), kInf);
  G[0] = 0;
  auto Md = [&](int64_t d) -> double& { return M[static_cast<size_t>(d + La)]; };
  // Sequential: each step is only O(La + Lb) and depends on the previous ones, so threads would spend
  // more on barriers than on work; evaluations run many DPs in parallel instead (model/eval/evaluation_report.cpp).
  for (int64_t i = min_segment; i <= La; ++i) {
    const int64_t l = i - min_segment;
    const double gl = G[static_cast<size_t>(l)];
    if (gl < kInf) {
      const double* Pl = &wc.P(l, 0);
      for (int64_t d = -l; d <= Lb - l; ++d) Md(d) = std::min(Md(d), gl - Pl[l + d]);
    }
    const double* Pi = &wc.P(i, 0);
    double g = kInf;
    for (int64_t d = -i; d <= Lb - i; ++d) g = std::min(g, Pi[i + d] + Md(d));  // inf + finite stays inf
    G[static_cast<size_t>(i)] = g;
  }
  return G[static_cast<size_t>(La)];
}

namespace {
PatchScores scores_of(const WindowCosts& wc) {
  PatchScores r;
  r.gt2gen = count_below(best_window_costs(wc, kCoverageWindow, true), kCoverageThreshold);
  r.gen2gt = count_below(best_window_costs(wc, kCoverageWindow, false), kCoverageThreshold);
  for (double v : best_window_costs(wc, kLocalWindow, false)) {
    r.local_sum += v;
    r.local_windows += 1;
  }
  r.dp_total = global_diversity_total(wc);
  return r;
}
}  // namespace

PatchScores patch_scores(const Eigen::MatrixXd& gen, const Eigen::MatrixXd& gt) {
  return scores_of(window_costs(gen, gt));
}

std::vector<PatchScores> patch_scores_batch(const std::vector<const Eigen::MatrixXd*>& gens,
                                            const std::vector<const Eigen::MatrixXd*>& gts) {
  SB_CHECK(gens.size() == gts.size(), "[eval] {} generated sequences for {} GT ones", gens.size(), gts.size());
  for (size_t i = 0; i < gens.size(); ++i)  // checked here: nothing may throw inside the parallel loop
    SB_CHECK(gens[i]->rows() == gts[i]->rows(), "[eval] feature sizes differ: {} vs {} channels", gens[i]->rows(),
             gts[i]->rows());
  std::vector<PatchScores> out(gens.size());
  const int64_t n = static_cast<int64_t>(gens.size());
#pragma omp parallel
  {
    WindowCosts wc;  // one prefix buffer per thread, reused for each of its pairs
#pragma omp for schedule(dynamic)
    for (int64_t i = 0; i < n; ++i) {
      fill_window_costs_serial(*gens[i], *gts[i], wc);
      out[static_cast<size_t>(i)] = scores_of(wc);
    }
  }
  return out;
}

}  // namespace sb::model
