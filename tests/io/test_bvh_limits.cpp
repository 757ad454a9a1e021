// The shared limits of io/limits.h as the BVH reader and the clip loader apply them (issue 18 items 2, 3
// and the depth bound): what no model can hold is refused when the file is read, naming the file, the line
// and the problem, with names shown safely (a NUL or control byte escaped, never cutting the message); a
// binary file is refused from its first bytes; and reading takes the decoded motion, not the file's text
// (peak memory measured in a child process; the big measurement is bench/bench_bvh_memory.cpp).
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <fstream>
#include <string>

#include "base/check.h"
#include "io/bvh.h"
#include "io/clip.h"
#include "io/limits.h"
#include "support/cli.h"
#include "support/files.h"

using namespace sb;
using sb::test::error_of;

namespace {

// A rig of `joints` joints: a root with position and rotation channels, the others (named by `name(i)`)
// under it in a chain of `depth` levels, then flat, each with 3 rotation channels; one frame of zeros.
std::string rig(int joints, int depth, const std::function<std::string(int)>& name, const char* root_offset = "0 0 0",
                bool end_site = false) {
  std::string t = std::string("HIERARCHY\nROOT Hips\n{\nOFFSET ") + root_offset +
                  "\nCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n";
  int open = 1;
  for (int i = 1; i < joints; ++i) {
    t += "JOINT " + name(i) + "\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Yrotation Xrotation\n";
    if (open < depth)
      ++open;
    else
      t += "}\n";
  }
  if (end_site) t += "End Site\n{\nOFFSET 0 1 0\n}\n";
  for (int i = 0; i < open; ++i) t += "}\n";
  t += "MOTION\nFrames: 1\nFrame Time: 0.0333333\n0 0 0 0 0 0";
  for (int i = 1; i < joints; ++i) t += " 0 0 0";
  return t + "\n";
}
std::string plain(int i) { return "j" + std::to_string(i); }

// Peak resident memory (KiB) that `f` adds, run in a child process whose high-water mark is reset to its
// current size first (/proc/self/clear_refs 5), so the test process's own history does not count.
long peak_kib_added(const std::function<void()>& f) {
  int fd[2];
  REQUIRE(::pipe(fd) == 0);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    auto status = [](const char* key) {
      std::ifstream s("/proc/self/status");
      std::string l;
      while (std::getline(s, l))
        if (l.rfind(key, 0) == 0) return std::stol(l.substr(std::string(key).size()));
      return -1L;
    };
    { std::ofstream("/proc/self/clear_refs") << "5"; }
    const long base = status("VmRSS:");
    try {
      f();
    } catch (...) {}
    const long added = status("VmHWM:") - base;
    [[maybe_unused]] const ssize_t n = ::write(fd[1], &added, sizeof added);
    ::_exit(0);
  }
  ::close(fd[1]);
  long added = -1;
  REQUIRE(::read(fd[0], &added, sizeof added) == static_cast<ssize_t>(sizeof added));
  ::close(fd[0]);
  int st = 0;
  ::waitpid(pid, &st, 0);
  return added;
}

}  // namespace

TEST_CASE("bvh limits: printable names escape NUL and control bytes", "[io][limits]") {
  using io::limits::printable;
  CHECK(printable(std::string("L\0Hip", 5)) == "L\\0Hip");
  CHECK(printable("a\tb\x01\x7f") == "a\\x09b\\x01\\x7f");
  CHECK(printable("Ünïcödé") == "Ünïcödé");
  CHECK(printable("\xff\xfe") == "\\xff\\xfe");
  CHECK(printable(std::string(100, 'x'), 10) == "xxxxxxxxxx... (100 bytes)");
  CHECK(io::limits::joint_name_problem("LeftHand").empty());
  CHECK(io::limits::joint_name_problem("mixamorig:Left Hand").empty());
  CHECK(io::limits::joint_name_problem(std::string("L\0Hip", 5)) == "holds the control character NUL at byte 1");
  CHECK(io::limits::joint_name_problem("a\xc3") == "is not valid UTF-8");
  CHECK(io::limits::joint_name_problem(std::string(1025, 'a')) == "is 1025 bytes long, at most 1024");
}

TEST_CASE("bvh limits: joint names no model can hold are refused with the line", "[io][limits]") {
  // A NUL in a name: the file is binary data from that byte on; the message shows the line, escaped.
  const std::string nul = rig(3, 3, [](int i) { return i == 1 ? std::string("L\0Hip", 5) : plain(i); });
  const std::string e1 = error_of([&] { io::parse_bvh(nul, "n.bvh"); });
  CHECK_THAT(e1, Catch::StartsWith("[bvh] n.bvh:6: a NUL byte") && Catch::Contains("JOINT L\\0Hip"));
  // Control bytes and over-long names are named by the name rule.
  const std::string ctl = rig(3, 3, [](int i) { return i == 2 ? std::string("R\x01Hip") : plain(i); });
  CHECK(error_of([&] { io::parse_bvh(ctl, "c.bvh"); }) ==
        "[bvh] c.bvh:10: joint name 'R\\x01Hip' holds the control character 0x01 at byte 1");
  const std::string big = rig(3, 3, [](int i) { return i == 1 ? std::string(1 << 20, 'a') : plain(i); });
  CHECK_THAT(error_of([&] { io::parse_bvh(big, "b.bvh"); }),
             Catch::StartsWith("[bvh] b.bvh:6: joint name 'aaaa") &&
                 Catch::EndsWith("(1048576 bytes)' is 1048576 bytes long, at most 1024"));
  const std::string utf = rig(3, 3, [](int i) { return i == 1 ? std::string("bad\xc3(") : plain(i); });
  CHECK(error_of([&] { io::parse_bvh(utf, "u.bvh"); }) == "[bvh] u.bvh:6: joint name 'bad\\xc3(' is not valid UTF-8");
  // A name at the bound reads.
  CHECK(io::parse_bvh(rig(3, 3, [](int i) { return i == 1 ? std::string(1024, 'a') : plain(i); }), "ok.bvh").frames ==
        1);
}

TEST_CASE("bvh limits: joint count, depth and End Sites", "[io][limits]") {
  // 70,000 joints (flat, 2 MB of text): refused at the first joint past the bound.
  CHECK_THAT(error_of([] { io::parse_bvh(rig(70000, 2, plain), "big.bvh"); }),
             Catch::Matches(R"(\[bvh\] big\.bvh:\d+: more than 65536 joints \(no model holds such a rig\))"));
  CHECK(io::parse_bvh(rig(io::limits::kMaxSourceJoints, 2, plain), "max.bvh").skeleton.joints.size() ==
        static_cast<size_t>(io::limits::kMaxSourceJoints));
  // A chain of 256 joints ending in its End Site reads (the End Site is no level); 257 joints do not.
  const io::BvhData d = io::parse_bvh(rig(256, 256, plain, "0 0 0", true), "d.bvh");
  CHECK(d.skeleton.joints.size() == 256);
  CHECK(d.skeleton.joints.back().end_sites.size() == 1);
  CHECK(io::parse_bvh(io::format_bvh(d), "d2.bvh").skeleton.joints.size() == 256);
  CHECK_THAT(error_of([] { io::parse_bvh(rig(257, 257, plain, "0 0 0", true), "d.bvh"); }),
             Catch::Contains("nested deeper than 256 levels"));
  std::string es = "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n";
  for (int i = 0; i < 1025; ++i) es += "End Site\n{\nOFFSET 0 1 0\n}\n";
  es += "}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n0\n";
  CHECK_THAT(error_of([&] { io::parse_bvh(es, "e.bvh"); }), Catch::Contains("has more than 1024 End Sites"));
}

TEST_CASE("bvh limits: offsets beyond the bound after scaling are refused when the clip loads", "[io][limits]") {
  const std::string t =
      "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation "
      "Xrotation\nJOINT Leg\n{\nOFFSET 0 -1e9 0\nCHANNELS 3 Zrotation Yrotation Xrotation\nEnd Site\n{\nOFFSET 0 1 "
      "0\n}\n}"
      "\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n0 0 0 0 0 0 0 0 0\n1 0 0 5 0 0 10 0 0\n";
  io::LoadOptions lo;
  lo.select.family = "generic";
  lo.unit_scale = "1";
  const io::Clip c = io::clip_from_bvh(io::parse_bvh(t, "o.bvh"), lo);
  REQUIRE(c.skeleton.num_joints() == 2);
  CHECK(c.skeleton.offsets[1].y() == -1e9);
  lo.unit_scale = "1000";
  CHECK(error_of([&] { io::clip_from_bvh(io::parse_bvh(t, "o.bvh"), lo); }) ==
        "[clip] o.bvh:6: joint 'Leg': its OFFSET is 1e+12 m after scaling by x1000, more than 1e+09 m");
}

TEST_CASE("bvh limits: a binary file is refused from its first bytes, a large one without reading it", "[io][limits]") {
  const std::string d = sb::test::temp_dir(), zeros = d + "/zeros.bvh";
  {
    // 1000 MB of NULs, sparse (no disk, no page cache): reading it whole would take a second and 1 GB.
    const int fd = ::open(zeros.c_str(), O_CREAT | O_WRONLY | O_TRUNC, 0600);
    REQUIRE(fd >= 0);
    REQUIRE(::ftruncate(fd, off_t{1000} << 20) == 0);
    ::close(fd);
  }
  CHECK(error_of([&] { io::read_bvh(zeros); }) ==
        "[bvh] " + zeros +
            ":1: a NUL byte (at offset 0, in '\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0"
            "\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0\\0'): binary data, not BVH text");
  CHECK(peak_kib_added([&] { io::read_bvh(zeros); }) < 4 * 1024);
  std::remove(zeros.c_str());
  std::remove(d.c_str());
}

TEST_CASE("bvh limits: reading streams the frames (peak memory about the decoded motion)", "[io][limits]") {
  // 60,000 frames of a 21-joint rig (66 channels): 31.7 MB of decoded doubles from a 27 MB file. Holding
  // the file's text as well would add its size; the bound allows the motion, a quarter more and 4 MiB.
  const int J = 21, T = 60000, C = 3 + 3 * J;
  std::string t = rig(J, 5, plain);
  t = t.substr(0, t.find("Frames:")) + "Frames: " + std::to_string(T) + "\nFrame Time: 0.0333333\n";
  std::string line;
  for (int c = 0; c < C; ++c) line += (c ? " " : "") + std::string(c % 2 ? "-12.345" : "1.2345");
  line += "\n";
  const std::string d = sb::test::temp_dir(), path = d + "/long.bvh";
  {
    std::ofstream f(path, std::ios::binary);
    f << t;
    for (int i = 0; i < T; ++i) f << line;
  }
  const double decoded_kib = static_cast<double>(T) * C * sizeof(double) / 1024;
  const long added = peak_kib_added([&] {
    const io::BvhData b = io::read_bvh(path);
    if (b.frames != T) ::_exit(3);
  });
  INFO("decoded " << decoded_kib << " KiB, peak added " << added << " KiB");
  CHECK(added > 0.9 * decoded_kib);  // the measurement sees the motion at all
  CHECK(added < 1.25 * decoded_kib + 4096);
  std::remove(path.c_str());
  std::remove(d.c_str());
}
