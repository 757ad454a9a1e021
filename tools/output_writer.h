// What generate, blend and reconstruct share (SPEC §9 "Outputs of one command"): their common flags, the
// model loading with inference-only --set overrides, the --motion lookup, the output file names, the
// all-or-nothing --force check, and the writer that turns one sampled result into OUT.bvh (foot-fixed
// unless foot_fix=off), OUT.json (the sidecar), OUT.contacts.csv and, with --keep-raw, OUT.raw.bvh.
// Nothing written depends on the time, the host or the directories given, so identical commands give
// identical bytes. Checked end to end by tests/tools/test_cli_inference.cpp.
#pragma once
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "model/idmap.h"
#include "model/model_file.h"
#include "model/sampler.h"
#include "tools/cli.h"

namespace sb::cli {

struct OutputFiles;

// The flags of every inference verb.
struct InferenceFlags {
  std::string out;                // -o OUT.bvh
  bool force = false;             // overwrite existing outputs
  bool no_foot_fix = false;       // = --set foot_fix=off
  bool keep_raw = false;          // also write OUT.raw.bvh (the unfixed motion)
  bool view = false;              // also write OUT.html, the browser viewer page (docs/viewer.md)
  std::vector<std::string> sets;  // --set k=v, §9 options only
  void declare(Args& a);
  // Usage error unless -o was given.
  void require_output(const std::string& verb) const;
  // output_files(out, keep_raw, index, count) plus the viewer page with --view.
  OutputFiles files(int index = -1, int count = 1) const;
  static const char* help;
};

// The files of one output. OUT.bvh names them all: OUT.json, OUT.contacts.csv, OUT.raw.bvh (a name
// without the .bvh ending keeps its name for the BVH and gets the endings appended for the others).
struct OutputFiles {
  std::string bvh, json, csv, raw;  // raw is empty without --keep-raw
  std::string view;                 // OUT.html with --view, else empty
  std::vector<std::string> all() const;
};
// index < 0: the files of OUT itself; otherwise OUT_NNN (zero-padded to 3 digits, or more for
// counts above 1000) for output `index` of a series.
OutputFiles output_files(const std::string& out, bool keep_raw, int index = -1, int count = 1);
// Before anything is computed or written (io::check_output_path for each): every target must be absent
// unless force, a regular file (or a link) if present, creatable in its directory, not the model file
// itself, and no two may coincide. Errors name the first offending file.
void check_outputs(const std::string& verb, const std::vector<OutputFiles>& outputs, const std::string& model_path,
                   bool force);

// Loads the model and applies --no-foot-fix and the --set overrides to its options. Only the §9
// inference and export options may be set: anything else was fixed by training (a usage error naming the
// option and its section); values are validated as at training time (usage error on a bad one).
// `changed` receives the options that now differ from the stored ones (for the sidecar).
model::Model load_for_inference(const std::string& verb, const std::string& model_path, const InferenceFlags& f,
                                std::vector<std::pair<std::string, std::string>>* changed);

// --motion K: an index 0..K-1 or a clip name. Error: "[verb] motion 7 is not in MODEL (it has 2: a, b)".
int resolve_motion(const std::string& verb, const model::Model& m, const std::string& model_path,
                   const std::string& arg);

// What the sidecar records about how an output came about.
struct OutputRecord {
  std::string verb;
  std::string model_path;  // only its file name goes into the sidecar
  const model::IdMap* map = nullptr;
  std::optional<uint64_t> seed;                                          // none for reconstruct (z* is fixed)
  std::optional<int> motion;                                             // generate / reconstruct
  bool force = false;                                                    // --force: existing files may be replaced
  int index = 0, count = 1;                                              // position in a generate --count series
  std::vector<std::pair<std::string, std::string>> inference_overrides;  // options changed on this command
};

// Decodes r, applies the foot fix (unless foot_fix=off), exports and writes the files of `files` as one
// io::OutputSet (all land or none; without rec.force none replaces a file, even one created meanwhile),
// then prints one line per file on stdout; the viewer page (--view) last, from the written files.
void write_outputs(model::Model& m, const model::SampleResult& r, const OutputRecord& rec, const OutputFiles& files);

}  // namespace sb::cli
