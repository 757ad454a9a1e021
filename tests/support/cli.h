// Running the built skelblend binary from a test: exit code, stdout and stderr (captured through temp
// files), plus small file helpers. SKELBLEND_BINARY is defined by CMake for the test target.
#pragma once
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "support/temp_dir.h"

namespace sb::test {

struct CliRun {
  int rc;
  std::string out, err;
};

inline std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Runs `skelblend ARGS` (ARGS is shell text) and returns what it did; the command and its output are
// attached to the next assertion as INFO.
inline CliRun run_cli(const std::string& args) {
  char tmpl[] = "/tmp/sb_cli_XXXXXX";
  const int fd = mkstemp(tmpl);
  REQUIRE(fd >= 0);
  close(fd);
  const std::string o = std::string(tmpl) + ".out", e = std::string(tmpl) + ".err";
  const std::string cmd = std::string(SKELBLEND_BINARY) + " " + args + " >" + o + " 2>" + e + " </dev/null";
  const int st = std::system(cmd.c_str());
  CliRun r{WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(o), slurp(e)};
  std::remove(o.c_str());
  std::remove(e.c_str());
  std::remove(tmpl);
  UNSCOPED_INFO("skelblend " << args << "\nstdout: " << r.out << "\nstderr: " << r.err);
  return r;
}

// The smallest real training the CLI tests use: two short Xia cuts, one iteration of two stages.
inline const std::string kTinyTrain = " --preset quick --iters 1 --set stages=2 --set critic_steps=1 --quiet";

inline std::string tiny_xia_clips(const std::string& data) {
  return data + "/ganimator/Xia/normal.bvh@0:40 " + data + "/ganimator/Xia/proud.bvh@0:36";
}

// A model trained that way, once per test process.
inline const std::string& tiny_xia_model(const std::string& data) {
  static const std::string path = [&] {
    const std::string p = temp_dir() + "/tiny.skb";
    const auto r = run_cli("train " + tiny_xia_clips(data) + " -o " + p + kTinyTrain);
    REQUIRE(r.rc == 0);
    return p;
  }();
  return path;
}

}  // namespace sb::test
