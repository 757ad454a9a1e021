// Speed of the SPEC §10 patch metrics at the size of a default evaluation: K = 2 motions of 600 frames,
// 200 variations of 2·600 frames each, 168 feature channels (Mixamo), so 400 cost matrices of 1200 x 600
// with both coverages, local diversity and the global DP on each. Synthetic smooth features (the cost
// does not depend on the values). Prints wall time per part and in total. Usage:
// bench_eval [SAMPLES] [GT_FRAMES] [CHANNELS]; numbers in docs/performance.md "Evaluation".
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "model/eval/patch_metrics.h"

#ifdef _OPENMP
#include <omp.h>
#endif

using namespace sb::model;

namespace {
Eigen::MatrixXd smooth(int d, int L, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 0.1);
  Eigen::MatrixXd f(d, L);
  for (int c = 0; c < d; ++c) {
    const double w = 0.02 + 0.01 * (c % 7);
    for (int t = 0; t < L; ++t) f(c, t) = std::sin(w * t + c) + n(rng);
  }
  return f;
}
double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
}  // namespace

int main(int argc, char** argv) {
  const int samples = argc > 1 ? std::atoi(argv[1]) : 200;
  const int T = argc > 2 ? std::atoi(argv[2]) : 600;
  const int d = argc > 3 ? std::atoi(argv[3]) : 168;
#ifdef _OPENMP
  const int threads = omp_get_max_threads();
#else
  const int threads = 1;
#endif
  const Eigen::MatrixXd gt[2] = {smooth(d, T, 1), smooth(d, T, 2)};
  // The evaluation's path: all pairs through patch_scores_batch (parallel over pairs), in batches of 32
  // samples as `skelblend eval` feeds them.
  double t_gen = 0, t_score = 0, checksum = 0;
  const double t0 = now();
  for (int k = 0; k < 2; ++k)
    for (int s0 = 0; s0 < samples; s0 += 32) {
      double a = now();
      std::vector<Eigen::MatrixXd> gens;
      for (int s = s0; s < std::min(samples, s0 + 32); ++s) gens.push_back(smooth(d, 2 * T, 100 + 1000 * k + s));
      std::vector<const Eigen::MatrixXd*> gp, tp;
      for (const auto& g : gens) gp.push_back(&g), tp.push_back(&gt[k]);
      double b = now();
      t_gen += b - a;
      for (const PatchScores& p : patch_scores_batch(gp, tp))
        checksum += p.dp_total + static_cast<double>(p.gt2gen.hits + p.gen2gt.hits) + p.local_sum;
      t_score += now() - b;
    }
  const double total = now() - t0;
  // One pair alone, by kernel (the cost and window kernels threaded inside, the DP sequential).
  const Eigen::MatrixXd g1 = smooth(d, 2 * T, 7);
  double a = now();
  const RowMatrix c = frame_costs(g1, gt[0]);
  double b = now();
  const WindowCosts wc = window_costs(c);
  double e = now();
  checksum += best_window_costs(wc, kCoverageWindow, true)[0];
  double f = now();
  checksum += global_diversity_total(wc);
  double g = now();
  std::printf(
      "| motions x samples | frames (gen x GT) | channels | threads | scoring | total (with synthesis) |"
      " one pair: costs / prefix / one window scan / DP |\n|---|---|---|---|---|---|---|\n");
  std::printf("| 2 x %d | %d x %d | %d | %d | %.2f s | %.2f s | %.1f / %.1f / %.1f / %.1f ms |\n", samples, 2 * T, T, d,
              threads, t_score, total, 1e3 * (b - a), 1e3 * (e - b), 1e3 * (f - e), 1e3 * (g - f));
  std::fprintf(stderr, "checksum %.6f\n", checksum);
  return 0;
}
