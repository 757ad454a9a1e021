// Peak memory of reading a large BVH (issue 18 item 3): generates a BVH of about MB megabytes (a 25-joint
// rig, 78 channels, values written as the BVH writer writes them), then measures the peak resident memory
// of io::read_bvh (in a child process whose high-water mark is reset first) and of `skelblend inspect` and
// `skelblend convert` on it (child processes, getrusage ru_maxrss), each against the decoded motion
// (frames x channels x 8 bytes) and the file's size. Usage:
//   bench_bvh_memory [MB=108] [SKELBLEND=build/skelblend] [DIR=/tmp]
// Numbers recorded in docs/performance.md ("BVH reading memory").
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "io/bvh.h"

namespace {

constexpr int kJoints = 25, kChannels = 6 + 3 * (kJoints - 1);

// Writes the file; returns the frame count.
int generate(const std::string& path, double megabytes) {
  std::ofstream f(path, std::ios::binary);
  f << "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 90 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation "
       "Yrotation\n";
  // Five chains of 4 joints and the rest on the spine: a plausible tree of 25 joints.
  int open = 1;
  for (int j = 1; j < kJoints; ++j) {
    f << "JOINT J" << j << "\n{\n  OFFSET " << (j % 3) - 1 << " " << 10 + j % 7 << " 0\n"
      << "  CHANNELS 3 Zrotation Xrotation Yrotation\n";
    ++open;
    if (j % 5 == 0) {
      f << "  End Site\n  {\n    OFFSET 0 5 0\n  }\n";
      while (open > 1) f << "}\n", --open;
    }
  }
  while (open > 0) f << "}\n", --open;
  const double line_bytes = kChannels * 10.5;
  const int frames = static_cast<int>(megabytes * 1e6 / line_bytes);
  f << "MOTION\nFrames: " << frames << "\nFrame Time: 0.0333333\n";
  std::vector<char> line(32 * kChannels);
  for (int t = 0; t < frames; ++t) {
    char* p = line.data();
    for (int c = 0; c < kChannels; ++c) {
      const double v = c == 1 ? 90 + 3 * std::sin(0.1 * t) : 40 * std::sin(0.05 * t + c) + (c == 0 ? 0.01 * t : 0);
      p += std::snprintf(p, 32, c ? " %.6f" : "%.6f", v);
    }
    *p++ = '\n';
    f.write(line.data(), p - line.data());
  }
  return frames;
}

long child_peak_kib(const std::vector<std::string>& argv) {
  std::fflush(stdout);
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> a;
    for (const auto& s : argv) a.push_back(const_cast<char*>(s.c_str()));
    a.push_back(nullptr);
    if (!std::freopen("/dev/null", "w", stdout)) ::_exit(126);
    ::execv(a[0], a.data());
    ::_exit(127);
  }
  int st = 0;
  rusage ru{};
  ::wait4(pid, &st, 0, &ru);
  if (!WIFEXITED(st) || WEXITSTATUS(st) != 0) std::fprintf(stderr, "warning: %s exited with %d\n", argv[1].c_str(), st);
  return ru.ru_maxrss;
}

long status_kib(const char* key) {
  std::ifstream s("/proc/self/status");
  std::string l;
  while (std::getline(s, l))
    if (l.rfind(key, 0) == 0) return std::stol(l.substr(std::string(key).size()));
  return -1;
}

long read_bvh_peak_kib(const std::string& path) {
  int fd[2];
  if (::pipe(fd) != 0) return -1;
  std::fflush(stdout);
  const pid_t pid = ::fork();
  if (pid == 0) {
    { std::ofstream("/proc/self/clear_refs") << "5"; }
    const long base = status_kib("VmRSS:");
    const sb::io::BvhData b = sb::io::read_bvh(path);
    const long added = status_kib("VmHWM:") - base;
    [[maybe_unused]] const ssize_t n = ::write(fd[1], &added, sizeof added);
    ::_exit(b.frames > 0 ? 0 : 1);
  }
  ::close(fd[1]);
  long added = -1;
  if (::read(fd[0], &added, sizeof added) != static_cast<ssize_t>(sizeof added)) added = -1;
  ::close(fd[0]);
  int st = 0;
  ::waitpid(pid, &st, 0);
  return added;
}

}  // namespace

int main(int argc, char** argv) {
  const double mb = argc > 1 ? std::atof(argv[1]) : 108;
  const std::string exe = argc > 2 ? argv[2] : "build/skelblend";
  const std::string dir = argc > 3 ? argv[3] : "/tmp";
  const std::string path = dir + "/bench_bvh_memory.bvh", out = dir + "/bench_bvh_memory_out.bvh";
  const int frames = generate(path, mb);
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  const double file_mb = static_cast<double>(f.tellg()) / 1e6;
  const double decoded_mb = static_cast<double>(frames) * kChannels * 8 / 1e6;
  std::printf("file %.1f MB, %d frames x %d channels, decoded motion %.1f MB\n\n", file_mb, frames, kChannels,
              decoded_mb);
  std::printf("| what | peak MB | / decoded | / file |\n|---|---|---|---|\n");
  auto row = [&](const char* what, long kib) {
    const double m = kib * 1024.0 / 1e6;
    std::printf("| %s | %.0f | %.2f | %.2f |\n", what, m, m / decoded_mb, m / file_mb);
  };
  row("read_bvh (added to the process)", read_bvh_peak_kib(path));
  row("skelblend inspect (whole process)", child_peak_kib({exe, "inspect", path}));
  row("skelblend convert (whole process)", child_peak_kib({exe, "convert", path, "-o", out, "--force"}));
  std::remove(out.c_str());
  std::remove(path.c_str());
  return 0;
}
