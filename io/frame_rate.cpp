// Frame-rate plans of SPEC §2. auto: exact strides when 1/(30 frametime) is within 0.01 of an integer n
// (frames 0, n, 2n..., ceil(N/n) of them, as GANimator at 60/120 fps), else time sampling t_m = m/30 with
// interpolation. ganimator: halve while the frame time is below 0.0084, then 0.017 s. native: unchanged.
// Checked by tests/io/test_units_fps.cpp (60/120/100 fps counts, interpolation of a known motion).
#include "io/frame_rate.h"

#include <cmath>

#include "base/check.h"

namespace sb::io {

FpsMode parse_fps_mode(const std::string& s) {
  if (s == "auto" || s == "30") return FpsMode::automatic;
  if (s == "ganimator") return FpsMode::ganimator;
  if (s == "native") return FpsMode::native;
  SB_FAIL("[fps] frame-rate mode must be auto (30), ganimator or native, got '{}'", s);
}

FramePlan plan_frame_rate(int N, double ft, FpsMode mode) {
  SB_CHECK(N >= 1, "[fps] no frames to resample");
  FramePlan p;
  auto stride = [&](int n, double new_ft) {
    for (int i = 0; i < N; i += n) {
      p.i0.push_back(i);
      p.i1.push_back(i);
      p.w.push_back(0.0);
    }
    p.frame_time = new_ft;
  };
  if (mode == FpsMode::native) {
    stride(1, ft);
    p.rule = "native (unchanged)";
    return p;
  }
  if (mode == FpsMode::ganimator) {
    int n = 1;
    double t = ft;
    if (t < 0.0084) n *= 2, t *= 2;
    if (t < 0.017) n *= 2, t *= 2;
    stride(n, t);
    p.rule = fmt::format("ganimator (every {} frame{})", n, n > 1 ? "s" : "");
    return p;
  }
  const double r = 1.0 / (30.0 * ft);
  const double n = std::round(r);
  if (std::abs(r - n) < 0.01 && n >= 1) {
    stride(static_cast<int>(n), 1.0 / 30.0);
    p.rule = n == 1 ? "auto (30 fps kept)" : fmt::format("auto (every {}th frame, {:.4g} fps -> 30)", n, 1.0 / ft);
    return p;
  }
  // Not a multiple of 30 fps (100 fps, odd rates, or below 30): sample the clip's time line at m/30.
  const int M = static_cast<int>(std::floor((N - 1) * ft * 30.0 + 1e-9));
  for (int m = 0; m <= M; ++m) {
    const double u = (m / 30.0) / ft;
    int a = static_cast<int>(std::floor(u + 1e-9));
    double w = u - a;
    if (w < 0) w = 0;
    if (a >= N - 1) a = N - 1, w = 0;
    p.i0.push_back(a);
    p.i1.push_back(std::min(a + 1, N - 1));
    p.w.push_back(w);
  }
  p.frame_time = 1.0 / 30.0;
  p.rule = fmt::format("auto (interpolated, {:.4g} fps -> 30)", 1.0 / ft);
  return p;
}

Motion apply_frame_plan(const Motion& s, int J, const FramePlan& p) {
  Motion o;
  o.frame_time = p.frame_time;
  o.frames = p.frames();
  o.rotations.resize(static_cast<size_t>(o.frames) * J);
  o.root_positions.resize(o.frames);
  for (int m = 0; m < o.frames; ++m) {
    const int a = p.i0[m], b = p.i1[m];
    const double w = p.w[m];
    if (w == 0.0) {
      for (int j = 0; j < J; ++j) o.rot(m, j, J) = s.rot(a, j, J);
      o.root_positions[m] = s.root_positions[a];
    } else {
      for (int j = 0; j < J; ++j) o.rot(m, j, J) = slerp_shortest(s.rot(a, j, J), s.rot(b, j, J), w);
      o.root_positions[m] = (1 - w) * s.root_positions[a] + w * s.root_positions[b];
    }
  }
  return o;
}

FrameRange trim_range(int N, double ft, std::optional<double> from_s, std::optional<double> to_s,
                      const std::string& path) {
  FrameRange r{0, N - 1};
  const double dur = (N - 1) * ft;
  if (from_s) {
    SB_CHECK(std::isfinite(*from_s) && *from_s >= 0, "[trim] --from must be a non-negative time in seconds, got {}",
             *from_s);
    SB_CHECK(*from_s <= dur + 1e-9, "[trim] {}: --from {} s is past the end of the clip ({:.3f} s)", path, *from_s,
             dur);
    r.first = static_cast<int>(std::ceil(*from_s / ft - 0.01));  // 1% of a frame: files round their frame time
  }
  if (to_s) {
    SB_CHECK(std::isfinite(*to_s) && *to_s >= 0, "[trim] --to must be a non-negative time in seconds, got {}", *to_s);
    r.last = std::min(N - 1, static_cast<int>(std::floor(*to_s / ft + 0.01)));
  }
  SB_CHECK(r.first <= r.last, "[trim] {}: --from {} s / --to {} s leave no frame", path, from_s.value_or(0.0),
           to_s.value_or(dur));
  return r;
}

}  // namespace sb::io
