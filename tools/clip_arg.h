// The command line's clip syntax (train, eval, crossfade): PATH or PATH@A:B with A, B in frames at 30 fps
// or seconds ("2s"); the cut is [A, B): walk.bvh@60:240 and walk.bvh@2s:8s are both the 180 frames
// 60..239. Eval and crossfade load such a clip with train's cut, so a baseline and its scores use exactly
// the frames a model was trained on. Header-only so tests and benches share it with the CLI. Checked by
// tests/tools/test_clip_arg.cpp.
#pragma once
#include <string>

#include "io/clip.h"
#include "model/train/training_run.h"
#include "model/train/training_set.h"

namespace sb::cli {

// The parser itself is the training run's (model/train/training_run.h), which the embedding API shares.
inline model::ClipSource parse_clip_arg(const std::string& arg) { return model::parse_clip_source(arg); }

struct NamedClip {
  std::string name;  // the file's stem (as train names clips)
  io::Clip clip;
};

inline NamedClip load_clip_arg(const std::string& arg, io::LoadOptions lo) {
  const model::ClipSource c = parse_clip_arg(arg);
  if (c.from_s) lo.from_s = c.from_s;
  if (c.to_s) lo.to_s = c.to_s;
  return {c.name, io::load_clip(c.path, lo)};
}

}  // namespace sb::cli
