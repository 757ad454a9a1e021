// The motion as the model sees it (SPEC §2): the kept joints of one skeleton family with their scaled
// offsets, local rotations per frame (the root's is global), the root trajectory in metres, and what
// export needs to rebuild the user's full source rig. Built by io/clip.h, encoded by io/features.h.
#pragma once
#include <Eigen/Dense>
#include <string>
#include <vector>

#include "io/bvh.h"
#include "io/rotations.h"

namespace sb::io {

struct Skeleton {
  std::string family;                    // "mixamo24", ..., "generic", "custom"
  std::vector<std::string> names;        // kept joints in model order (namespace stripped)
  std::vector<int> parents;              // nearest kept ancestor, always a lower index; -1 for the root
  std::vector<Eigen::Vector3d> offsets;  // metres; offsets[0] is the root's rest position (FK ignores it)
  std::vector<EulerOrder> orders;        // each joint's source rotation order (export writes it back)
  std::vector<int> source_index;         // index of each kept joint in SourceRig::bvh.joints
  std::vector<int> contacts;             // kept-joint indices, in contact order
  double contact_threshold = 0.018;      // m/frame at the effective rate

  int num_joints() const { return static_cast<int>(names.size()); }
  int num_contacts() const { return static_cast<int>(contacts.size()); }
  int num_entities() const { return num_joints() + num_contacts() + 1; }  // E = J + n_c + 1
  int num_channels() const { return 6 * num_entities(); }                 // C = 6E
  int index_of(const std::string& name) const;                            // -1 if absent
};

// Frames at the effective rate; rotations[t * J + j] is joint j's local rotation (global for the root).
struct Motion {
  double frame_time = 1.0 / 30.0;
  int frames = 0;
  std::vector<Eigen::Matrix3d> rotations;
  std::vector<Eigen::Vector3d> root_positions;  // metres, world frame (+Y up)

  const Eigen::Matrix3d& rot(int t, int j, int J) const { return rotations[static_cast<size_t>(t) * J + j]; }
  Eigen::Matrix3d& rot(int t, int j, int J) { return rotations[static_cast<size_t>(t) * J + j]; }
};

// The user's source hierarchy, for `export_rig = full` and for exporting in source units.
struct SourceRig {
  BvhSkeleton bvh;                                   // the full parsed hierarchy (raw names, file units, End Sites)
  double unit_scale = 1.0;                           // metres per file unit
  std::vector<int> collapsed;                        // static roots collapsed above the motion root, top first
  int motion_root = 0;                               // index (in bvh.joints) of the joint that became the root
  Eigen::Matrix3d up = Eigen::Matrix3d::Identity();  // file frame -> internal +Y-up frame (up_axis)
  // Per source joint: local rotation of the first frame, the chordal mean over the clip (projected to a
  // rotation), and, for collapsed static roots, their constant translation (file units).
  std::vector<Eigen::Matrix3d> rest_first, rest_mean;
  std::vector<Eigen::Vector3d> rest_translation;
};

// A loaded clip: skeleton + motion at the effective rate + what inspect reports.
struct Clip {
  std::string path;
  Skeleton skeleton;
  Motion motion;
  SourceRig rig;
  double unit_scale = 1.0;
  std::string unit_rule;    // how the scale was decided ("family mixamo24", "generic height rule", ...)
  double hip_height_m = 0;  // median over frames of root height - lowest joint height, metres
  double source_frame_time = 0;
  int source_frames = 0;                  // after trimming, before frame-rate conversion
  std::string fps_rule;                   // how the frame rate was converted
  std::vector<std::string> family_notes;  // why this family (each template's verdict)
  std::vector<std::string> warnings;
};

}  // namespace sb::io
