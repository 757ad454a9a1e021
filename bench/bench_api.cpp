// The embedding API's speed (docs/performance.md "Embedding"): model open time, memory per open model, and
// a 10 s blend (300 frames at 30 fps) from an open model with the foot fix (the default) and without it,
// through the C++ API (include/skelblend/skelblend.hpp). Wall-clock min / median / max over REPS, since
// the request runs on OpenMP threads (OMP_NUM_THREADS). The CLI end to end for comparison is timed from
// outside with farm-bench (the commands are printed at the end). With --device cuda the generator runs on
// the GPU (decode and the foot fix stay on the CPU): the blend rows are then the < 10 ms goal's numbers,
// after warm-up blends (the device pool, the lazily built kernel state), and memory is the GPU pool's.
// Usage: bench_api MODEL [REPS] [--device cpu|cuda]
//   (MODEL: any trained model; docs/performance.md says which one was used)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <string>
#include <vector>

#include "engine/allocator.h"
#include "kernels/cuda_backend.h"
#include "skelblend/skelblend.hpp"

namespace {

struct Spread {
  double min, median, max;
};

double cpu_ms() {  // this process, all threads
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

struct Timing {
  Spread wall, cpu;
};

Spread spread(std::vector<double> t) {
  std::sort(t.begin(), t.end());
  return {t.front(), t[t.size() / 2], t.back()};
}

// Wall and process CPU time: on a loaded shared machine the wall clock mostly measures the neighbours,
// the CPU time what the request itself costs.
template <typename F>
Timing time_ms(int reps, F&& f) {
  std::vector<double> w, c;
  for (int i = 0; i < reps; ++i) {
    const auto a = std::chrono::steady_clock::now();
    const double ca = cpu_ms();
    f();
    c.push_back(cpu_ms() - ca);
    w.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
  }
  return {spread(w), spread(c)};
}

// Resident set size of this process in MiB (/proc/self/statm, pages).
double rss_mib() {
  std::ifstream f("/proc/self/statm");
  long size = 0, resident = 0;
  f >> size >> resident;
  return static_cast<double>(resident) * 4096.0 / (1024.0 * 1024.0);
}

void row(const char* what, const Timing& t) {
  std::printf("| %s | %.1f / %.1f / %.1f | %.1f / %.1f / %.1f |\n", what, t.wall.min, t.wall.median, t.wall.max,
              t.cpu.min, t.cpu.median, t.cpu.max);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> pos;
  std::string device = "cpu";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--device" && i + 1 < argc)
      device = argv[++i];
    else
      pos.push_back(a);
  }
  if (pos.empty() || pos.size() > 2 || (device != "cpu" && device != "cuda")) {
    std::fprintf(stderr, "usage: bench_api MODEL [REPS] [--device cpu|cuda]\n");
    return 2;
  }
  const std::string path = pos[0];
  const int reps = pos.size() > 1 ? std::max(1, std::atoi(pos[1].c_str())) : 11;
  skelblend::OpenOptions on;
  on.device = device == "cuda" ? skelblend::Device::cuda : skelblend::Device::cpu;
  const sb::Device mem_device = device == "cuda" ? sb::Device::CUDA : sb::Device::CPU;
  try {
    const skelblend::Model probe = skelblend::Model::open(path, on);
    const auto names = probe.motions();
    // 300 frames: motion 0 for 5 s, a 1 s smooth transition, the last motion for 4 s.
    const std::string map = "0:150,smooth:30," + std::to_string(names.size() - 1) + ":120";
    const char* omp = std::getenv("OMP_NUM_THREADS");
    std::printf("model %s: %zu motions, %d frames in motion 0; OMP_NUM_THREADS=%s; %d reps; map %s; device %s\n\n",
                path.c_str(), names.size(), probe.frames(0), omp ? omp : "(unset)", reps, map.c_str(),
                device == "cuda" ? sb::cuda::device_name().c_str() : "cpu");
    std::printf("| measure | wall ms min / median / max | CPU ms min / median / max |\n|---|---|---|\n");
    row("open the model (file read, checks, network)", time_ms(reps, [&] { skelblend::Model::open(path, on); }));

    skelblend::OpenOptions raw = on;
    raw.settings = {"foot_fix=off"};
    const skelblend::Model fixed_model = skelblend::Model::open(path, on),
                           raw_model = skelblend::Model::open(path, raw);
    for (int i = 0; i < 3; ++i) {  // warm-up: the allocator pools, OpenMP threads, the GPU's lazy state
      fixed_model.blend(map);
      raw_model.blend(map);
    }
    uint64_t seed = 0;
    row("blend 300 frames, foot fix off (sample + decode)", time_ms(reps, [&] { raw_model.blend(map, seed++); }));
    row("blend 300 frames, foot fix on (the default)", time_ms(reps, [&] { fixed_model.blend(map, seed++); }));
    const skelblend::Result r = raw_model.blend(map);
    row("read quaternions + root of a 300-frame result", time_ms(reps, [&] {
          volatile double s = r.quaternions()[0] + r.root_positions()[0];
          (void)s;
        }));
    row("BVH text of a 300-frame result", time_ms(reps, [&] { (void)r.bvh(); }));

    // Memory: what 8 more open models hold in the engine's allocator (tensors; on cuda the GPU pool's),
    // and the growth of the resident set (which also counts the allocator's cached blocks and the heap).
    const double before = rss_mib();
    const double live0 = static_cast<double>(sb::allocator_stats(mem_device).live_bytes);
    const double host0 = static_cast<double>(sb::allocator_stats(sb::Device::CPU).live_bytes);
    std::vector<skelblend::Model> many;
    for (int i = 0; i < 8; ++i) many.push_back(skelblend::Model::open(path, on));
    const double after = rss_mib();
    const double live1 = static_cast<double>(sb::allocator_stats(mem_device).live_bytes);
    const double host1 = static_cast<double>(sb::allocator_stats(sb::Device::CPU).live_bytes);
    std::printf(
        "\nmemory per open model: %.2f MiB of %s tensors (%.2f MiB on the host); resident set +%.2f MiB per "
        "model (%.1f -> %.1f MiB over 8 opens); model file ",
        (live1 - live0) / 8 / (1024.0 * 1024.0), device.c_str(), (host1 - host0) / 8 / (1024.0 * 1024.0),
        (after - before) / 8, before, after);
    std::ifstream f(path, std::ios::binary | std::ios::ate);
    std::printf("%.2f MiB\n", static_cast<double>(f.tellg()) / (1024.0 * 1024.0));
    std::printf(
        "\nCLI end to end, for comparison (whole process: start, model load, blend, writes):\n"
        "  farm-bench -n %d -- skelblend blend %s --map %s -o /tmp/bench_api_cli.bvh --force --device %s\n"
        "  farm-bench -n %d -- skelblend blend %s --map %s -o /tmp/bench_api_cli.bvh --force --no-foot-fix "
        "--device %s\n",
        reps, path.c_str(), map.c_str(), device.c_str(), reps, path.c_str(), map.c_str(), device.c_str());
  } catch (const skelblend::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
