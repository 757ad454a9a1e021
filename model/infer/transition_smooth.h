// Transition smoothing of a delivered blend (docs/foot-fix.md, "Transition smoothing"): where the generator's
// switch from one clip to the next is sharper than the clips themselves (peak jerk above their 99th
// percentile), the frames around the switch are smoothed — as little as reaches that jerk, and never by more
// than a stated pose change. Checked by tests/model/test_transition_smooth.cpp.
#pragma once
#include <vector>

#include "io/motion.h"
#include "model/eval/kinematic_metrics.h"

namespace sb::model {

struct TransitionSmoothOptions {
  // The jerk to reach in each switch's window (m/frame^3): the clips' own 99th percentile when run on a
  // model's output (api/output.cpp); a window already at or below it is left as it is.
  double target_jerk = 0;
  // The largest mean change of the window's joint positions allowed, in body heights (as the foot fix's).
  double pose_margin = 0.02;
  // Frames smoothed beyond each side of the measured window, so the change can spread.
  int pad = 8;
  // Limbs smoothed on their own after the whole-body pass when it stops short of the target (0: none).
  int limb_rounds = 4;
};

struct TransitionSmoothWindow {
  double at = 0;                           // the switch (map frame)
  FrameWindow window;                      // frames whose jerk is measured (eval's switch window)
  double jerk_before = 0, jerk_after = 0;  // peak jerk there, m/frame^3
  double pose_change = 0;                  // mean joint displacement over the smoothed frames, body heights
  double strength = 0;                     // 0: untouched; otherwise -log10 of the data weight of the solve
  int limbs = 0;                           // limbs smoothed on their own after the whole-body pass
  bool smoothed = false;
};

struct TransitionSmoothResult {
  io::Motion motion;
  std::vector<TransitionSmoothWindow> windows;
};

// Per switch at `switches[i]` (map frames), the window eval measures (switch_window); if its peak jerk
// exceeds opt.target_jerk, every joint's rotation (as a sign-continuous quaternion) and the root position over
// the window +- opt.pad frames are replaced by the minimiser of sum |third difference|^2 + mu sum |x - raw|^2
// (frames outside fixed), with the largest mu (least change) whose peak jerk reaches the target, or the
// smallest tried that keeps the pose change within the margin; then, while short of the target, the limb
// that places the window's worst joint alone, the same way (opt.limb_rounds limbs at most, the pose change
// always against the frames before smoothing). Windows are processed in order.
TransitionSmoothResult smooth_transitions(const io::Skeleton& sk, const io::Motion& motion,
                                          const std::vector<double>& switches, const TransitionSmoothOptions& opt);

}  // namespace sb::model
