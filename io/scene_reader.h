// Reading FBX, glTF 2.0 (.gltf, .glb) and Collada (.dae) clips into the BvhData the BVH reader makes, so every
// later step (trim, family, units, frame rate, export) is the BVH path's (io/clip.h dispatches by file
// extension). FBX and Collada go through Assimp (Debian's libassimp-dev); glTF through skelblend's own reader
// (io/gltf_reader.h), which builds the scene Assimp's glTF2 importer would and falls back to Assimp for what it
// leaves to it (SceneReader chooses). A scene's node transforms become BVH semantics: each joint's world
// rotation relative to its rest pose (the file's node transforms), Euler angles in ZYX order (for load_clip, the
// local rotation matrices instead: SceneChoice::euler_channels), offsets from the
// rest pose in world directions (as a BVH's are), the root's world position as its position channels, in
// metres (the file's declared unit) and +Y up (its declared axes). FBX pivot helper nodes
// ("X_$AssimpFbx$_PreRotation", ...) are folded into the joint X they belong to; a static node above the
// skeleton (the armature object) into the world frame. Checked by tests/io/test_scene_reader.cpp.
#pragma once
#include <string>
#include <vector>

#include "io/bvh.h"

namespace sb::io {

// .fbx, .gltf, .glb or .dae (any case).
bool is_scene_path(const std::string& path);

// Which skeleton and which animation ("take") of a scene to read; empty: the skeleton with the most joints
// and the file's first animation. A skeleton is named by its root joint (or the node above it, such as
// the armature); a take by its name, the part after '|' (FBX "Armature|Walk"), or its index.
// The reader of a .glb / .gltf: skelblend's own (io/gltf_reader.h), falling back to Assimp for what it leaves
// to Assimp (automatic), or only one of them. FBX and Collada always go through Assimp.
enum class SceneReader { automatic, native, assimp };

struct SceneChoice {
  std::string skeleton, take;
  SceneReader reader = SceneReader::automatic;
  // true: the rotations as BVH channels, ZYX degrees in `values` (what a BVH writer takes). false (load_clip,
  // stream_clip, inspect): each joint's local rotation matrix in BvhData::rotations and NaN in its rotation
  // channels, so neither the reader's Euler angles nor load_clip's matrices from them are computed.
  bool euler_channels = true;
};

// What inspect says about a scene file.
struct SceneInfo {
  std::string format;                         // the reader: Assimp's importer ("fbx", ...) or skelblend's glTF reader
  std::vector<std::string> skeletons, takes;  // every one found, as "NAME (details)"
  std::string skeleton, take;                 // the ones read
  std::string units, axes;                    // how positions became metres and +Y up
};

// Throws sb::Error "[scene] PATH: problem" (Assimp's own message when it cannot read the file; with
// SceneReader::native, a glTF that needs what the native reader leaves to Assimp says so).
BvhData read_scene(const std::string& path, const SceneChoice& choice = {}, SceneInfo* info = nullptr);

}  // namespace sb::io
