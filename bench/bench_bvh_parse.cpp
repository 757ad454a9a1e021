// BVH parse speed: median over repetitions of thread CPU time of parse_bvh on the file already in memory (the tokenizer
// and number parsing alone), read_bvh from disk, and clip_from_bvh (family, units, 30 fps, rest poses) per shared file.
// Usage: bench_bvh_parse [DATA_DIR] [REPS]; prints a markdown table (numbers recorded in
// docs/motion-representation.md).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "io/bvh.h"
#include "io/clip.h"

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
  return 0;
}
