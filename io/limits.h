// The limits of what a motion may hold, defined once: the BVH reader (io/bvh_reader.cpp), the clip loader
// (io/clip.cpp), the training set (model/train/training_set.cpp) and the model-file reader
// (model/file/model_file_checks.cpp) all use these, so a clip that reads and trains is a model that loads, and
// a model that loads exports a BVH that reads back. Far above any real rig (tens of joints, names of a
// few dozen bytes, offsets of centimetres to metres), far below what would exhaust memory or overflow FK.
// docs/outputs.md "Inputs" lists them. Checked by tests/io/test_bvh_limits.cpp.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace sb::io::limits {

inline constexpr int kMaxDepth = 256;               // joints nested in joints (an End Site below the deepest is fine)
inline constexpr int kMaxSourceJoints = 1 << 16;    // joints of a source rig (the BVH hierarchy)
inline constexpr int kMaxEndSites = 1024;           // End Sites of one joint
inline constexpr size_t kMaxJointNameBytes = 1024;  // a joint name, as written in the file
inline constexpr int kMaxKeptJoints = 1024;         // joints a model keeps (J)
inline constexpr int kMaxContacts = 64;             // contact joints (n_c)
inline constexpr int kMaxMotions = 1024;            // clips of one model (K)
inline constexpr size_t kMaxClipNameBytes = 1024;   // a clip's name (its file's stem)
inline constexpr double kMaxMagnitude = 1e9;        // |x| of a value, offset or translation (file units and metres)
inline constexpr size_t kMaxHierarchyBytes = 64 << 20;  // the text before the first frame line of a BVH file

// Why `name` cannot be a joint name, or "" if it can: a joint name is 1..kMaxJointNameBytes bytes of valid
// UTF-8 without control characters (NUL, tab, newline, DEL, ...) and without '{', with no leading,
// trailing or doubled spaces: exactly what the BVH writer writes and the reader reads back unchanged.
std::string joint_name_problem(std::string_view name);

// `s` for a message: control bytes and invalid UTF-8 as \xNN (\0 for NUL), a backslash doubled, cut
// after `max_bytes` with "..." and the full length. A name holding a NUL no longer cuts the message.
std::string printable(std::string_view s, size_t max_bytes = 64);

// True if `s` is valid UTF-8 (no overlong forms, no surrogates, at most U+10FFFF).
bool valid_utf8(std::string_view s);

}  // namespace sb::io::limits
