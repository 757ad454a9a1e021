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

// export_bvh a block of frames at a time (convert on a long clip): the output hierarchy once, then the
// values of each block; the same values and checks (the header's when constructed, each block's values
// as they are made).
class BvhExporter {
 public:
  BvhExporter(const Skeleton& sk, const SourceRig& rig, const ExportOptions& opt, double frame_time, int frames,
              const std::string& path = "export");
  const BvhData& header() const { return header_; }  // hierarchy, frame time and count; no values
  // Frames [from, from + count) of `m`, which are frames first.. of the whole output, into `values`
  // (count x header().skeleton.num_channels).
  void frames(const Motion& m, int from, int count, int64_t first, double* values) const;

 private:
  const Skeleton& sk_;
  const SourceRig& rig_;
  ExportOptions opt_;
  std::string path_;
  BvhData header_;
  double su_ = 1, fu_ = 1;
  Eigen::Matrix3d upT_ = Eigen::Matrix3d::Identity();
  std::vector<int> order_;     // kept rig: output joint -> model joint
  std::vector<int> model_of_;  // full rig: source joint -> model joint (-1: dropped)
  bool chain_ = false;         // a collapsed static chain above the motion root
  Eigen::Matrix3d Rc_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d pc_ = Eigen::Vector3d::Zero();
  std::vector<Eigen::Matrix3d> rest_;
};

}  // namespace sb::io
