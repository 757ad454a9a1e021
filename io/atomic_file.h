// Every output skelblend writes (model files, BVH, JSON, CSV, logs) is created through here, so that
// (docs/outputs.md): a half-written file never appears under a final name (temp file beside the target,
// fsync, then link/rename, then fsync of the directory); an existing file is never replaced unless the
// caller allows it, even when someone creates it while we work (the temp file is hard-linked into place,
// which fails when the name is taken: no window between check and creation); nothing that is not a
// regular file (directory, device, FIFO, socket) is ever replaced; an OutputSet lands all of its files or
// none; temp files of a killed run are removed by a later run that can prove they are its own. Errors are
// sb::Error naming the file and the OS reason, tagged with `who`. Checked by tests/io/test_output_set.cpp
// and tests/io/test_checkpoint.cpp.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace sb::io {

// What may be at a target when its new file takes its place.
enum class Replace {
  never,    // nothing at all (no --force): an existing name is an error, also one created meanwhile
  regular,  // a regular file or a symbolic link (the link is replaced, its target untouched)
};

// "<path>.tmp.<pid>.<n>": a fresh temp name beside `path` (same directory, so publishing never crosses
// file systems); pid + a per-process counter, so two writers never share one.
std::string temp_name(const std::string& path);

// Moves the finished, fsync'ed file `temp` to `path` under `mode`. Replace::never links it into place
// (link(2); where the file system has no hard links, renameat2 RENAME_NOREPLACE), so a file created at
// `path` by someone else at any moment is never replaced. Replace::regular renames over a regular file
// or a link and refuses anything else. Returns true when something was replaced. On failure `temp` is
// left in place for the caller to remove or keep.
bool publish(const std::string& temp, const std::string& path, Replace mode, const char* who);

// Before any work is done for an output: throws unless a file could be created at `path` under `mode`.
// Refused: an empty path or one ending in '/'; a missing parent directory; a directory, device, FIFO or
// socket at `path` (whatever the mode); an existing name under Replace::never; `path` being one of the
// `inputs` (same device and inode: "[who] PATH is the ROLE; choose another output name"), each given as
// {path, role}; a directory where no file can be created (a probe file is created and removed, which
// also catches read-only file systems and names too long for the temp file).
void check_output_path(const std::string& path, Replace mode,
                       const std::vector<std::pair<std::string, std::string>>& inputs, const char* who);

// Removes temp files "<path>.tmp.<pid>.<n>[...]" left by a killed run: only those whose pid is not a
// live process and whose first bytes equal `header` (the first bytes of the file now being written, so
// the file is provably the same kind of output). Returns how many were removed. An empty header removes
// nothing.
int remove_stale_temps(const std::string& path, const std::string& header);

// All or nothing: files are staged (written whole to temp files and fsync'ed), and commit() publishes
// them in order; if any publish fails, those already published are undone (a new file is removed, a
// replaced one gets its old contents back from a hard-linked backup) and the error is thrown. A set
// destroyed without commit() removes its temp files.
class OutputSet {
 public:
  OutputSet(const char* who, Replace mode) : who_(who), mode_(mode) {}
  ~OutputSet();
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;
  // Writes `data` to a temp file for `path` (removing stale temps of `path` first, see above).
  void stage(const std::string& path, const void* data, size_t size);
  void stage(const std::string& path, const std::string& data) { stage(path, data.data(), data.size()); }
  void stage(const std::string& path, const std::vector<uint8_t>& data) { stage(path, data.data(), data.size()); }
  // Takes over a finished temp file the caller wrote (e.g. a model file from save_model).
  void adopt(const std::string& path, const std::string& temp);
  void commit();

 private:
  struct Entry {
    std::string path, temp, backup;
    bool published = false, replaced = false;
  };
  void rollback();
  std::string who_;
  Replace mode_;
  std::vector<Entry> entries_;
  bool committed_ = false;
};

// One file written in pieces (a long BVH text, without the whole of it in memory), with the guarantees of
// write_file_atomic: the pieces go to a temp file beside `path` (created at the first write, after stale
// temps of `path` whose first bytes equal this file's are removed), and commit() fsyncs it and publishes
// it through an OutputSet under `mode`. Destroyed without commit(), it removes its temp file.
class OutputStream {
 public:
  OutputStream(std::string path, const char* who, Replace mode);
  ~OutputStream();
  OutputStream(const OutputStream&) = delete;
  OutputStream& operator=(const OutputStream&) = delete;
  void write(const void* data, size_t size);
  void write(const std::string& data) { write(data.data(), data.size()); }
  void commit();

 private:
  void discard();
  std::string path_, who_, temp_;
  Replace mode_;
  int fd_ = -1;
  uint64_t written_ = 0;
  bool committed_ = false;
};

// One file through an OutputSet: replaces (or creates) `path` under `mode`.
void write_file_atomic(const std::string& path, const void* data, size_t size, const char* who = "io",
                       Replace mode = Replace::regular);
void write_file_atomic(const std::string& path, const std::string& data, const char* who = "io",
                       Replace mode = Replace::regular);
void write_file_atomic(const std::string& path, const std::vector<uint8_t>& data, const char* who = "io",
                       Replace mode = Replace::regular);

// Reads a whole regular file through io/input_file.h (devices, FIFOs and directories are refused at
// once, so a stray /dev/zero or FIFO neither hangs nor fills memory), at most `max_bytes`.
std::vector<uint8_t> read_file_bytes(const std::string& path, const char* who = "io",
                                     uint64_t max_bytes = uint64_t{1} << 34);

// True when something (file, directory, link) exists at the path; for --force checks.
bool path_exists(const std::string& path);

}  // namespace sb::io
