// Opening the files skelblend reads (BVH clips, model files, JSON maps): one helper, so that every
// reader refuses the same things with the same words, at once and without blocking: a FIFO, directory,
// device or socket ("[who] PATH: is a FIFO, not a regular file"), and a file larger than its format can
// sensibly hold (the bound is the caller's). Also the text-encoding check of the text formats: UTF-16 and
// UTF-32 files are named as such instead of failing on their first NUL byte. Checked by
// tests/io/test_input_file.cpp.
#pragma once
#include <sys/types.h>

#include <cstdint>
#include <string>
#include <string_view>

namespace sb::io {

// The bounds of what each reader reads (docs/outputs.md "Inputs"): far above any real file of the kind,
// far below what would exhaust memory. A BVH of 1 GiB is ~10 million frames of a 60-joint rig; the paper
// preset's model files are tens of MB; a JSON weight map of the longest map (idmap.h max_frames) with a
// few motions is well under 100 MB.
constexpr uint64_t kMaxBvhBytes = uint64_t{1} << 30;
constexpr uint64_t kMaxModelFileBytes = uint64_t{4} << 30;
constexpr uint64_t kMaxJsonMapBytes = uint64_t{256} << 20;

// "a FIFO", "a directory", "a character device", ... for st_mode.
std::string describe_file_type(mode_t mode);

// A regular file opened with read_input_file's checks (type, size bound), read in pieces: the BVH reader
// streams its frames through one of these instead of holding the file's text.
class InputFile {
 public:
  InputFile(const std::string& path, uint64_t max_bytes, const char* who, const char* what);
  ~InputFile();
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;
  uint64_t size() const { return size_; }  // at opening
  // Appends up to `n` bytes to `out`; returns how many (0 at the end). Throws once more than max_bytes
  // have been read (a file that grows while it is read).
  size_t read_some(std::string& out, size_t n);

 private:
  std::string path_;
  const char *who_, *what_;
  uint64_t max_, size_ = 0, got_ = 0;
  int fd_ = -1;
};

// Reads the whole regular file at `path`, at most `max_bytes` of it (a larger file is an error naming its
// size, the bound and `what`, e.g. "a BVH file"). Errors: "[who] PATH: cannot open: REASON", "[who]
// PATH: is a directory, not a regular file", "[who] PATH: is 3 GiB, more than a BVH file may have (1 GiB)".
// A FIFO is refused before it is opened, so the call never waits for a writer.
std::string read_input_file(const std::string& path, uint64_t max_bytes, const char* who, const char* what);

// How a text file starts.
enum class TextStart { plain, utf8_bom };
// Throws for UTF-16 and UTF-32 text (by byte-order mark, or by the NUL bytes of ASCII text in UTF-16/32
// without one): "[who] PATH: is UTF-16 (little-endian) text; save it as UTF-8 or ASCII". Reports a UTF-8
// byte-order mark (which the caller skips, and may warn about).
TextStart check_text_encoding(std::string_view text, const std::string& path, const char* who);

}  // namespace sb::io
