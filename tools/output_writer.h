// What generate, blend and reconstruct share (SPEC §9 "Outputs of one command"): their common flags, the
// model loading with inference-only --set overrides, the output file names, the all-or-nothing --force
// check, and the writer that puts one request's outputs (built in memory by api/output.h, the code the
// embedding API uses) into OUT.bvh (foot-fixed unless foot_fix=off), OUT.json (the sidecar),
// OUT.contacts.csv and, with --keep-raw, OUT.raw.bvh; with --format glb (or OUT.glb) OUT.glb and OUT.raw.glb
// instead of the BVHs (io/gltf_writer.h: the contacts and the sidecar's facts inside it too).
// Nothing written depends on the time, the host or the directories given, so identical commands give
// identical bytes. Checked end to end by tests/tools/test_cli_inference.cpp.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "api/session.h"
#include "tools/cli.h"

namespace sb::cli {

struct OutputFiles;

// The flags of every inference verb.
struct InferenceFlags {
  std::string out;                // -o OUT.bvh
  std::string format;             // --format bvh | glb (empty: by OUT's ending, .glb or else bvh)
  bool force = false;             // overwrite existing outputs
  bool no_foot_fix = false;       // = --set foot_fix=off
  bool keep_raw = false;          // also write OUT.raw.bvh (the unfixed motion)
  bool view = false;              // also write OUT.html, the browser viewer page (docs/viewer.md)
  std::vector<std::string> sets;  // --set k=v, §9 options only
  std::string device = "cpu";     // --device cpu | cuda | auto (the generator's device)
  void declare(Args& a);
  // Usage error unless -o was given, or when --format contradicts OUT's ending.
  void require_output(const std::string& verb) const;
  // output_files(out, keep_raw, index, count) plus the viewer page with --view.
  OutputFiles files(int index = -1, int count = 1) const;
  static std::string help();  // the flags' help; the --set list is the table's §9 options
};

// The files of one output. OUT.bvh (or OUT.glb) names them all: OUT.json, OUT.contacts.csv, OUT.raw.bvh (a
// name without the .bvh or .glb ending keeps its name for the motion and gets the endings appended for the
// others).
struct OutputFiles {
  std::string bvh, json, csv, raw;  // bvh: the motion file (a .glb with glb set); raw is empty without --keep-raw
  std::string view;                 // OUT.html with --view, else empty
  bool glb = false;                 // the motion (and raw) files are binary glTF
  std::vector<std::string> all() const;
};
// index < 0: the files of OUT itself; otherwise OUT_NNN (zero-padded to 3 digits, or more for
// counts above 1000) for output `index` of a series. glb: binary glTF (also when OUT ends in .glb).
OutputFiles output_files(const std::string& out, bool keep_raw, int index = -1, int count = 1, bool glb = false);
// Whether `verb` writes glTF: --format glb, or no --format and OUT ending in .glb (any case). A usage error
// for a format other than bvh or glb, and for --format bvh with OUT.glb or --format glb with OUT.bvh.
bool wants_glb(const std::string& verb, const std::string& out, const std::string& format);
// Before anything is computed or written (io::check_output_path for each): every target must be absent
// unless force, a regular file (or a link) if present, creatable in its directory, not the model file
// itself, and no two may coincide. Errors name the first offending file.
void check_outputs(const std::string& verb, const std::vector<OutputFiles>& outputs, const std::string& model_path,
                   bool force);

// Opens the model through the embedding layer (api/session.h) with the --set overrides and --no-foot-fix,
// on --device (auto: cuda when this build and machine have it; cuda where it cannot run is an error).
// Only the §9 inference and export options may be set: anything else was fixed by training (a usage
// error naming the option and its section); values are validated as at training time (usage error on a
// bad one). The opened model records the options that now differ from the stored ones (for the sidecar).
std::shared_ptr<const api::OpenedModel> load_for_inference(const std::string& verb, const std::string& model_path,
                                                           const InferenceFlags& f);

// Builds the outputs of one request in memory (api/output.h: BVH of the foot-fixed motion, sidecar,
// contact CSV, the raw BVH with --keep-raw, the viewer page with --view) and writes the files of `files`
// as one io::OutputSet (all land or none; without `force` none replaces a file, even one created
// meanwhile), then prints one line per file on stdout.
void write_outputs(const api::OpenedModel& om, const api::Inference& inf, const OutputFiles& files, bool force);

}  // namespace sb::cli
