// The model the API tests share: Xia normal + proud, 2 stages, 2 iterations (as the CLI tests train it),
// trained once per test process into a temp directory.
#pragma once
#include <string>

#include "model/model_file.h"
#include "model/trainer.h"
#include "model/training_set.h"
#include "support/cli.h"

namespace sb::test {

inline const std::string& api_tiny_model(const std::string& data) {
  static const std::string path = [&] {
    const std::string p = temp_dir() + "/tiny.skb";
    model::Options o = model::Options::preset("quick");
    o.set("iterations", "2");
    o.set("stages", "2");
    o.set("group_size", "1");
    o.set("critic_steps", "1");
    model::Trainer tr(model::load_training_motions({model::parse_clip_arg(data + "/ganimator/Xia/normal.bvh@0:40"),
                                                    model::parse_clip_arg(data + "/ganimator/Xia/proud.bvh@0:36")},
                                                   o, false),
                      o);
    tr.train({}, {}, {});
    model::save_model(p, tr);
    return p;
  }();
  return path;
}

}  // namespace sb::test
