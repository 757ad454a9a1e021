// BVH parse speed: median over repetitions of thread CPU time of parse_bvh on the file already in memory (the tokenizer
// and number parsing alone), read_bvh from disk, and clip_from_bvh (family, units, 30 fps, rest poses) per shared file.
// Then the scene formats against the BVH of the same motion: read_scene and load_clip of the Xia FBX and GLB that
// Blender exported (DATA_DIR/../blender-exports/xia), and of the 1,295-frame 66-joint Salsa clip written as GLB, FBX
// by Assimp's own exporter into a temporary directory (no such file is shared). A GLB is read by skelblend's glTF
// reader (io/gltf_reader.h); the column "via Assimp" times the same file through Assimp's importer. read_scene is
// timed as load_clip reads (the rotations as matrices, SceneChoice::euler_channels false) and with the Euler
// channels a BVH writer takes; load_clip of the scene file against load_clip of its BVH. EXPORTS_DIR,
// when given, holds Salsa-Dancing-6.fbx and .glb made from the BVH by Blender (docs/performance.md, "Scene file
// loading", says how): the Salsa-sized FBX, which Assimp cannot write.
// Usage: bench_bvh_parse [DATA_DIR] [REPS] [EXPORTS_DIR]; prints markdown tables (numbers recorded in
// docs/performance.md and docs/motion-representation.md).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <unistd.h>

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>

#include "base/check.h"
#include "io/bvh.h"
#include "io/clip.h"
#include "io/scene_reader.h"

using namespace sb::io;

namespace {
double median_ms(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double thread_cpu_ms() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}
// Median of thread CPU time: on a shared, loaded machine wall time mostly measures the neighbours.
template <typename F>
double time_ms(int reps, F&& f) {
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    const double a = thread_cpu_ms();
    f();
    t.push_back(thread_cpu_ms() - a);
  }
  return median_ms(t);
}
// Median wall time, for comparison.
template <typename F>
double wall_ms(int reps, F&& f) {
  std::vector<double> t;
  for (int i = 0; i < reps; ++i) {
    const auto a = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
  }
  return median_ms(t);
}
}  // namespace

int main(int argc, char** argv) {
  std::string dir = argc > 1 ? argv[1] : "";
  if (dir.empty()) {
    const char* env = std::getenv("SKELBLEND_DATA");
    dir = env ? env : "../shared/data/bvh";
  }
  const int reps = argc > 2 ? std::atoi(argv[2]) : 21;
  const char* files[] = {"ganimator/Joe/Salsa-Dancing-6.bvh", "bandai-namco-1/dataset-1_dance-short_normal_001.bvh",
                         "cmu-cgspeed-assimp/BVH/01_01.bvh",  "ganimator/Malcolm/Gangnam-Style.bvh",
                         "bvh11/resources/131_01.bvh",        "ganimator/Crabnew/Crab-dance-long.bvh",
                         "ganimator/Xia/normal.bvh",          "ganimator-pr17/Walking/walking.bvh",
                         "_malformed/Boxing_Toes.bvh"};
  std::printf(
      "| file | MB | frames x channels | parse CPU ms | MB/s | parse wall ms | read_bvh CPU ms | load_clip CPU ms |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const char* f : files) {
    const std::string path = dir + "/" + f;
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      std::fprintf(stderr, "[bench] cannot open %s (pass the data directory as the first argument)\n", path.c_str());
      return 1;
    }
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string text = ss.str();
    BvhReadOptions ro;
    ro.strict = std::string(f).rfind("_malformed/", 0) != 0;
    BvhData b = parse_bvh(text, path, ro);
    const double parse = time_ms(reps, [&] { b = parse_bvh(text, path, ro); });
    const double wall = wall_ms(reps, [&] { b = parse_bvh(text, path, ro); });
    const double read = time_ms(reps, [&] { b = read_bvh(path, ro); });
    LoadOptions lo;
    lo.read = ro;
    const double load = time_ms(std::max(3, reps / 3), [&] {
      volatile int n = clip_from_bvh(b, lo).motion.frames;
      (void)n;
    });
    const double mb = text.size() / 1e6;
    std::printf("| %s | %.2f | %d x %d | %.2f | %.0f | %.2f | %.2f | %.2f |\n", f, mb, b.frames,
                b.skeleton.num_channels, parse, mb / (parse / 1e3), wall, read, load);
  }

  // Scene formats: the same motion as a BVH and as FBX / GLB / Collada.
  char tmpl[] = "/tmp/sb_bench_scene_XXXXXX";
  const std::string tmp = mkdtemp(tmpl) ? tmpl : "/tmp";
  struct Pair {
    std::string bvh, scene, label;
  };
  std::vector<Pair> pairs;
  for (const char* c : {"normal", "proud"})
    for (const char* e : {".fbx", ".glb"})
      pairs.push_back({dir + "/ganimator/Xia/" + c + ".bvh", dir + "/../blender-exports/xia/" + c + e,
                       std::string("Xia/") + c + e + " (Blender)"});
  if (argc > 3)
    for (const char* e : {".fbx", ".glb"})
      pairs.push_back({dir + "/ganimator/Joe/Salsa-Dancing-6.bvh", std::string(argv[3]) + "/Salsa-Dancing-6" + e,
                       std::string("Salsa-Dancing-6") + e + " (Blender)"});
  {
    const std::string salsa = dir + "/ganimator/Joe/Salsa-Dancing-6.bvh";
    Assimp::Importer imp;
    const aiScene* sc = imp.ReadFile(salsa, 0);
    Assimp::Exporter ex;
    // (Assimp 5.2's FBX and Collada writers make files its own readers refuse here: "block offset is out of
    // range", "Unable to resolve library reference"; its GLB reads back.)
    for (const auto& [id, ext] : {std::pair<const char*, const char*>{"glb2", ".glb"}}) {
      const std::string out = tmp + "/Salsa-Dancing-6" + ext;
      if (sc && ex.Export(sc, id, out) == AI_SUCCESS)
        pairs.push_back({salsa, out, std::string("Salsa-Dancing-6") + ext + " (Assimp export)"});
      else
        std::fprintf(stderr, "[bench] Assimp could not write %s: %s\n", out.c_str(), ex.GetErrorString());
    }
  }
  std::printf(
      "\n| file | MB | frames x joints | read_bvh CPU ms (BVH) | read_scene CPU ms | ratio | with Euler channels | "
      "via Assimp CPU ms | load_clip CPU ms | load_clip CPU ms (BVH) |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const auto& p : pairs) {
    std::ifstream in(p.scene, std::ios::binary | std::ios::ate);
    if (!in) {
      std::fprintf(stderr, "[bench] cannot open %s\n", p.scene.c_str());
      continue;
    }
    const double mb = static_cast<double>(in.tellg()) / 1e6;
    BvhData b = read_bvh(p.bvh), s;
    SceneChoice matrices;  // as load_clip reads
    matrices.euler_channels = false;
    try {
      s = read_scene(p.scene, matrices);
    } catch (const sb::Error& e) {
      std::printf("| %s | %.2f | refused: %s ||||||||\n", p.label.c_str(), mb, e.message().c_str());
      continue;
    }
    const double bvh_ms = time_ms(reps, [&] { b = read_bvh(p.bvh); });
    const double scene_ms = time_ms(reps, [&] { s = read_scene(p.scene, matrices); });
    const double euler_ms = time_ms(reps, [&] { s = read_scene(p.scene); });
    const bool gltf = p.scene.size() > 4 && p.scene.compare(p.scene.size() - 4, 4, ".glb") == 0;
    SceneChoice assimp = matrices;
    assimp.reader = SceneReader::assimp;
    const double assimp_ms = gltf ? time_ms(reps, [&] { s = read_scene(p.scene, assimp); }) : scene_ms;
    const auto load_ms = [&](const std::string& f) {
      return time_ms(std::max(3, reps / 3), [&] {
        volatile int n = load_clip(f).motion.frames;
        (void)n;
      });
    };
    const double load = load_ms(p.scene), load_bvh = load_ms(p.bvh);
    std::printf("| %s | %.2f | %d x %zu | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n", p.label.c_str(), mb,
                s.frames, s.skeleton.joints.size(), bvh_ms, scene_ms, scene_ms / bvh_ms, euler_ms, assimp_ms, load,
                load_bvh);
    std::remove(p.scene.rfind(tmp, 0) == 0 ? p.scene.c_str() : "");
  }
  rmdir(tmp.c_str());
  return 0;
}
