// Output creation on POSIX (see atomic_file.h): temp files, no-replace publishing, output sets with
// rollback, stale-temp cleanup. Checked by tests/io/test_output_set.cpp (a file created between staging
// and commit survives, a failing member leaves none of its set, non-regular targets are refused, stale
// temps of dead processes are removed and others kept) and tests/io/test_checkpoint.cpp.
#include "io/atomic_file.h"
#include "base/text.h"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <set>

#include "base/check.h"
#include "io/input_file.h"
#include "io/run_journal.h"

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

using text::base_name;

void fsync_dir(const std::string& path) {
  // Persists the directory entries. Some file systems refuse fsync on a directory (EINVAL): the files are
  // complete either way, so that is not an error.
  const int dfd = ::open(parent_dir(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

// The same file (device and inode) or not; false when either is missing.
bool same_file(const std::string& a, const std::string& b) {
  struct stat sa {
  }, sb{};
  return ::lstat(a.c_str(), &sa) == 0 && ::lstat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev &&
         sa.st_ino == sb.st_ino;
}

// Also through symbolic links: an output that is a link to the input would not destroy it, but is
// surely not what was meant.
bool same_file_followed(const std::string& a, const std::string& b) {
  struct stat sa {
  }, sb{};
  return ::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

// rename(2) that never replaces: renameat2(RENAME_NOREPLACE), where the kernel and file system have it.
int rename_noreplace(const char* from, const char* to) {
#if defined(SYS_renameat2)
  return static_cast<int>(::syscall(SYS_renameat2, AT_FDCWD, from, AT_FDCWD, to, 1u /* RENAME_NOREPLACE */));
#else
  errno = ENOSYS;
  return -1;
#endif
}

// Writes all of `data` to a new temp file for `path`; returns its name. On failure nothing is left.
std::string write_temp(const std::string& path, const void* data, size_t size, const char* who) {
  SB_CHECK(!path.empty(), "[{}] cannot write a file with an empty path", who);
  SB_CHECK(path.back() != '/', "[{}] {}: is a directory path, expected a file path", who, path);
  const std::string tmp = temp_name(path);
  int fd = -1;
  {
    // Tracked from before it exists, under the run's lock: a signal's cleanup (io/run_journal.h) either
    // comes first (and this thread never gets the lock back) or finds the name.
    std::lock_guard<std::recursive_mutex> lock(run_mutex());
    track_temp(tmp);
    // O_EXCL: never write into a file someone else created under this name. 0666 & umask, like any new file.
    fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0) {
      const int e = errno;
      untrack_temp(tmp);
      SB_FAIL("[{}] {}: cannot create the temp file {}: {}", who, path, tmp, os_error(e));
    }
  }
  struct Guard {
    const std::string& tmp;
    int& fd;
    bool armed = true;
    ~Guard() {
      if (fd >= 0) ::close(fd);
      if (armed) {
        ::unlink(tmp.c_str());
        untrack_temp(tmp);
      }
    }
  } guard{tmp, fd};
  const char* p = static_cast<const char*>(data);
  size_t left = size;
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0 && errno == EINTR) continue;
    SB_CHECK(n > 0, "[{}] {}: write failed after {} of {} bytes: {}", who, path, size - left, size,
             n < 0 ? os_error(errno) : std::string("no progress"));
    p += n;
    left -= static_cast<size_t>(n);
  }
  // The data must be on disk before the name makes it visible, or a crash could leave an empty file
  // under the final name (ext4 delayed allocation).
  SB_CHECK(::fsync(fd) == 0, "[{}] {}: fsync failed: {}", who, path, os_error(errno));
  const int f = fd;
  fd = -1;
  SB_CHECK(::close(f) == 0, "[{}] {}: close failed: {}", who, path, os_error(errno));
  guard.armed = false;
  return tmp;
}

// What is at `path`, in words, for a target that is not a regular file (empty for a regular file or a
// symbolic link, which may be replaced).
std::string not_replaceable(const struct stat& st) {
  if (S_ISREG(st.st_mode) || S_ISLNK(st.st_mode)) return "";
  return describe_file_type(st.st_mode);
}

bool pid_alive(long pid) { return pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM); }

}  // namespace

std::string temp_name(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  return path + ".tmp." + std::to_string(static_cast<long>(::getpid())) + "." + std::to_string(counter++);
}

bool publish(const std::string& temp, const std::string& path, Replace mode, const char* who) {
  std::lock_guard<std::recursive_mutex> lock(run_mutex());
  check_not_input(path, who);  // with or without --force, by name or through a link
  struct stat st {};
  const bool existed = ::lstat(path.c_str(), &st) == 0;
  if (existed) {
    const std::string what = not_replaceable(st);
    SB_CHECK(what.empty(), "[{}] {} is {}; only a regular file can be replaced", who, path, what);
  }
  if (mode == Replace::never) {
    SB_CHECK(!existed, "[{}] {} exists (it appeared while this command ran); pass --force to overwrite it", who, path);
    // link(2) fails with EEXIST when the name is taken, at whatever moment someone took it.
    if (::link(temp.c_str(), path.c_str()) == 0) {
      ::unlink(temp.c_str());
    } else {
      const int e = errno;
      SB_CHECK(e != EEXIST, "[{}] {} exists (it appeared while this command ran); pass --force to overwrite it", who,
               path);
      // No hard links here (some FUSE and FAT file systems): the kernel's no-replace rename instead.
      const bool no_links = e == EPERM || e == EOPNOTSUPP || e == ENOSYS || e == EMLINK;
      SB_CHECK(no_links, "[{}] {}: cannot create it: {}", who, path, os_error(e));
      if (rename_noreplace(temp.c_str(), path.c_str()) != 0) {
        const int e2 = errno;
        SB_CHECK(e2 != EEXIST, "[{}] {} exists (it appeared while this command ran); pass --force to overwrite it", who,
                 path);
        SB_FAIL("[{}] {}: cannot create it (no hard links, no RENAME_NOREPLACE): {}", who, path, os_error(e2));
      }
    }
  } else {
    SB_CHECK(::rename(temp.c_str(), path.c_str()) == 0, "[{}] {}: cannot rename {} over it: {}", who, path, temp,
             os_error(errno));
  }
  untrack_temp(temp);
  fsync_dir(path);
  return existed;
}

void check_output_path(const std::string& path, Replace mode,
                       const std::vector<std::pair<std::string, std::string>>& inputs, const char* who) {
  SB_CHECK(!path.empty(), "[{}] an output path is empty", who);
  SB_CHECK(path.back() != '/', "[{}] {}: is a directory path, expected a file path", who, path);
  const std::string dir = parent_dir(path);
  struct stat st {};
  SB_CHECK(::stat(dir.c_str(), &st) == 0 && S_ISDIR(st.st_mode),
           "[{}] {}: the directory '{}' does not exist (nothing was written)", who, path, dir);
  if (::lstat(path.c_str(), &st) == 0) {
    for (const auto& [in, role] : inputs)
      SB_CHECK(!same_file(in, path) && !same_file_followed(in, path), "[{}] {} is the {}; choose another output name",
               who, path, role);
    check_not_input(path, who);
    const std::string what = not_replaceable(st);
    SB_CHECK(what.empty(), "[{}] {} is {}; only a regular file can be replaced (nothing was written)", who, path, what);
    SB_CHECK(mode != Replace::never, "[{}] {} exists; pass --force to overwrite it (nothing was written)", who, path);
  }
  // The probe: a name as long as a real temp name, created and removed, proves the directory takes files.
  // Once per directory and name length (generate --count 100000 checks 300000 names in one directory).
  static std::set<std::pair<std::string, size_t>> probed;
  if (!probed.insert({dir, path.size()}).second) return;
  const std::string probe = temp_name(path);
  std::lock_guard<std::recursive_mutex> lock(run_mutex());
  track_temp(probe);
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  const int e = errno;
  if (fd >= 0) {
    ::close(fd);
    ::unlink(probe.c_str());
  }
  untrack_temp(probe);
  SB_CHECK(fd >= 0, "[{}] {}: cannot create files there ({}: {}; nothing was written)", who, path, probe, os_error(e));
}

int remove_stale_temps(const std::string& path, const std::string& header) {
  if (header.empty()) return 0;
  const std::string dir = parent_dir(path), prefix = base_name(path) + ".tmp.";
  DIR* d = ::opendir(dir.c_str());
  if (!d) return 0;
  int removed = 0;
  while (const dirent* e = ::readdir(d)) {
    const std::string name = e->d_name;
    if (name.compare(0, prefix.size(), prefix) != 0) continue;
    // "<pid>.<n>", optionally followed by a nested temp suffix (".tmp.<pid>.<n>" of a save into a temp).
    size_t i = prefix.size(), j = i;
    while (j < name.size() && std::isdigit(static_cast<unsigned char>(name[j]))) ++j;
    if (j == i || j - i > 9 || j >= name.size() || name[j] != '.') continue;
    const long pid = std::stol(name.substr(i, j - i));
    size_t k = j + 1;
    while (k < name.size() && std::isdigit(static_cast<unsigned char>(name[k]))) ++k;
    if (k == j + 1) continue;
    // Nothing more, a nested temp (".tmp.<pid>.<n>" of a save into a temp), or a commit's backup (".old").
    if (k != name.size() && name.compare(k, 5, ".tmp.") != 0 && name.compare(k, std::string::npos, ".old") != 0)
      continue;
    if (pid == static_cast<long>(::getpid()) || pid_alive(pid)) continue;
    const std::string full = dir + "/" + name;
    struct stat st {};
    if (::lstat(full.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
    const int fd = ::open(full.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
    if (fd < 0) continue;
    std::string got(header.size(), '\0');
    const ssize_t n = ::read(fd, got.data(), got.size());
    ::close(fd);
    if (n != static_cast<ssize_t>(header.size()) || got != header) continue;
    if (::unlink(full.c_str()) == 0) ++removed;
  }
  ::closedir(d);
  return removed;
}

OutputSet::~OutputSet() {
  if (committed_) return;
  for (const auto& e : entries_)
    if (!e.published) {
      ::unlink(e.temp.c_str());
      untrack_temp(e.temp);
    }
}

void OutputSet::stage(const std::string& path, const void* data, size_t size) {
  SB_CHECK(!committed_, "[{}] {}: the output set was already committed", who_, path);
  const size_t h = std::min<size_t>(size, 16);
  remove_stale_temps(path, std::string(static_cast<const char*>(data), h));
  entries_.push_back({path, write_temp(path, data, size, who_.c_str()), "", false, false});
}

void OutputSet::adopt(const std::string& path, const std::string& temp) {
  SB_CHECK(!committed_, "[{}] {}: the output set was already committed", who_, path);
  track_temp(temp);
  entries_.push_back({path, temp, "", false, false});
}

void OutputSet::rollback() {
  for (auto it = entries_.rbegin(); it != entries_.rend(); ++it) {
    if (!it->backup.empty()) {
      if (it->published)
        ::rename(it->backup.c_str(), it->path.c_str());  // the old contents come back
      else
        ::unlink(it->backup.c_str());
      untrack_temp(it->backup);
    } else if (it->published && !it->replaced) {
      ::unlink(it->path.c_str());  // a file this set created
    }
    if (!it->published) {
      ::unlink(it->temp.c_str());
      untrack_temp(it->temp);
    }
    it->published = false;
  }
}

void OutputSet::commit() {
  SB_CHECK(!committed_, "[{}] the output set was already committed", who_);
  // Under the run's lock: a signal's cleanup sees the set before or after, and rolls back what it published.
  std::lock_guard<std::recursive_mutex> lock(run_mutex());
  try {
    // No member may land over a file this run reads: checked for all before the first lands.
    for (const auto& e : entries_) check_not_input(e.path, who_.c_str());
    for (auto& e : entries_) {
      // A replaced file keeps a second name until the whole set has landed, so a later failure can put
      // it back. link(2) does not follow a symbolic link: a replaced link is kept as the link itself.
      struct stat st {};
      if (mode_ == Replace::regular && ::lstat(e.path.c_str(), &st) == 0 &&
          (S_ISREG(st.st_mode) || S_ISLNK(st.st_mode))) {
        e.backup = temp_name(e.path) + ".old";
        track_temp(e.backup);
        if (::link(e.path.c_str(), e.backup.c_str()) != 0) {  // no hard links: no undo
          untrack_temp(e.backup);
          e.backup.clear();
        }
      }
      e.replaced = publish(e.temp, e.path, mode_, who_.c_str());
      e.published = true;
    }
  } catch (...) {
    rollback();
    committed_ = true;
    throw;
  }
  // In a run (the CLI) the journal keeps the backups until the run ends: a later failure of the same run undoes
  // this set too (docs/outputs.md: a command that fails leaves nothing of its outputs).
  const bool journaled = run_journaled();
  for (auto& e : entries_) {
    if (journaled) {
      journal_published(e.path, e.replaced, e.backup);
    } else if (!e.backup.empty()) {
      ::unlink(e.backup.c_str());
      untrack_temp(e.backup);
    }
  }
  committed_ = true;
}

void write_file_atomic(const std::string& path, const void* data, size_t size, const char* who, Replace mode) {
  OutputSet set(who, mode);
  set.stage(path, data, size);
  set.commit();
}

void write_file_atomic(const std::string& path, const std::string& data, const char* who, Replace mode) {
  write_file_atomic(path, data.data(), data.size(), who, mode);
}

void write_file_atomic(const std::string& path, const std::vector<uint8_t>& data, const char* who, Replace mode) {
  write_file_atomic(path, data.data(), data.size(), who, mode);
}

OutputStream::OutputStream(std::string path, const char* who, Replace mode)
    : path_(std::move(path)), who_(who), mode_(mode) {}

OutputStream::~OutputStream() {
  if (!committed_) discard();
}

void OutputStream::discard() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!temp_.empty()) {
    ::unlink(temp_.c_str());
    untrack_temp(temp_);
    temp_.clear();
  }
}

void OutputStream::write(const void* data, size_t size) {
  const char* who = who_.c_str();
  SB_CHECK(!committed_, "[{}] {}: the output was already committed", who, path_);
  if (temp_.empty()) {
    SB_CHECK(!path_.empty(), "[{}] cannot write a file with an empty path", who);
    SB_CHECK(path_.back() != '/', "[{}] {}: is a directory path, expected a file path", who, path_);
    remove_stale_temps(path_, std::string(static_cast<const char*>(data), std::min<size_t>(size, 16)));
    const std::string tmp = temp_name(path_);
    // Tracked from before it exists, under the run's lock (as write_temp does).
    std::lock_guard<std::recursive_mutex> lock(run_mutex());
    track_temp(tmp);
    fd_ = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd_ < 0) {
      const int e = errno;
      untrack_temp(tmp);
      SB_FAIL("[{}] {}: cannot create the temp file {}: {}", who, path_, tmp, os_error(e));
    }
    temp_ = tmp;
  }
  const char* p = static_cast<const char*>(data);
  size_t left = size;
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string why = n < 0 ? os_error(errno) : std::string("no progress");
      discard();
      SB_FAIL("[{}] {}: write failed after {} bytes: {}", who, path_, written_, why);
    }
    p += n;
    written_ += static_cast<uint64_t>(n);
    left -= static_cast<size_t>(n);
  }
}

void OutputStream::commit() {
  const char* who = who_.c_str();
  if (temp_.empty()) write("", 0);
  // The data must be on disk before the name makes it visible (see write_temp).
  if (::fsync(fd_) != 0) {
    const std::string why = os_error(errno);
    discard();
    SB_FAIL("[{}] {}: fsync failed: {}", who, path_, why);
  }
  const int f = fd_;
  fd_ = -1;
  if (::close(f) != 0) {
    const std::string why = os_error(errno);
    discard();
    SB_FAIL("[{}] {}: close failed: {}", who, path_, why);
  }
  OutputSet set(who, mode_);
  set.adopt(path_, temp_);
  temp_.clear();  // the set owns it now: removed by the set if publishing fails
  committed_ = true;
  set.commit();
}

std::vector<uint8_t> read_file_bytes(const std::string& path, const char* who, uint64_t max_bytes) {
  const std::string s = read_input_file(path, max_bytes, who, "file");
  return std::vector<uint8_t>(s.begin(), s.end());
}

bool path_exists(const std::string& path) {
  struct stat st {};
  return ::lstat(path.c_str(), &st) == 0;
}

}  // namespace sb::io
