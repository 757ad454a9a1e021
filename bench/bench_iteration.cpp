// Whole-iteration benchmark (issue 10): one training iteration of each stage group (critic_steps critic
// steps with the gradient penalty, 1 generator step, 1 reconstruction step, model/train/trainer.cpp) on the
// given clips, timed on the CPU and, in a CUDA build with a device, on the GPU. Every group starts from a
// fresh Trainer (the seed's initial weights, earlier stages frozen at those weights), runs --warmup
// iterations, then --iters timed ones (wall clock; iterate() ends with one loss read, so each timed
// iteration includes the device's work). Prints ms per iteration and iterations per second per group, and
// the first iteration's losses (rounded, then exactly as hex floats), the fastest iteration and the process
// CPU time per iteration. SKELBLEND_SIMD picks the CPU kernels' SIMD width (kernels/cpu/simd.h);
// SKELBLEND_PERF_CTL profiles the timed iterations only (see perf_control). Unless SKELBLEND_CUDA_GRAPHS=0 the GPU
// trainer replays each group's iteration as one CUDA graph after its warm-up (Trainer::set_cuda_graphs); the bench then
// also prints the graph's node counts, i.e. the kernel launches one eager iteration makes.
//
// --profile (GPU): after each group's timed iterations, --iters more run with the kernel profile on
// (kernels/cuda/profile.h: an event per launch, so these run a little slower and are not the headline) and
// the group's kernels and milliseconds per iteration are printed by training phase (the trainer's
// ProfilePhase names: critic.fakes/forward/gradient_penalty/backward/adam, generator.forward/losses/
// backward/adam, reconstruction.forward/backward/adam), by kernel family, and the heaviest ops.
//
// --export DIR writes what bench/peer_torch_iteration.py needs to rebuild the same first iteration in
// PyTorch: meta.json (shapes, options, per-group tap sequences, the first iterations' losses and this
// bench's timings) and tensors.bin + tensors.txt (a flat little-endian file of named arrays, one line per
// array: name dtype offset_bytes dim d0 d1 ...): every initial parameter (dense masked storage) and conv mask, each
// stage's real motion, id map and z*, the skeletons' FK data, and per group the noise, penalty weights and
// losses the trainer's tap (Trainer::set_tap) saw in that group's first iteration, on the export device.
//
// Usage: bench_iteration CLIP[@FROM:TO]... [--preset P] [--set K=V]... [--device cpu|cuda|all]
//                        [--iters N] [--cpu-iters N] [--warmup W] [--groups 0,2] [--export DIR] [--export-device
//                        cpu|cuda] [--profile]
// e.g. bench_iteration Salsa-Dancing-6.bvh@0s:12s Walk-In-Circle.bvh@0s:12s --preset paper --export /tmp/it
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <time.h>

#include "kernels/cpu/simd.h"
#include "kernels/cuda/profile.h"
#include "kernels/cuda_backend.h"
#include "model/net/kinematics.h"
#include "model/train/trainer.h"
#include "tools/clip_arg.h"

using namespace sb;
using namespace sb::model;

namespace {

struct Args {
  std::vector<std::string> clips, sets;
  std::string preset = "paper", device = "all", export_dir, export_device;
  int iters = 5, warmup = 1, cpu_iters = -1;  // cpu_iters < 0: iters
  bool profile = false;
  std::vector<int> groups;  // empty: all
};

// The group's kernel profile over `iters` more iterations (see --profile above), per iteration.
void print_profile(Trainer& tr, size_t g, int iters, double timed_ms) {
  namespace prof = cuda::profile;
  prof::start();
  for (int i = 0; i < iters; ++i) tr.iterate();
  prof::stop();
  const std::vector<prof::Row> rows = prof::collect();
  struct Sum {
    int64_t kernels = 0;
    double ms = 0;
  };
  auto table = [&](const char* title, auto key) {
    std::vector<std::pair<std::string, Sum>> t;
    for (const prof::Row& r : rows) {
      const std::string k = key(r);
      auto it = std::find_if(t.begin(), t.end(), [&](const auto& e) { return e.first == k; });
      if (it == t.end()) it = t.insert(t.end(), {k, Sum{}});
      it->second.kernels += r.kernels;
      it->second.ms += r.ms;
    }
    std::stable_sort(t.begin(), t.end(), [](const auto& x, const auto& y) { return x.second.ms > y.second.ms; });
    std::printf("     group %zu profile by %s: %-40s %9s %9s %8s\n", g, title, "", "kernels", "ms", "us/kern");
    for (size_t i = 0; i < t.size() && i < 25; ++i)
      std::printf("     group %zu profile by %s: %-40s %9.1f %9.3f %8.2f\n", g, title, t[i].first.c_str(),
                  static_cast<double>(t[i].second.kernels) / iters, t[i].second.ms / iters,
                  1000.0 * t[i].second.ms / static_cast<double>(std::max<int64_t>(1, t[i].second.kernels)));
  };
  Sum all;
  for (const prof::Row& r : rows) {
    all.kernels += r.kernels;
    all.ms += r.ms;
  }
  std::printf(
      "     group %zu profile: %.1f kernels and %.3f ms of GPU time per iteration over %d profiled iterations "
      "(the timed loop: %.3f ms per iteration)\n",
      g, static_cast<double>(all.kernels) / iters, all.ms / iters, iters, timed_ms);
  table("phase", [](const prof::Row& r) { return r.phase; });
  table("family", [](const prof::Row& r) { return r.family; });
  table("op", [](const prof::Row& r) { return r.phase + " " + r.family + "/" + r.op; });
}

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr,
               "bench_iteration: %s\nusage: bench_iteration CLIP... [--preset P] [--set K=V] "
               "[--device cpu|cuda|all] [--iters N] [--cpu-iters N] [--warmup W] [--groups 0,2] [--export DIR] "
               "[--export-device cpu|cuda] [--profile]\n",
               why.c_str());
  std::exit(2);
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    std::string s = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) usage(s + " needs a value");
      return argv[++i];
    };
    if (s == "--preset")
      a.preset = next();
    else if (s == "--set")
      a.sets.push_back(next());
    else if (s == "--device")
      a.device = next();
    else if (s == "--iters")
      a.iters = std::atoi(next().c_str());
    else if (s == "--cpu-iters")
      a.cpu_iters = std::atoi(next().c_str());
    else if (s == "--profile")
      a.profile = true;
    else if (s == "--warmup")
      a.warmup = std::atoi(next().c_str());
    else if (s == "--export")
      a.export_dir = next();
    else if (s == "--export-device")
      a.export_device = next();
    else if (s == "--groups") {
      std::string v = next();
      size_t p = 0;
      while (p < v.size()) {
        size_t q = v.find(',', p);
        if (q == std::string::npos) q = v.size();
        a.groups.push_back(std::atoi(v.substr(p, q - p).c_str()));
        p = q + 1;
      }
    } else if (!s.empty() && s[0] == '-')
      usage("unknown option " + s);
    else
      a.clips.push_back(s);
  }
  if (a.clips.empty()) usage("expected at least one clip");
  if (a.iters < 1 || a.warmup < 1)
    usage("--iters and --warmup must be >= 1 (the first warm-up iteration gives the losses)");
  if (a.device != "cpu" && a.device != "cuda" && a.device != "all") usage("--device must be cpu, cuda or all");
  return a;
}

// The flat tensor file: tensors.bin holds the arrays back to back, tensors.txt one line per array.
class Exporter {
 public:
  explicit Exporter(const std::string& dir) : bin_(dir + "/tensors.bin", std::ios::binary), txt_(dir + "/tensors.txt") {
    SB_CHECK(bin_ && txt_, "[bench_iteration] cannot write to {} (does the folder exist?)", dir);
  }
  void add(const std::string& name, const Tensor& t) {
    Tensor c = t.detach().to(Device::CPU).contiguous();
    const char* dt = c.dtype() == DType::F32 ? "f32" : c.dtype() == DType::F64 ? "f64" : "i64";
    const size_t bytes = static_cast<size_t>(c.numel()) * (c.dtype() == DType::F32 ? 4 : 8);
    txt_ << name << ' ' << dt << ' ' << offset_ << ' ' << c.dim();
    for (int64_t d : c.shape()) txt_ << ' ' << d;
    txt_ << '\n';
    bin_.write(static_cast<const char*>(c.raw_data()), static_cast<std::streamsize>(bytes));
    offset_ += bytes;
  }

 private:
  std::ofstream bin_, txt_;
  size_t offset_ = 0;
};

// With SKELBLEND_PERF_CTL=FIFO (perf record --control=fifo:FIFO -D -1 ...), perf samples the timed
// iterations only, not the setup (model init, data loading), which dominates a short profile otherwise.
void perf_control(const char* cmd) {
  static const char* path = std::getenv("SKELBLEND_PERF_CTL");
  if (!path || !*path) return;
  std::ofstream f(path);
  f << cmd << '\n';
}

// CPU time of the whole process (all threads), in ms.
double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

std::string json_str(const std::string& s) { return "\"" + s + "\""; }

template <class T>
std::string json_list(const std::vector<T>& v) {
  std::string r = "[";
  for (size_t i = 0; i < v.size(); ++i) r += (i ? ", " : "") + fmt::format("{}", v[i]);
  return r + "]";
}

std::string losses_json(const StepLosses& l) {
  return fmt::format(
      "{{\"critic\": {:.9g}, \"gp\": {:.9g}, \"adversarial\": {:.9g}, \"contact\": {:.9g}, "
      "\"reconstruction\": {:.9g}}}",
      l.critic, l.gp, l.adversarial, l.contact, l.reconstruction);
}

struct GroupResult {
  std::string device;
  int group = 0;
  std::vector<int> stages;
  double ms = 0;
  StepLosses first;
};

}  // namespace

int main(int argc, char** argv) {
  try {
    std::setvbuf(stdout, nullptr, _IOLBF, 0);
    const Args a = parse(argc, argv);
    Options opt = Options::preset(a.preset);
    for (auto& s : a.sets) opt.assign(s);
    std::vector<ClipSource> clip_args;
    for (auto& c : a.clips) clip_args.push_back(sb::cli::parse_clip_arg(c));
    const std::vector<MotionData> motions = load_training_motions(clip_args, opt, false);

    std::vector<Device> devices;
    if (a.device != "cuda") devices.push_back(Device::CPU);
    if (a.device != "cpu") {
      if (cuda::available())
        devices.push_back(Device::CUDA);
      else if (a.device == "cuda")
        SB_FAIL("[bench_iteration] --device cuda: no usable CUDA device in this build/machine");
      else
        std::printf("(no CUDA device: CPU only)\n");
    }
    const Device export_dev = a.export_device.empty()     ? devices.back()
                              : a.export_device == "cuda" ? Device::CUDA
                                                          : Device::CPU;
    const char* threads = std::getenv("OMP_NUM_THREADS");
    std::printf(
        "bench_iteration: %zu clip(s), preset %s, %d warm-up + %d timed iterations per group (%d on the CPU), "
        "OMP_NUM_THREADS=%s, "
        "CUDA graphs %s, CPU SIMD %s (SKELBLEND_SIMD)\n",
        motions.size(), a.preset.c_str(), a.warmup, a.iters, a.cpu_iters > 0 ? a.cpu_iters : a.iters,
        threads ? threads : "(unset)", cuda_graphs_requested() ? "on" : "off",
        kern::cpu::simd_name(kern::cpu::simd_width()));
    if (devices.back() == Device::CUDA) std::printf("GPU: %s\n", cuda::device_name().c_str());

    std::vector<GroupResult> results;
    std::map<int, std::vector<std::string>> taps;  // group -> tap names in order (export device)
    std::unique_ptr<Exporter> ex;
    if (!a.export_dir.empty()) ex = std::make_unique<Exporter>(a.export_dir);
    std::string meta_static;
    for (Device dev : devices) {
      Trainer probe(motions, opt, dev);
      const size_t G = probe.groups().size();
      if (ex && dev == export_dev) {
        // Everything a group's first iteration reads besides the tap: weights, data, skeletons.
        for (auto& n : probe.gan().named_tensors()) {
          ex->add(n.name, n.tensor);
          if (n.topo) ex->add(n.name + ".mask", n.topo->mask(DType::F32));  // the conv's (cout, cin, k) mask
        }
        const TrainingPyramid& p = probe.pyramid();
        SB_CHECK(probe.batches().size() == 1,
                 "[bench_iteration] --export supports one batch per iteration (batching "
                 "per_motion, crop_common or loop_common), not {}",
                 opt.str("batching"));
        const Batch& b = probe.batches()[0];
        for (int s = 0; s < p.S; ++s) {
          ex->add(fmt::format("batch.real.s{}", s), b.real[s]);
          if (b.map[s].defined()) ex->add(fmt::format("batch.map.s{}", s), b.map[s]);
        }
        ex->add("batch.zstar", b.zstar);
        for (size_t k = 0; k < motions.size(); ++k) {
          KinematicSkeleton ks = kinematic_skeleton(motions[k].clip.skeleton);
          ex->add(fmt::format("offsets.m{}", k), ks.offsets);
        }
        KinematicSkeleton ks0 = kinematic_skeleton(motions[0].clip.skeleton);
        std::vector<double> begins;
        for (auto& m : motions) {
          begins.push_back(m.begin.x());
          begins.push_back(m.begin.y());
        }
        std::vector<std::string> lengths, amp_rows, cond;
        for (int s = 0; s < p.S; ++s) {
          std::vector<int64_t> l;
          std::vector<double> am;
          for (int k = 0; k < p.K; ++k) {
            l.push_back(p.lengths[s][k]);
            am.push_back(p.amplitude[s][k]);
          }
          lengths.push_back(json_list(l));
          amp_rows.push_back(json_list(am));
          cond.push_back(probe.gan().stage(s).conditioned ? "true" : "false");
        }
        std::vector<std::string> grp;
        for (auto& g : probe.groups()) grp.push_back(json_list(g));
        std::string opts;
        for (const char* k :
             {"lr", "beta1", "beta2", "adam_eps", "lambda_adv", "lambda_rec", "lambda_con", "lambda_gp"})
          opts += fmt::format("\"{}\": {:.17g}, ", k, opt.f64(k));
        for (const char* k : {"critic_steps", "pool_size"}) opts += fmt::format("\"{}\": {}, ", k, opt.i64(k));
        for (const char* k : {"noise", "critic", "gp_alpha", "contact_loss", "rot6d", "cond_type", "cond_norm",
                              "cond_position", "batching", "zstar"})
          opts += fmt::format("\"{}\": {}, ", k, json_str(opt.str(k)));
        meta_static = fmt::format(
            "  \"K\": {}, \"S\": {}, \"C\": {}, \"leaky\": {},\n  \"lengths\": [{}],\n  \"amplitude\": [{}],\n"
            "  \"conditioned\": [{}],\n  \"groups\": [{}],\n  \"parents\": {},\n  \"contacts\": {},\n  \"begin\": {},\n"
            "  \"options\": {{{}\"preset\": {}}},\n  \"export_device\": {},\n  \"batched_fakes\": {},\n",
            p.K, p.S, p.C, kLeakySlope, fmt::join(lengths, ", "), fmt::join(amp_rows, ", "), fmt::join(cond, ", "),
            fmt::join(grp, ", "), json_list(ks0.parents), json_list(ks0.contacts), json_list(begins), opts,
            json_str(a.preset), json_str(device_name(export_dev)), probe.batched_fakes() ? "true" : "false");
      }
      for (size_t g = 0; g < G; ++g) {
        if (!a.groups.empty() && std::find(a.groups.begin(), a.groups.end(), static_cast<int>(g)) == a.groups.end())
          continue;
        Trainer tr(motions, opt, dev);
        tr.state().group = static_cast<int>(g);
        tr.begin_group();
        const bool exporting = ex && dev == export_dev;
        int count = 0;
        if (exporting) {
          tr.set_tap([&, g](const char* name, const Tensor& v) {
            ex->add(fmt::format("g{}.{}.{}", g, name, count++), v);
            taps[static_cast<int>(g)].push_back(name);
          });
        }
        GroupResult r;
        r.device = device_name(dev);
        r.group = static_cast<int>(g);
        const auto grps = tr.groups();  // a copy: range-for over a temporary's element would dangle
        for (int s : grps[g]) r.stages.push_back(s + 1);
        r.first = tr.iterate();
        tr.set_tap(nullptr);
        for (int w = 1; w < a.warmup; ++w) tr.iterate();
        if (dev == Device::CUDA) cuda::synchronize();
        const int iters = dev == Device::CPU && a.cpu_iters > 0 ? a.cpu_iters : a.iters;
        // Mean wall time (the headline), plus the fastest single iteration and the process CPU time per
        // iteration (both threads summed): on a shared machine those two are the less disturbed measures.
        double min_ms = 1e300;
        perf_control("enable");
        const double cpu0 = process_cpu_ms();
        const auto t0 = std::chrono::steady_clock::now();
        for (int i = 0; i < iters; ++i) {
          const auto ti = std::chrono::steady_clock::now();
          tr.iterate();
          if (dev == Device::CUDA) cuda::synchronize();
          min_ms = std::min(min_ms,
                            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - ti).count());
        }
        if (dev == Device::CUDA) cuda::synchronize();
        const auto t1 = std::chrono::steady_clock::now();
        const double cpu_ms = (process_cpu_ms() - cpu0) / iters;
        perf_control("disable");
        r.ms = std::chrono::duration<double, std::milli>(t1 - t0).count() / iters;
        std::printf(
            "%-4s group %zu (stages %s): %9.2f ms/iteration  %7.2f it/s   first losses D %.5f gp %.5f adv %.5f "
            "con %.5f rec %.5f\n",
            r.device.c_str(), g, fmt::format("{}", fmt::join(r.stages, ",")).c_str(), r.ms, 1000.0 / r.ms,
            r.first.critic, r.first.gp, r.first.adversarial, r.first.contact, r.first.reconstruction);
        // The exact first losses (hex floats): same seed and backend must give the same bits whatever the
        // SIMD width (SKELBLEND_SIMD) or the thread count, so two runs' lines can be compared verbatim.
        std::printf(
            "     group %zu: min %.2f ms/iteration, process CPU %.2f ms/iteration; first losses exact D %a gp %a "
            "adv %a con %a rec %a\n",
            g, min_ms, cpu_ms, r.first.critic, r.first.gp, r.first.adversarial, r.first.contact,
            r.first.reconstruction);
        if (a.profile && dev == Device::CUDA) print_profile(tr, g, iters, r.ms);
        if (const StepGraph* sg = tr.iteration_graph())
          std::printf(
              "     group %zu captured as one CUDA graph: %zu kernels, %zu copies, %zu memsets per iteration "
              "(the launches an eager iteration makes)\n",
              g, sg->counts().kernels, sg->counts().copies, sg->counts().memsets);
        std::fflush(stdout);
        results.push_back(r);
      }
    }
    if (ex) {
      std::ofstream meta(a.export_dir + "/meta.json");
      meta << "{\n" << meta_static << "  \"taps\": {";
      bool first = true;
      for (auto& [g, names] : taps) {
        std::vector<std::string> q;
        for (auto& n : names) q.push_back(json_str(n));
        meta << (first ? "" : ", ") << json_str(std::to_string(g)) << ": [" << fmt::format("{}", fmt::join(q, ", "))
             << "]";
        first = false;
      }
      meta << "},\n  \"results\": [\n";
      for (size_t i = 0; i < results.size(); ++i) {
        const auto& r = results[i];
        meta << fmt::format("    {{\"device\": {}, \"group\": {}, \"stages\": {}, \"ms\": {:.4f}, \"first\": {}}}{}\n",
                            json_str(r.device), r.group, json_list(r.stages), r.ms, losses_json(r.first),
                            i + 1 < results.size() ? "," : "");
      }
      meta << "  ],\n  \"threads\": " << json_str(threads ? threads : "") << "\n}\n";
      std::printf("exported to %s (meta.json, tensors.txt, tensors.bin)\n", a.export_dir.c_str());
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
