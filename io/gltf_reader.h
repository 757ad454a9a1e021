// The glTF 2.0 reader behind io/scene_reader.h for .glb and .gltf files: it builds the part of the scene that
// Assimp's glTF2 importer (Debian's 5.2) builds and the scene reader reads, from the file's JSON and buffers
// directly: the node tree of the scene (names, float transforms as that importer composes them, mesh counts),
// the bone names of skinned meshes, and the node animations as keys (times in milliseconds, float values).
// Meshes, materials, textures and cameras are not decoded, which is where the time of a full import goes.
// Every index, offset, length, count and stride is checked against what it points into. The scene reader
// falls back to Assimp for what this reader leaves out (see read_gltf_scene). Checked by
// tests/io/test_scene_reader.cpp (the same BvhData as through Assimp on the Xia GLBs, Assimp's glTF2 samples
// and skelblend's own GLBs; crafted and corrupted files).
#pragma once
#include <memory>
#include <string>
#include <vector>

struct aiScene;

namespace sb::io {

struct GltfScene {
  std::unique_ptr<aiScene> scene;
  // Per animation and channel (as in aiScene::mAnimations[a]->mChannels[c]): the glTF interpolation of its
  // translation, rotation and scale keys ('L' linear, 'S' step, 'C' cubic spline; Assimp reads all three as
  // linear between the key values), and for cubic splines the keys' in and out tangents, per key.
  struct Channel {
    char interpolation[3] = {'L', 'L', 'L'};
    std::vector<double> tangents[3];  // per key: in (3 or 4 values), out (3 or 4 values)
  };
  std::vector<std::vector<Channel>> channels;
  GltfScene();
  ~GltfScene();
  GltfScene(GltfScene&&) noexcept;
  GltfScene& operator=(GltfScene&&) noexcept;
};

// `bytes` is the whole file. Returns a scene, or none with `unsupported` saying why when the file needs what
// this reader leaves to Assimp (a required extension it does not know, meshopt-compressed animation data).
// Throws sb::Error "[scene] PATH: problem" for a file that is not valid glTF where the reader looks.
GltfScene read_gltf_scene(const std::string& path, const std::string& bytes, bool glb, std::string* unsupported);

}  // namespace sb::io
