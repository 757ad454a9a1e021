// The glTF 2.0 reader behind io/scene_reader.h for .glb and .gltf files: it builds the part of the scene that
// Assimp's glTF2 importer (Debian's 5.2) builds and the scene reader reads, from the file's JSON and buffers
// directly: the node tree of the scene (names, float transforms as that importer composes them, mesh counts),
// the bone names of skinned meshes, and the node animations, whose keys stay in the file's accessors (read in
// place as Assimp's keys would hold them: times in milliseconds, float values; GltfScene::Channel).
// Meshes, materials, textures and cameras are not decoded, which is where the time of a full import goes.
// Every index, offset, length, count and stride is checked against what it points into. The scene reader
// falls back to Assimp for what this reader leaves out (see read_gltf_scene). Checked by
// tests/io/test_scene_reader.cpp (the same BvhData as through Assimp on the Xia GLBs, Assimp's glTF2 samples
// and skelblend's own GLBs; crafted and corrupted files).
#pragma once
#include <cstdint>
#include <cstring>
#include <deque>
#include <memory>
#include <string>
#include <vector>

struct aiScene;

namespace sb::io {

struct GltfScene {
  std::unique_ptr<aiScene> scene;
  // An accessor's elements where they lie (the file's bytes or `owned`), checked against their buffer view:
  // f(i, k) is component k of element i as Assimp's keys hold it (float; normalized integers rounded to
  // float), `n` elements, and none of them stored when p is null (zeros).
  struct Accessor {
    const char* p = nullptr;
    size_t stride = 0, n = 0;
    int64_t type = 5126;
    float f(size_t i, size_t k) const {  // inline: the scene reader reads every key through it
      if (type == 5126 && p) {
        float x;
        std::memcpy(&x, p + i * stride + 4 * k, 4);
        return x;
      }
      return static_cast<float>(at(i, k));
    }
    double at(size_t i, size_t k) const;
  };
  // Per animation and channel (as in aiScene::mAnimations[a]->mChannels[c]): the glTF interpolation of its
  // translation, rotation and scale keys ('L' linear, 'S' step, 'C' cubic spline; Assimp reads all three as
  // linear between the key values), and for cubic splines the keys' in and out tangents, per key. The keys of
  // a component that has a sampler are not copied into the aiNodeAnim (its key count stays 0): `times` and
  // `values` are its sampler's input and output accessors, read in place (key i: time times.f(i, 0) * 1000.f
  // milliseconds, value values.f(i) or, for cubic splines, values.f(3 i + 1)).
  struct Channel {
    char interpolation[3] = {'L', 'L', 'L'};
    std::vector<double> tangents[3];  // per key: in (3 or 4 values), out (3 or 4 values)
    Accessor times[3], values[3];     // n == 0: the aiNodeAnim holds this component's keys (if any)
  };
  std::vector<std::vector<Channel>> channels;
  std::deque<std::string> owned;  // the buffers accessors point into that are not the file's bytes
  GltfScene();
  ~GltfScene();
  GltfScene(GltfScene&&) noexcept;
  GltfScene& operator=(GltfScene&&) noexcept;
};

// `bytes` is the whole file, which the returned scene's accessors point into (it must outlive them). Returns a scene,
// or none with `unsupported` saying why when the file needs what this reader leaves to Assimp (a required extension it
// does not know, meshopt-compressed animation data). Throws sb::Error "[scene] PATH: problem" for a file that is not
// valid glTF where the reader looks.
GltfScene read_gltf_scene(const std::string& path, const std::string& bytes, bool glb, std::string* unsupported);

}  // namespace sb::io
