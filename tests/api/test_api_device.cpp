// The CLI's --device for blend, generate and reconstruct (docs/api.md "GPU"): cpu gives the bytes of no
// flag at all, an unknown device is a usage error (exit 2), cuda where it cannot run is an error (exit 1)
// that says why and writes nothing, and auto falls back to the CPU there. On the synthetic tiny model of
// the trust tests (no shared data needed). GPU results themselves: tests/cuda/test_cuda_api.cpp.
#include <catch2/catch.hpp>
#include <cstdio>

#include "kernels/cuda_backend.h"
#include "support/model_edit.h"

using namespace sb;
using namespace sb::test;
using Catch::Matchers::Contains;

TEST_CASE("api device: the CLI's --device", "[api][tools]") {
  const TinyModelFile& f = tiny_model_file();
  const std::string d = f.dir + "/device-";
  struct Verb {
    std::string name, args;
  };
  for (const Verb& v : {Verb{"blend", "--map 0:20,ramp:6,1:20 --seed 4"}, Verb{"generate", "--motion 1 --seed 2"},
                        Verb{"reconstruct", "--motion 0"}}) {
    INFO(v.name);
    const std::string base = v.name + " " + f.path + " " + v.args + " --set foot_fix_iters=5 --force -o " + d;
    REQUIRE(run_cli(base + v.name + "-plain.bvh").rc == 0);
    REQUIRE(run_cli(base + v.name + "-cpu.bvh --device cpu").rc == 0);
    CHECK(slurp(d + v.name + "-cpu.bvh") == slurp(d + v.name + "-plain.bvh"));

    CliRun r = run_cli(base + v.name + "-bad.bvh --device gpu");
    CHECK(r.rc == 2);
    CHECK_THAT(r.err, Contains("[" + v.name + "] --device must be cpu, cuda or auto, got 'gpu'"));

    if (!cuda::available()) {
      const std::string out = d + v.name + "-cuda.bvh";
      r = run_cli(base + v.name + "-cuda.bvh --device cuda");
      CHECK(r.rc == 1);
      CHECK_THAT(r.err, Contains("[" + v.name + "] device cuda: ") &&
                            Contains(cuda::compiled() ? "no usable CUDA device" : "built without CUDA"));
      std::FILE* fh = std::fopen(out.c_str(), "rb");
      CHECK(fh == nullptr);  // nothing written
      if (fh) std::fclose(fh);
      REQUIRE(run_cli(base + v.name + "-auto.bvh --device auto").rc == 0);
      CHECK(slurp(d + v.name + "-auto.bvh") == slurp(d + v.name + "-plain.bvh"));
    }
  }
}
