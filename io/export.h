// Export (SPEC §9 "BVH"): a decoded motion back to a BVH of the kept joints, or of the full source
// hierarchy with the joints the model does not carry at their source rest pose. Euler angles in each
// joint's source order, offsets and End Sites in source units (or metres), the effective frame time.
// Checked by tests/io/test_features.cpp (features -> BVH -> read gives the same world positions).
#pragma once
#include <string>

#include "io/bvh.h"
#include "io/motion.h"

namespace sb::io {

enum class ExportRig { full, kept };
enum class DroppedPose { mean, first, zero };
enum class ExportUnits { source, metres };
ExportRig parse_export_rig(const std::string& s);
DroppedPose parse_dropped_pose(const std::string& s);
ExportUnits parse_export_units(const std::string& s);

struct ExportOptions {
  ExportRig rig = ExportRig::full;
  DroppedPose dropped_pose = DroppedPose::mean;
  ExportUnits units = ExportUnits::source;
};

// `m` is a motion of skeleton `sk` (e.g. decode_features(...).motion); `rig` the clip's source rig.
BvhData export_bvh(const Skeleton& sk, const SourceRig& rig, const Motion& m, const ExportOptions& opt,
                   const std::string& path = "export");

}  // namespace sb::io
