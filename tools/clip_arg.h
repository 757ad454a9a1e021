// The command line's clip syntax (train, eval, crossfade): PATH or PATH@A:B with A, B in frames at 30 fps
// or seconds ("2s"); the cut is [A, B): walk.bvh@60:240 and walk.bvh@2s:8s are both the 180 frames
// 60..239. Eval and crossfade load such a clip with train's cut, so a baseline and its scores use exactly
// the frames a model was trained on. Header-only so tests and benches share it with the CLI. Checked by
// tests/tools/test_clip_arg.cpp.
#pragma once
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "base/check.h"
#include "io/clip.h"
#include "model/train/training_set.h"

namespace sb::cli {

namespace clip_arg_detail {

inline double parse_time(const std::string& tok, const std::string& arg) {
  SB_CHECK(!tok.empty(), "[clip] {}: expected PATH@FROM:TO with times in frames (at 30 fps) or seconds ('2s')", arg);
  const bool seconds = tok.back() == 's';
  const std::string num = seconds ? tok.substr(0, tok.size() - 1) : tok;
  char* end = nullptr;
  const double v = std::strtod(num.c_str(), &end);
  SB_CHECK(!num.empty() && end && *end == '\0' && std::isfinite(v) && v >= 0,
           "[clip] {}: '{}' is not a time (frames at 30 fps, or seconds like '2s')", arg, tok);
  return seconds ? v : v / 30.0;
}

}  // namespace clip_arg_detail

inline model::ClipSource parse_clip_arg(const std::string& arg) {
  model::ClipSource c;
  const auto at = arg.rfind('@');
  c.path = at == std::string::npos ? arg : arg.substr(0, at);
  if (at != std::string::npos) {
    const std::string range = arg.substr(at + 1);
    const auto colon = range.find(':');
    SB_CHECK(colon != std::string::npos, "[clip] {}: expected PATH@FROM:TO (e.g. walk.bvh@2s:8s or walk.bvh@60:240)",
             arg);
    c.from_s = clip_arg_detail::parse_time(range.substr(0, colon), arg);
    c.to_s = clip_arg_detail::parse_time(range.substr(colon + 1), arg);
    SB_CHECK(*c.to_s > *c.from_s, "[clip] {}: the cut ends before it starts", arg);
    // The end is exclusive at the output's 30 fps (@60:240 is 180 frames): stop half a frame before it.
    *c.to_s -= 0.5 / 30.0;
  }
  c.name = std::filesystem::path(c.path).stem().string();
  return c;
}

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
