// Atomic whole-file writes and whole-file reads on POSIX (see atomic_file.h). Checked by
// tests/io/test_checkpoint.cpp: no temp file survives success or failure, and an existing file is replaced
// by rename (a descriptor held on the old file still reads the old bytes).
#include "io/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

#include "kernels/check.h"

namespace sb::io {
namespace {

std::string os_error(int err) { return std::strerror(err); }

// The directory holding `path`, for the temp file's placement and the directory fsync.
std::string parent_dir(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

// Removes the temp file unless released: every early exit (throw) cleans up after itself.
struct TempGuard {
  std::string path;
  int fd = -1;
  bool armed = true;
  ~TempGuard() {
    if (fd >= 0) ::close(fd);
    if (armed) ::unlink(path.c_str());
  }
};

}  // namespace

void write_file_atomic(const std::string& path, const void* data, size_t size, const char* who) {
  SB_CHECK(!path.empty(), "[{}] cannot write a file with an empty path", who);
  SB_CHECK(path.back() != '/', "[{}] {}: is a directory path, expected a file path", who, path);
  // pid + a per-process counter: two writers (processes or threads) never share a temp name.
  static std::atomic<unsigned> counter{0};
  TempGuard tmp;
  tmp.path = path + ".tmp." + std::to_string(static_cast<long>(::getpid())) + "." + std::to_string(counter++);
  tmp.armed = false;  // nothing to remove until open succeeds
  // O_EXCL: never write into a file someone else created under this name. 0666 & umask, like any new file.
  tmp.fd = ::open(tmp.path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  SB_CHECK(tmp.fd >= 0, "[{}] {}: cannot create the temp file {}: {}", who, path, tmp.path, os_error(errno));
  tmp.armed = true;

  const char* p = static_cast<const char*>(data);
  size_t left = size;
  while (left > 0) {
    const ssize_t n = ::write(tmp.fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    SB_CHECK(n > 0, "[{}] {}: write failed after {} of {} bytes: {}", who, path, size - left, size,
             n < 0 ? os_error(errno) : std::string("no progress"));
    p += n;
    left -= static_cast<size_t>(n);
  }
  // The data must be on disk before the rename makes it visible, or a crash could leave an empty file
  // under the final name (ext4 delayed allocation).
  SB_CHECK(::fsync(tmp.fd) == 0, "[{}] {}: fsync failed: {}", who, path, os_error(errno));
  const int fd = tmp.fd;
  tmp.fd = -1;
  SB_CHECK(::close(fd) == 0, "[{}] {}: close failed: {}", who, path, os_error(errno));
  SB_CHECK(::rename(tmp.path.c_str(), path.c_str()) == 0, "[{}] {}: cannot rename {} over it: {}", who, path,
           tmp.path, os_error(errno));
  tmp.armed = false;
  // Persist the directory entry too. Some file systems refuse fsync on a directory (EINVAL): the file is
  // complete either way, so that is not an error.
  const int dfd = ::open(parent_dir(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

void write_file_atomic(const std::string& path, const std::string& data, const char* who) {
  write_file_atomic(path, data.data(), data.size(), who);
}

void write_file_atomic(const std::string& path, const std::vector<uint8_t>& data, const char* who) {
  write_file_atomic(path, data.data(), data.size(), who);
}

std::vector<uint8_t> read_file_bytes(const std::string& path, const char* who) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  SB_CHECK(fd >= 0, "[{}] {}: cannot open: {}", who, path, os_error(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  SB_CHECK(::fstat(fd, &st) == 0, "[{}] {}: cannot stat: {}", who, path, os_error(errno));
  SB_CHECK(S_ISREG(st.st_mode), "[{}] {}: not a regular file", who, path);
  std::vector<uint8_t> out(static_cast<size_t>(st.st_size));
  size_t got = 0;
  while (got < out.size()) {
    const ssize_t n = ::read(fd, out.data() + got, out.size() - got);
    if (n < 0 && errno == EINTR) continue;
    SB_CHECK(n >= 0, "[{}] {}: read failed after {} bytes: {}", who, path, got, os_error(errno));
    if (n == 0) break;  // the file shrank while we read: keep what is there, the parser will see it
    got += static_cast<size_t>(n);
  }
  out.resize(got);
  return out;
}

bool path_exists(const std::string& path) {
  struct stat st {};
  return ::lstat(path.c_str(), &st) == 0;
}

}  // namespace sb::io
