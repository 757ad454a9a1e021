// The model the API tests share: Xia normal + proud, 2 stages, 2 iterations, trained once per test
// process by the CLI itself (`skelblend train ... --iters 2`, as tests/tools/test_cli_train.cpp does).
#pragma once
#include <string>

#include "support/cli.h"

namespace sb::test {

inline const std::string& api_tiny_model(const std::string& data) {
  static const std::string path = [&] {
    const std::string p = temp_dir() + "/tiny.skb";
    const CliRun r =
        run_cli("train " + data + "/ganimator/Xia/normal.bvh@0:40 " + data + "/ganimator/Xia/proud.bvh@0:36 -o " + p +
                " --preset quick --iters 2 --set stages=2 --set group_size=1 --set critic_steps=1 --quiet");
    REQUIRE(r.rc == 0);
    return p;
  }();
  return path;
}

}  // namespace sb::test
