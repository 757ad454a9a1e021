// The raw BVH file: hierarchy (joints with their own offsets, channel lists and End Sites) and the motion
// values exactly as stored, plus the reader (strict or lenient) and the writer. Nothing here knows about
// families, units or features: that is io/clip.h. Checked by tests/io/test_bvh_files.cpp (every shared
// file, round trips) and tests/io/test_bvh_fuzz.cpp (corrupted copies).
#pragma once
#include <Eigen/Dense>
#include <string>
#include <string_view>
#include <vector>

#include "io/rotations.h"

namespace sb::io {

enum class ChannelType : unsigned char { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };
inline bool is_rotation(ChannelType c) { return c >= ChannelType::Xrotation; }
inline int channel_axis(ChannelType c) { return static_cast<int>(c) % 3; }
const char* channel_name(ChannelType c);

struct BvhJoint {
  std::string raw_name;  // as written in the file (namespaces included), used when writing back
  std::string name;      // namespace stripped up to the last ':' (SPEC §2), used for matching
  int parent = -1;       // index into BvhSkeleton::joints, lower than the joint's own (depth-first order)
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<ChannelType> channels;       // in file order, 0..6 of them, no repeats
  std::vector<Eigen::Vector3d> end_sites;  // End Site offsets (kept: dropping them tilts hands and feet)
  int first_channel = 0;                   // column of its first channel in a frame line
  int line = 0;                            // line of its ROOT/JOINT keyword, for messages
  // An FBX/glTF/Collada joint's world rest orientation in its file (io/scene_reader.h; identity for a BVH):
  // not in BVH text, kept with the rig so a glTF output restores the file's rest pose (io/gltf_writer.h).
  Eigen::Matrix3d scene_rest = Eigen::Matrix3d::Identity();

  bool has_position_channels() const;
  int rotation_channel_count() const;
  // The joint's Euler order: its rotation channels in file order, missing axes appended (x, y, z).
  EulerOrder rotation_order() const;
};

struct BvhSkeleton {
  std::vector<BvhJoint> joints;  // depth-first file order; joints[0] is the root
  int num_channels = 0;
  // Sets each joint's first_channel (frame-line column) and num_channels from the channel lists.
  void assign_columns();
  std::vector<std::vector<int>> children() const;
  int find(const std::string& stripped_name) const;  // -1 if absent
};

struct BvhData {
  std::string path;  // for messages
  BvhSkeleton skeleton;
  int frames = 0;         // frames actually held in `values`
  int header_frames = 0;  // what `Frames:` said
  double frame_time = 0;
  std::vector<double> values;  // frames x num_channels, row-major, in file units and degrees
  // Empty for a BVH. A scene file read for loading (SceneChoice::euler_channels false, io/scene_reader.h):
  // every joint's local rotation per frame, frames x joints, the scene reader's own matrices; its rotation
  // channels in `values` are then NaN (the position channels hold their numbers), so that load_clip takes the
  // matrices without an Euler round trip. fill_euler_channels() turns them into the channels.
  std::vector<Eigen::Matrix3d> rotations;
  std::vector<std::string> warnings;

  const double* frame(int t) const { return values.data() + static_cast<size_t>(t) * skeleton.num_channels; }
  double* frame(int t) { return values.data() + static_cast<size_t>(t) * skeleton.num_channels; }
  // Joint j's local rotation in frame t: the carried matrix, else its rotation channels (joint_local_rotation).
  Eigen::Matrix3d local_rotation(int t, int j) const;
};

struct BvhReadOptions {
  // strict (bvh_strict = true): `Frames:` must equal the data lines. lenient: use the smaller count, drop
  // a truncated last line, and warn.
  bool strict = true;
};

// Parses BVH text; `path` only names the source in messages. Throws sb::Error "[bvh] PATH:LINE: problem".
BvhData parse_bvh(std::string_view text, const std::string& path, const BvhReadOptions& opt = {});
BvhData read_bvh(const std::string& path, const BvhReadOptions& opt = {});

// Writes the skeleton with each joint's own channels, orders, offsets and End Sites, and the values with
// %.6f; Frame Time with 7 significant digits.
std::string format_bvh(const BvhData& bvh);
// The two parts of it, for writing a long motion in pieces: the text up to and including "Frame Time:"
// (b.values unused), and the lines of `frames` frames of `channels` values appended to `o`.
std::string format_bvh_header(const BvhData& b);
void format_bvh_frames(std::string& o, const double* values, int frames, int channels);
void write_bvh(const std::string& path, const BvhData& bvh);

// Local transform of joint j in frame values f with BVH semantics: rotation = product of its rotation
// channels in file order; translation = position channels where present (absolute, as every exporter
// writes them), else its OFFSET.
Eigen::Matrix3d joint_local_rotation(const BvhJoint& j, const double* f);
Eigen::Vector3d joint_local_translation(const BvhJoint& j, const double* f);

// A BvhData carrying `rotations` as rotation channels: each joint's channels get the SPEC §9 decomposition of
// its matrix in the joint's own order (matrix_to_euler), and `rotations` is emptied. Nothing changes without them.
// The BVH and glTF writers call it on a copy when they are given carried rotations.
void fill_euler_channels(BvhData& b);

// World positions of every joint in every frame (frames x joints), file units, BVH semantics (position
// channels replace offsets on any joint that has them). Used by round-trip checks and the unit rule.
std::vector<Eigen::Vector3d> bvh_world_positions(const BvhData& bvh);

}  // namespace sb::io
