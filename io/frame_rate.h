// Frame-rate conversion to 30 fps (SPEC §2 `fps_mode = auto | ganimator | native`) and trimming by time.
// A plan says, for each output frame, which two source frames to blend and with what weight; applying it
// interpolates the root linearly and rotations by shortest-arc slerp. Checked by tests/io/test_units_fps.cpp.
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "io/motion.h"

namespace sb::io {

enum class FpsMode { automatic, ganimator, native };
FpsMode parse_fps_mode(const std::string& s);  // "auto" | "ganimator" | "native"

struct FramePlan {
  std::vector<int> i0, i1;  // source frames per output frame
  std::vector<double> w;    // weight of i1 (0 for exact strides)
  double frame_time = 0;    // effective frame time of the output
  std::string rule;         // for inspect
  int frames() const { return static_cast<int>(i0.size()); }
};

FramePlan plan_frame_rate(int source_frames, double frame_time, FpsMode mode);
Motion apply_frame_plan(const Motion& src, int num_joints, const FramePlan& plan);

// Source frames i with from <= i * frame_time <= to (seconds); throws when that leaves no frame.
struct FrameRange {
  int first = 0, last = 0;  // inclusive
};
FrameRange trim_range(int frames, double frame_time, std::optional<double> from_s, std::optional<double> to_s,
                      const std::string& path);

}  // namespace sb::io
