// Pyramid arithmetic of SPEC §5/§9 and the §4 linear resampling. Integer 4L/3 equals the reference's
// double L x (1/0.75) floor for these sizes; the blend code's rate 1.333 is a double product.
// Checked by tests/io/test_pyramid.cpp.
#include "io/pyramid.h"

#include <algorithm>
#include <cmath>

#include "base/check.h"

namespace sb::io {

namespace {
long long next_level(long long L, PyramidRate rate) {
  long long n =
      rate == PyramidRate::ganimator ? (4 * L) / 3 : static_cast<long long>(std::floor(static_cast<double>(L) * 1.333));
  if (n == L) ++n;
  return n;
}

std::vector<int> raw_levels(int T, PyramidRate rate) {
  std::vector<int> v;
  long long L = T / 5;
  if (L < 1) return v;
  while (L < T) {
    v.push_back(static_cast<int>(L));
    L = next_level(L, rate);
  }
  v.push_back(T);
  return v;
}
}  // namespace

std::vector<int> pyramid_lengths(int T, PyramidRate rate) {
  SB_CHECK(T >= 15, "[pyramid] a clip of {} frames is too short: the coarsest level floor(T/5) must be >= 3 (T >= 15)",
           T);
  return raw_levels(T, rate);
}

int stage_count(const std::vector<int>& lengths, int stages, PyramidRate rate) {
  SB_CHECK(!lengths.empty() && stages >= 1, "[pyramid] no clips or no stages");
  int S = stages;
  for (int T : lengths) S = std::min<int>(S, static_cast<int>(pyramid_lengths(T, rate).size()));
  return S;
}

std::vector<int> training_levels(int T, int S, PyramidRate rate) {
  std::vector<int> v = pyramid_lengths(T, rate);
  SB_CHECK(static_cast<int>(v.size()) >= S, "[pyramid] T = {} gives {} levels, fewer than S = {}", T, v.size(), S);
  return std::vector<int>(v.end() - S, v.end());
}

static bool try_inference(int T, int S, PyramidRate rate, std::vector<int>* out) {
  if (T < 3) return false;
  std::vector<int> v = raw_levels(T, rate);  // floor(T/5) may be < 3 here: such levels are dropped below
  if (v.empty()) v = {T};
  if (static_cast<int>(v.size()) > S) v.erase(v.begin(), v.end() - S);
  while (!v.empty() && v.front() < 3) v.erase(v.begin());
  while (static_cast<int>(v.size()) < S) {
    const int L = (3 * v.front()) / 4;
    if (L < 3) return false;
    v.insert(v.begin(), L);
  }
  if (out) *out = v;
  return true;
}

std::vector<int> inference_levels(int T_out, int S, PyramidRate rate) {
  SB_CHECK(S >= 1, "[pyramid] S must be >= 1");
  std::vector<int> v;
  if (try_inference(T_out, S, rate, &v)) return v;
  int minT = std::max(T_out, 1);
  while (!try_inference(minT, S, rate, nullptr) && minT < (1 << 24)) ++minT;
  SB_FAIL("[pyramid] an output of {} frames cannot fill {} stages; the minimum length is {} frames", T_out, S, minT);
}

Eigen::MatrixXd resample_frames_linear(const Eigen::MatrixXd& x, int L_out) {
  const int L_in = static_cast<int>(x.cols());
  SB_CHECK(L_in >= 1 && L_out >= 1, "[resample] lengths must be >= 1 (got {} -> {})", L_in, L_out);
  Eigen::MatrixXd y(x.rows(), L_out);
  const double scale = static_cast<double>(L_in) / L_out;
  for (int j = 0; j < L_out; ++j) {
    const double src = std::max(0.0, scale * (j + 0.5) - 0.5);
    const int i0 = std::min(static_cast<int>(std::floor(src)), L_in - 1);
    const int i1 = std::min(i0 + 1, L_in - 1);
    const double w = src - i0;
    y.col(j) = (1 - w) * x.col(i0) + w * x.col(i1);
  }
  return y;
}

}  // namespace sb::io
