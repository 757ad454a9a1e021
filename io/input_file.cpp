// Opening input files (io/input_file.h). stat() first so that a FIFO or device is refused without being
// opened (opening a FIFO blocks until a writer comes; opening some devices has effects), then open with
// O_NONBLOCK and fstat again, so a file swapped in between is caught too.
#include "io/input_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "io/run_journal.h"
#include "kernels/check.h"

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

std::string read_input_file(const std::string& path, uint64_t max_bytes, const char* who, const char* what) {
  struct stat st {};
  SB_CHECK(::stat(path.c_str(), &st) == 0, "[{}] {}: cannot open: {}", who, path, std::strerror(errno));
  check_regular(st, path, who);
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  SB_CHECK(fd >= 0, "[{}] {}: cannot open: {}", who, path, std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  SB_CHECK(::fstat(fd, &st) == 0, "[{}] {}: cannot stat: {}", who, path, std::strerror(errno));
  check_regular(st, path, who);
  // What this run reads is never written over by it (io/run_journal.h): the very file opened.
  note_input_fd(fd, path, std::string(what) == "file" ? std::string() : std::string(what));
  const uint64_t size = static_cast<uint64_t>(st.st_size);
  SB_CHECK(size <= max_bytes, "[{}] {}: is {}, more than {} may have ({})", who, path, size_text(size), what,
           size_text(max_bytes));
  // Sized from the file's real size, never from its contents; a file that grows meanwhile is cut at the
  // bound (read one byte more to notice it).
  std::string out(static_cast<size_t>(size), '\0');
  size_t got = 0;
  while (true) {
    if (got == out.size()) {
      if (out.size() > max_bytes) break;
      out.resize(std::min<uint64_t>(max_bytes + 1, out.size() + (out.size() >> 1) + 4096));
    }
    const ssize_t n = ::read(fd, out.data() + got, out.size() - got);
    if (n < 0 && errno == EINTR) continue;
    SB_CHECK(n >= 0, "[{}] {}: read failed after {} bytes: {}", who, path, got, std::strerror(errno));
    if (n == 0) break;  // the end (or the file shrank while we read: the parser sees what is there)
    got += static_cast<size_t>(n);
  }
  SB_CHECK(got <= max_bytes, "[{}] {}: grew past {} while being read ({})", who, path, what, size_text(max_bytes));
  out.resize(got);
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
