// `skelblend convert`'s pipeline on a streamed clip (io/clip.h): the motion through the feature
// representation and back (contact labels, encode, decode) and out as the BVH the model would export,
// a block of frames at a time, so that nothing of the size of the whole motion is held beside the clip's
// source frames. The text is the same, byte for byte, as format_bvh(export_bvh(decode_features(
// encode_features(motion, contact_labels(motion))))) on the whole motion: checked by
// tests/io/test_streamed_clip.cpp (blocks of several sizes against that whole-array path).
#pragma once
#include <functional>
#include <string>

#include "io/bvh.h"
#include "io/clip.h"
#include "io/export.h"

namespace sb::io {

// Hands the BVH text to `sink` in order (the header first, then the lines of each block); returns the
// output's header (hierarchy, frame count and time; no values). `path` names the output in messages.
BvhData convert_streamed(const StreamedClip& clip, const ExportOptions& opt, const std::string& path,
                         const std::function<void(const std::string&)>& sink, int block = 2048);

}  // namespace sb::io
