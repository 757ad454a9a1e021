// A clip argument of eval and crossfade, with train's cut syntax (CLIP.bvh@FROM:TO, frames at 30 fps or
// seconds), so a baseline and its scores use exactly the frames a model was trained on.
#pragma once
#include <string>

#include "io/clip.h"
#include "model/training_set.h"

namespace sb::cli {

struct NamedClip {
  std::string name;  // the file's stem (as train names clips)
  io::Clip clip;
};

inline NamedClip load_clip_arg(const std::string& arg, io::LoadOptions lo) {
  const model::ClipArg c = model::parse_clip_arg(arg);
  if (c.from_s) lo.from_s = c.from_s;
  if (c.to_s) lo.to_s = c.to_s;
  return {c.name, io::load_clip(c.path, lo)};
}

}  // namespace sb::cli
