// Log files that are never written through a link (io/log_file.h).
#include "io/log_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "base/check.h"
#include "io/atomic_file.h"
#include "io/input_file.h"
#include "io/run_journal.h"

namespace sb::io {
namespace {

void refuse_shared(const struct stat& st, const std::string& path, const char* who) {
  SB_CHECK(!S_ISLNK(st.st_mode),
           "[{}] {} is a symbolic link; --resume appends to the log and never through a link: remove the link "
           "(or pass --force for a new log) and run again",
           who, path);
  SB_CHECK(S_ISREG(st.st_mode), "[{}] {} is {}; only a regular file can be a log", who, path,
           describe_file_type(st.st_mode));
  SB_CHECK(st.st_nlink <= 1,
           "[{}] {} has {} hard links; --resume does not append to a file that other names share: remove the "
           "other names (or pass --force for a new log) and run again",
           who, path, static_cast<unsigned long long>(st.st_nlink));
}

std::FILE* as_file(int fd, const std::string& path, const char* who) {
  std::FILE* f = ::fdopen(fd, "a");
  if (!f) {
    const int e = errno;
    ::close(fd);
    SB_FAIL("[{}] cannot write the log {}: {}", who, path, std::strerror(e));
  }
  return f;
}

}  // namespace

void check_log_appendable(const std::string& path, const char* who) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return;
  refuse_shared(st, path, who);
}

std::FILE* open_log_file(const std::string& path, LogOpen how, const char* who) {
  if (how == LogOpen::create) {
    // O_EXCL: a log that appeared since the checks is not truncated, and a link at the name is not followed.
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
    SB_CHECK(fd >= 0, "[{}] cannot write the log {}: {}", who, path,
             errno == EEXIST ? "it exists (pass --force to overwrite it)" : std::strerror(errno));
    return as_file(fd, path, who);
  }
  if (how == LogOpen::replace) {
    // A fresh file renamed over the name: a link there is replaced, never written through.
    const std::string tmp = temp_name(path);
    int fd = -1;
    {
      std::lock_guard<std::recursive_mutex> lock(run_mutex());
      track_temp(tmp);
      fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0666);
      if (fd < 0) {
        const int e = errno;
        untrack_temp(tmp);
        SB_FAIL("[{}] cannot write the log {}: cannot create {}: {}", who, path, tmp, std::strerror(e));
      }
    }
    try {
      publish(tmp, path, Replace::regular, who);
    } catch (...) {
      ::close(fd);
      ::unlink(tmp.c_str());
      untrack_temp(tmp);
      throw;
    }
    return as_file(fd, path, who);
  }
  // Append: O_NOFOLLOW refuses a symbolic link even one made after check_log_appendable; O_NONBLOCK keeps a
  // FIFO put there meanwhile from blocking the open (it is refused just after).
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC, 0666);
  if (fd < 0 && errno == ELOOP) {
    struct stat st {};
    st.st_mode = S_IFLNK;
    refuse_shared(st, path, who);
  }
  SB_CHECK(fd >= 0, "[{}] cannot write the log {}: {}", who, path, std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0) st.st_mode = 0;
  try {
    refuse_shared(st, path, who);
  } catch (...) {
    ::close(fd);
    throw;
  }
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  return as_file(fd, path, who);
}

}  // namespace sb::io
