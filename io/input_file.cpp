// Opening input files (io/input_file.h). stat() first so that a FIFO or device is refused without being
// opened (opening a FIFO blocks until a writer comes; opening some devices has effects), then open with
// O_NONBLOCK and fstat again, so a file swapped in between is caught too.
#include "io/input_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "base/check.h"
#include "io/run_journal.h"

namespace sb::io {
namespace {

std::string size_text(uint64_t b) {
  if (b >= (uint64_t{1} << 30) && b % (uint64_t{1} << 30) == 0) return fmt::format("{} GiB", b >> 30);
  if (b >= (uint64_t{1} << 20) && b % (uint64_t{1} << 20) == 0) return fmt::format("{} MiB", b >> 20);
  if (b >= (uint64_t{1} << 20)) return fmt::format("{:.1f} MiB ({} bytes)", static_cast<double>(b) / (1 << 20), b);
  return fmt::format("{} bytes", b);
}

void check_regular(const struct stat& st, const std::string& path, const char* who) {
  SB_CHECK(S_ISREG(st.st_mode), "[{}] {}: is {}, not a regular file", who, path, describe_file_type(st.st_mode));
}

}  // namespace

std::string describe_file_type(mode_t mode) {
  if (S_ISREG(mode)) return "a regular file";
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISLNK(mode)) return "a symbolic link";
  return "not a regular file";
}

InputFile::InputFile(const std::string& path, uint64_t max_bytes, const char* who, const char* what)
    : path_(path), who_(who), what_(what), max_(max_bytes) {
  struct stat st {};
  SB_CHECK(::stat(path.c_str(), &st) == 0, "[{}] {}: cannot open: {}", who, path, std::strerror(errno));
  check_regular(st, path, who);
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  SB_CHECK(fd_ >= 0, "[{}] {}: cannot open: {}", who, path, std::strerror(errno));
  try {
    SB_CHECK(::fstat(fd_, &st) == 0, "[{}] {}: cannot stat: {}", who, path, std::strerror(errno));
    check_regular(st, path, who);
    // What this run reads is never written over by it (io/run_journal.h): the very file opened.
    note_input_fd(fd_, path, std::string(what) == "file" ? std::string() : std::string(what));
    size_ = static_cast<uint64_t>(st.st_size);
    SB_CHECK(size_ <= max_bytes, "[{}] {}: is {}, more than {} may have ({})", who, path, size_text(size_), what,
             size_text(max_bytes));
  } catch (...) {
    ::close(fd_);
    throw;
  }
}

InputFile::~InputFile() { ::close(fd_); }

size_t InputFile::read_some(std::string& out, size_t n) {
  const size_t old = out.size();
  out.resize(old + n);
  ssize_t r;
  do r = ::read(fd_, out.data() + old, n);
  while (r < 0 && errno == EINTR);
  const int err = errno;
  out.resize(old + static_cast<size_t>(std::max<ssize_t>(r, 0)));
  SB_CHECK(r >= 0, "[{}] {}: read failed after {} bytes: {}", who_, path_, got_, std::strerror(err));
  got_ += static_cast<uint64_t>(r);
  SB_CHECK(got_ <= max_, "[{}] {}: grew past {} while being read ({})", who_, path_, what_, size_text(max_));
  return static_cast<size_t>(r);
}

std::string read_input_file(const std::string& path, uint64_t max_bytes, const char* who, const char* what) {
  InputFile f(path, max_bytes, who, what);
  // Sized from the file's real size, never from its contents; a file that grows meanwhile is read on to
  // the bound (and refused past it). One byte more than the size is asked for to see the end.
  std::string out;
  out.reserve(static_cast<size_t>(f.size()) + 1);
  while (f.read_some(out, out.capacity() > out.size() ? out.capacity() - out.size() : size_t{1} << 16) > 0) {}
  return out;
}

TextStart check_text_encoding(std::string_view t, const std::string& path, const char* who) {
  auto starts = [&](std::string_view p) { return t.substr(0, p.size()) == p; };
  auto fail = [&](const char* kind) { SB_FAIL("[{}] {}: is {} text; save it as UTF-8 or ASCII", who, path, kind); };
  using namespace std::string_view_literals;
  if (starts("\xFF\xFE\0\0"sv)) fail("UTF-32 (little-endian)");
  if (starts("\0\0\xFE\xFF"sv)) fail("UTF-32 (big-endian)");
  if (starts("\xFF\xFE"sv)) fail("UTF-16 (little-endian)");
  if (starts("\xFE\xFF"sv)) fail("UTF-16 (big-endian)");
  if (starts("\xEF\xBB\xBF"sv)) return TextStart::utf8_bom;
  // Without a mark: ASCII in UTF-16/32 has a NUL beside every character.
  if (t.size() >= 4) {
    if (t[0] != 0 && t[1] == 0 && t[2] != 0 && t[3] == 0) fail("UTF-16 (little-endian, no byte-order mark)");
    if (t[0] == 0 && t[1] != 0 && t[2] == 0 && t[3] != 0) fail("UTF-16 (big-endian, no byte-order mark)");
    if (t[0] != 0 && t[1] == 0 && t[2] == 0 && t[3] == 0) fail("UTF-32 (little-endian, no byte-order mark)");
    if (t[0] == 0 && t[1] == 0 && t[2] == 0 && t[3] != 0) fail("UTF-32 (big-endian, no byte-order mark)");
  }
  return TextStart::plain;
}

}  // namespace sb::io
