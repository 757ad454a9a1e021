// The installed package end to end: `cmake --install` of this build into a temp prefix, the standalone
// project tools/examples configured with find_package(skelblend) and built, its C blend_example run
// against the CLI (same bytes for the same model and map with the default seed), its C train_example
// training the API tests' tiny model (the CLI's model bytes) and blending with it, pkg-config reading the
// installed skelblend.pc, the library exporting only the API, and the Python ctypes example printing the
// first frame's root position as the C++ API reads it (when python3 exists).
#include <catch2/catch.hpp>
#include <cstdio>
#include <fstream>

#include "io/atomic_file.h"
#include "skelblend/skelblend.hpp"
#include "support/data.h"
#include "tiny_model.h"

using sb::test::slurp;

namespace {

// Runs a shell command, output to a log file attached on failure; returns the exit code.
int sh(const std::string& cmd, const std::string& log) {
  const int st = std::system((cmd + " >" + log + " 2>&1").c_str());
  const int rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  UNSCOPED_INFO(cmd << "\n-> " << rc << "\n" << slurp(log));
  return rc;
}

}  // namespace

TEST_CASE("api install: find_package(skelblend), the C example = the CLI, pkg-config, Python", "[api][install][slow]") {
  SB_REQUIRE_DATA(data);
  const std::string& model = sb::test::api_tiny_model(data);
  const std::string d = sb::test::temp_dir(), prefix = d + "/prefix", log = d + "/log.txt";
  const std::string cmake = SKELBLEND_CMAKE;
  REQUIRE(sh("'" + cmake + "' --install '" + SKELBLEND_BUILD_DIR + "' --prefix '" + prefix + "'", log) == 0);
  REQUIRE(sh("'" + cmake + "' -S '" + SKELBLEND_SOURCE_DIR + "/tools/examples' -B '" + d + "/ex' -G '" +
                 SKELBLEND_CMAKE_GENERATOR + "' -DCMAKE_BUILD_TYPE=Release '-DCMAKE_PREFIX_PATH=" + prefix + "'",
             log) == 0);
  REQUIRE(sh("'" + cmake + "' --build '" + d + "/ex'", log) == 0);

  const std::string map = "normal:20,ramp:10,proud:20";
  REQUIRE(sh("'" + d + "/ex/blend_example' '" + model + "' " + map + " '" + d + "/ex.bvh'", log) == 0);
  CHECK_THAT(slurp(log), Catch::Contains("50 frames"));
  REQUIRE(sh(std::string(SKELBLEND_BINARY) + " blend '" + model + "' --map " + map + " -o '" + d + "/cli.bvh'", log) ==
          0);
  const std::string ex = slurp(d + "/ex.bvh");
  CHECK(ex.size() > 1000);
  CHECK(ex == slurp(d + "/cli.bvh"));
  // A bad map: exit 1 with the library's message.
  CHECK(sh("'" + d + "/ex/blend_example' '" + model + "' walk:10 '" + d + "/bad.bvh'", log) == 1);
  CHECK_THAT(slurp(log), Catch::Contains("unknown motion 'walk'"));

  // train_example trains the tiny model's settings on its clips: the CLI's model bytes, and the blend above.
  const std::string clips = data + "/ganimator/Xia/normal.bvh@0:40 " + data + "/ganimator/Xia/proud.bvh@0:36";
  REQUIRE(sh("'" + d + "/ex/train_example' '" + d + "/t.skb' " + map + " '" + d + "/t.bvh' " + clips, log) == 0);
  CHECK_THAT(slurp(log), Catch::Contains("group 2/2 it 2/2: 100%") && Catch::Contains("in 4 iterations") &&
                             Catch::Contains("50 frames"));
  CHECK(slurp(d + "/t.skb") == slurp(model));
  CHECK(slurp(d + "/t.bvh") == ex);
  // A clip that is not there: exit 1 with the library's message, no model.
  CHECK(sh("'" + d + "/ex/train_example' '" + d + "/u.skb' " + map + " '" + d + "/u.bvh' '" + d + "/none.bvh'", log) ==
        1);
  CHECK_THAT(slurp(log), Catch::Contains("none.bvh"));
  CHECK(!sb::io::path_exists(d + "/u.skb"));

  // The installed tree: headers, the versioned library, the package config and pkg-config file.
  const std::string lib = prefix + "/lib/libskelblend.so";
  CHECK(sb::test::slurp(prefix + "/include/skelblend/skelblend.h").find("sb_blend") != std::string::npos);
  CHECK(sh("test -f '" + prefix + "/include/skelblend/skelblend.hpp' && test -L '" + lib + "' && test -f '" + prefix +
               "/lib/cmake/skelblend/skelblendConfigVersion.cmake'",
           log) == 0);
  if (sh("command -v pkg-config", log) == 0) {
    const std::string pc = "PKG_CONFIG_PATH='" + prefix + "/lib/pkgconfig' pkg-config ";
    REQUIRE(sh(pc + "--modversion skelblend", log) == 0);
    CHECK(slurp(log) == SKELBLEND_VERSION "\n");
    // The flags point into the prefix the package was installed to (the .pc file finds itself).
    REQUIRE(sh(pc + "--cflags --libs skelblend", log) == 0);
    const std::string flags = slurp(log);
    CHECK_THAT(flags, Catch::Contains("-lskelblend") && Catch::Contains("/include"));
    std::ofstream(d + "/pc.c") << "#include <skelblend/skelblend.h>\n"
                                  "int main(void) { return sb_abi_version() - SKELBLEND_ABI_VERSION; }\n";
    REQUIRE(sh("cc -Werror '" + d + "/pc.c' -o '" + d + "/pc' $(" + pc + "--cflags --libs skelblend) -Wl,-rpath,'" +
                   prefix + "/lib' && '" + d + "/pc'",
               log) == 0);
  }
  // Only the API is exported: no engine, model or fmt symbol leaks into the host process.
  if (sh("command -v nm", log) == 0) {
    REQUIRE(sh("nm -D -C --defined-only '" + lib + "'", log) == 0);
    const std::string syms = slurp(log);
    CHECK_THAT(syms, Catch::Contains("sb_blend") && Catch::Contains("skelblend::Model::open") &&
                         Catch::Contains("sb_training_run") && Catch::Contains("skelblend::Training::run"));
    CHECK(syms.find("sb::") == std::string::npos);
    CHECK(syms.find("fmt::") == std::string::npos);
  }

  if (sh("command -v python3", log) != 0) {
    WARN("skipped the ctypes example: no python3");
    return;
  }
  REQUIRE(sh("python3 '" + std::string(SKELBLEND_SOURCE_DIR) + "/tools/examples/first_frame.py' '" + lib + "' '" +
                 model + "' " + map,
             log) == 0);
  const std::vector<double> root = skelblend::Model::open(model).blend(map).root_positions();
  char want[128];
  std::snprintf(want, sizeof want, "root %.6f %.6f %.6f\n", root[0], root[1], root[2]);
  CHECK(slurp(log) == want);
}
