// Loading a BVH (or FBX, glTF, Collada) file into the model's motion representation (SPEC §2): trim, collapse a static
// extra root, choose the skeleton family and kept joints, decide units, convert the frame rate. Every option of the
// SPEC's list that affects loading lives in LoadOptions. Checked by tests/io/test_bvh_files.cpp (per-file
// family, kept joints, scale and frame count).
#pragma once
#include <optional>
#include <string>

#include "io/bvh.h"
#include "io/frame_rate.h"
#include "io/motion.h"
#include "io/scene_reader.h"
#include "io/skeleton_family.h"

namespace sb::io {

struct LoadOptions {
  BvhReadOptions read;              // strict / lenient
  SelectOptions select;             // family, joints, contacts, contact threshold, contact order
  std::string unit_scale = "auto";  // auto | ganimator | <factor>
  FpsMode fps_mode = FpsMode::automatic;
  std::optional<double> from_s, to_s;  // trimming by time (seconds of the source clip)
  char up_axis = 'y';                  // 'y' | 'z' (z-up files are turned to +Y up)
  SceneChoice scene;                   // FBX / glTF / Collada: which skeleton and take (--skeleton, --take)
};

// A BVH file, or by its extension an FBX, glTF 2.0 or Collada file (io/scene_reader.h).
Clip load_clip(const std::string& path, const LoadOptions& opt = {});

// A clip whose motion is made on demand, a block of frames at a time, from the trimmed source frames it
// keeps (the file's numbers, held once): for passes over a long file that need a few frames at a time
// (inspect's contact ratios, convert), where the whole motion as 3x3 matrices would take three times the
// file's numbers again. load_clip is built on it: motion(0, frames()) is its motion, bit for bit.
class StreamedClip {
 public:
  Clip clip;  // all but the motion's frames: clip.motion is empty (frames() and frame_time() tell its size)
  int frames() const { return plan_.frames(); }  // at the effective rate
  double frame_time() const { return plan_.frame_time; }
  // Frames [first, first + count) of the motion at the effective rate.
  Motion motion(int first, int count) const;
  // The source frames (gone after release(): motion() then throws).
  void release();

 private:
  friend struct StreamedClipBuilder;  // io/clip.cpp
  void source_frame(int t, Eigen::Matrix3d* rot, Eigen::Vector3d* root) const;
  BvhData source_;  // trimmed, in file units and degrees (a scene file's rotations as carried matrices)
  FramePlan plan_;
  Eigen::Matrix3d up_ = Eigen::Matrix3d::Identity(), root_rotation_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d root_translation_ = Eigen::Vector3d::Zero();
  double scale_ = 1;
  int root_ = 0;
  bool released_ = false;
};
// A BVH file, or a scene file by its extension (as load_clip).
StreamedClip stream_clip(const std::string& path, const LoadOptions& opt = {});
// Consuming `bvh` (its frames are trimmed in place: no second copy of the numbers).
StreamedClip stream_clip(BvhData&& bvh, const LoadOptions& opt = {});
// A scene file's motion (read_scene's BvhData) as a clip: clip_from_bvh, except that with unit_scale =
// auto the file's own unit (metres) is kept when it gives a plausible hip height (0.3-3 m); otherwise the
// BVH rule decides, as for a BVH of the same numbers (a BVH imported into Blender keeps its numbers as
// metres).
Clip clip_from_scene(BvhData&& bvh, const LoadOptions& opt = {});
Clip clip_from_bvh(const BvhData& bvh, const LoadOptions& opt = {});
// The same, consuming `bvh` (its frames are trimmed in place and released once the motion is built: no
// second copy of the numbers; load_clip reads this way).
Clip clip_from_bvh(BvhData&& bvh, const LoadOptions& opt = {});

// The joints below the collapsed static roots, with their per-clip statistics (exposed for inspect/tests).
struct SourceAnalysis {
  std::vector<int> collapsed;  // static roots collapsed, top first
  int motion_root = 0;
  JointView view;
  double h_file_units = 0;  // median over frames of (root height - lowest joint height)
};
SourceAnalysis analyse_source(const BvhData& bvh, const Eigen::Matrix3d& up);

}  // namespace sb::io
