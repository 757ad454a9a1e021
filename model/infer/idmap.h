// Skeleton id maps (SPEC §6): the inference map grammar ("0:60,ramp:15,1:60"), its JSON file forms
// (segments or per-frame soft weights), the per-frame weights w_k(t) and switch points they imply, and the
// two encodings (scalar, one-hot) as a plain channels x frames float buffer the model wraps into a tensor.
// The user-facing description is docs/id-map.md. Checked by tests/model/test_idmap.cpp (hand-computed
// weights, every error message, a fuzz test).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "io/json.h"

namespace sb::model {

// How one segment is entered from the previous one. `soft` marks switches found in explicit weight maps.
enum class Transition { hard, ramp, smooth, soft };
const char* transition_name(Transition t);
// The transition's blend curve f(u) on u in [0, 1]: u (ramp) or 3u^2 - 2u^3 (smooth); hard: step at 0.5.
double transition_curve(Transition t, double u);

struct MapSegment {
  int motion = 0;
  int64_t start = 0, frames = 0;        // the segment's own frames [start, start + frames)
  Transition enter = Transition::hard;  // how it is entered (hard for the first segment)
  int64_t transition_frames = 0;        // r of the ramp/smooth token before it (frames before start)
};

// A place where the motion changes. b ("at") is s + r/2 for a transition over [s, s + r), or the first
// frame of the next segment for a hard switch; for weight maps, where the weights of the outgoing and the
// incoming motion cross (interpolated between frame centres), which gives the same b for the same weights.
struct MapSwitch {
  double at = 0;
  int from = 0, to = 0;
  int64_t start = 0, frames = 0;  // the transition's window (frames = 0 for hard switches and weight maps)
  Transition kind = Transition::hard;
};

// What a map is resolved against.
struct MapContext {
  int64_t motions = 0;             // K, the trained motions
  std::vector<std::string> names;  // clip names (empty, or K of them)
  int fps = 30;                    // seconds -> frames (the output's 30 fps)
  // Longest accepted map (T_out): 100000 frames, ~55 min at 30 fps. Sampling holds every stage of the
  // whole output in memory (issue 8: 100000 frames took 3 GB and 21 s), so 10x more would need ~26 GB.
  int64_t max_frames = 100000;
};

struct IdMap {
  int64_t motions = 0, frames = 0;
  std::vector<double> weights;       // frames x motions, row-major; each row >= 0 and sums to 1
  std::vector<MapSegment> segments;  // as written (empty for weight maps)
  std::vector<MapSwitch> switches;   // only where the motion really changes

  double weight(int64_t t, int64_t k) const { return weights[static_cast<size_t>(t * motions + k)]; }
  // The motion weighted most at frame t (lowest index on ties): root start and offsets use dominant(0).
  int dominant(int64_t t) const;
  std::vector<double> switch_points() const;
  bool from_weights() const { return segments.empty(); }
  // Canonical grammar text with indices and frame counts ("0:60,ramp:15,1:60"); segment maps only.
  std::string to_string() const;
  // The JSON file form (segments or weights) that parse_map_json reads back to the same map.
  io::json::Value to_json() const;
};

// The text grammar. Errors: "[idmap] token N 'TEXT' (column C): why".
IdMap parse_map(const std::string& text, const MapContext& ctx);
// The JSON forms, from text or from a parsed document. Errors: "[idmap] segments[i] (line L, column C): why".
IdMap parse_map_json(const std::string& json_text, const MapContext& ctx);
IdMap map_from_json(const io::json::Value& doc, const MapContext& ctx);
// A command-line --map argument: a path ending in .json or naming an existing file is read as a JSON map
// file; text starting with '{' is JSON; anything else is the grammar.
IdMap read_map_argument(const std::string& arg, const MapContext& ctx);
// Motion k for all frames (generate, reconstruct, and the training maps: v = k, w = e_k).
IdMap constant_map(int motion, int64_t frames, int64_t motions);
// Soft weights (frames x motions): rows must be finite, >= 0 and not all zero; they are normalised.
IdMap map_from_weights(const std::vector<double>& weights, int64_t frames, int64_t motions);

// Clip names must stay addressable by the grammar: "" when `name` is usable, else why not. The trainer
// calls check_clip_names (reserved words, digits-only, commas, surrounding spaces, duplicates).
std::string clip_name_problem(const std::string& name);
void check_clip_names(const std::vector<std::string>& names);

// ---- encodings ---------------------------------------------------------------------------------------

enum class IdEncoding { automatic, scalar, onehot };
IdEncoding parse_id_encoding(const std::string& s);  // "auto" | "scalar" | "onehot"
const char* id_encoding_name(IdEncoding e);
// auto: scalar for K <= 2, one-hot otherwise.
IdEncoding resolve_id_encoding(IdEncoding e, int64_t motions);
// Channels per entity block of the one-hot encoding: q = max(6, K).
int64_t onehot_block(int64_t motions);
// C_m: C (= feature_channels) for scalar, q * E for one-hot.
int64_t map_channels(IdEncoding e, int64_t motions, int64_t entities, int64_t feature_channels);

struct EncodedMap {
  IdEncoding encoding = IdEncoding::scalar;  // resolved
  int64_t channels = 0, frames = 0;
  std::vector<float> data;  // channels x frames, row-major (a (C_m, T_out) tensor's contiguous layout)
  float at(int64_t c, int64_t t) const { return data[static_cast<size_t>(c * frames + t)]; }
};

// scalar: every one of the feature_channels rows holds v(t) = Σ_k k·w_k(t). one-hot: entity block e holds
// w_k(t) in channel e·q + k (k < K), zeros in the rest.
EncodedMap encode_map(const IdMap& map, IdEncoding encoding, int64_t entities, int64_t feature_channels);

}  // namespace sb::model
