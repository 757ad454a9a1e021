// Whole-file I/O for every output skelblend writes (model files, BVH, JSON, CSV): write_file_atomic()
// leaves either the previous file or the complete new one at the path, never a half-written one, even when
// the process is killed or the machine loses power mid-write (temp file in the same directory, fsync,
// rename, fsync of the directory). read_file_bytes() reads a regular file whole. Both throw sb::Error
// naming the file and the OS reason. The overwrite policy (--force) is the caller's: these helpers replace.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace sb::io {

// Replaces (or creates) `path` with exactly `size` bytes from `data`. The bytes first go to a temp file
// "<path>.tmp.<pid>.<n>" beside the target (same directory, so the rename cannot cross file systems),
// which is fsync'ed and renamed over the target; on any failure the temp file is removed and the old file
// (if any) is untouched. A symbolic link at `path` is replaced by the file, not followed. `who` is the message tag, e.g. "checkpoint" gives "[checkpoint] PATH: ...".
void write_file_atomic(const std::string& path, const void* data, size_t size, const char* who = "io");
void write_file_atomic(const std::string& path, const std::string& data, const char* who = "io");
void write_file_atomic(const std::string& path, const std::vector<uint8_t>& data, const char* who = "io");

// Reads a whole regular file (devices, FIFOs and directories are refused, so a stray /dev/zero neither
// hangs nor fills memory). The buffer is sized from the file's real size, never from its contents.
std::vector<uint8_t> read_file_bytes(const std::string& path, const char* who = "io");

// True when something (file, directory, link) exists at the path; for --force checks.
bool path_exists(const std::string& path);

}  // namespace sb::io
