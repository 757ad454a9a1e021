// The readers behind load_model and restore_trainer (docs/checkpoint-format.md "Trust"): a model file is
// trusted for nothing, so each JSON entry is parsed here with every field range-checked, and the parts are
// then checked against each other (skeleton against its source rig, network against the skeleton and the
// options, lengths against the stored motions) before anything indexes with them. Errors name the file
// and the entry: "[model] m.skb: entry 'motion1.skeleton': source_index[3] = 1000000000 is outside 0..30".
// Checked by tests/model/test_model_trust.cpp (one case per field) and tests/model/test_model_fuzz.cpp.
#pragma once
#include <string>
#include <utility>

#include "base/check.h"
#include "io/json.h"
#include "io/limits.h"
#include "io/motion.h"
#include "model/net/gan.h"
#include "model/config/options.h"

namespace sb::model::trust {

// Bounds on counts that size allocations not stored in the file itself: the limits the BVH reader and
// the training set apply too (io/limits.h), so that what trains loads. The paper's network is about 10^8
// bytes of dense weights.
inline constexpr int kMaxJoints = io::limits::kMaxKeptJoints;          // kept joints J
inline constexpr int kMaxSourceJoints = io::limits::kMaxSourceJoints;  // joints of a source rig
inline constexpr int kMaxContacts = io::limits::kMaxContacts;          // n_c
inline constexpr int kMaxMotions = io::limits::kMaxMotions;            // K
inline constexpr int kMaxStages = 64;                                  // S
inline constexpr int64_t kMaxDenseWeights = int64_t(1) << 28;          // floats the networks may hold (1 GiB)

// One entry of one file, for messages.
struct Where {
  std::string path, entry;
  [[noreturn]] void fail(const std::string& problem) const;
  template <typename... A>
  void check(bool ok, const char* fmt_str, A&&... a) const {
    if (!ok) fail(fmt::format(fmt::runtime(fmt_str), std::forward<A>(a)...));
  }
};

// Runs f; an sb::Error from inside (a JSON type error, an option's validation, an engine check) comes out
// as "[model] FILE: entry 'NAME': <its message without its tag>", unless it already names the file.
template <class F>
auto within(const Where& w, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const sb::Error& e) {
    if (e.message().find(w.path + ": ") != std::string::npos) throw;
    w.fail(e.message());
  }
}

// The JSON entries, parsed and checked on their own (counts, ranges, finiteness, a tree of parents).
io::SourceRig read_rig(const io::json::Value& o, const Where& w);
// source_index is checked against the rig's joints, names and Euler orders against theirs, each kept
// parent is an ancestor of its joint in the rig, and the root is the rig's motion root.
io::Skeleton read_skeleton(const io::json::Value& o, const io::SourceRig& rig, const Where& w);
// Format 1 stored the network configuration as an entry "network" (format 2 derives it: model/net/network_config.h).
// Its shapes are parsed and range-checked here; the modulation settings stay the text format 1 wrote.
struct StoredNetwork {
  GanConfig shape;
  std::string cond_type, cond_norm, cond_position;
};
StoredNetwork read_network(const io::json::Value& o, const Where& w);
// A format-1 file's stored configuration must be exactly the one derived from motion 0's skeleton, the
// options, K and S (neighbour lists, map channels, conditioned stages, modulation settings); a difference
// is named. `opt` gives the option text for the messages.
void check_stored_network(const StoredNetwork& stored, const GanConfig& derived, const io::Skeleton& sk,
                          const Options& opt, int64_t K, const Where& w);

// The networks must be small enough to build: dense weights within kMaxDenseWeights, masked ones within
// what the file's "net.*" entries hold (`stored_elements`), so that the allocation stays proportional to
// the file.
void check_network_size(const GanConfig& cfg, uint64_t stored_elements, const Where& w);

// The effective frame time: finite and inside the range the BVH reader accepts ([1e-4 s, 1 s]), so an
// exported file always reads back.
void check_frame_time(double ft, const Where& w);

// train.group / train.iteration / train.finished against the group count and iterations per group:
// finished = 1 with group = groups and iteration 0, or finished = 0 with 0 <= group < groups and
// 0 <= iteration <= iterations.
void check_progress(int64_t group, int64_t iteration, int64_t finished, int64_t groups, int64_t iterations,
                    const std::string& path);

}  // namespace sb::model::trust
