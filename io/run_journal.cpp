// The run's inputs, live temps, journal of published outputs and child process groups (io/run_journal.h).
#include "io/run_journal.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <set>
#include <vector>

#include "base/check.h"

namespace sb::io {
namespace {

struct Input {
  dev_t dev;
  ino_t ino;
  std::string path, role;
};

struct Published {
  std::string path, backup;
  bool replaced;
  dev_t dev;
  ino_t ino;
};

struct State {
  std::recursive_mutex mutex;
  bool running = false, journaled = false;
  std::vector<Input> inputs;
  std::vector<Published> journal;
  std::map<std::string, bool> temps;  // path -> is a directory
  std::set<pid_t> groups;
};

// Never destroyed: the signal thread may use it while the process exits.
State& state() {
  static State* s = new State;
  return *s;
}

bool same(const struct stat& st, dev_t dev, ino_t ino) { return st.st_dev == dev && st.st_ino == ino; }

void note(const struct stat& st, const std::string& path, const std::string& role) {
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  if (!s.running) return;
  for (const Input& in : s.inputs)
    if (in.dev == st.st_dev && in.ino == st.st_ino && in.path == path) return;
  s.inputs.push_back({st.st_dev, st.st_ino, path, role});
}

}  // namespace

void note_input(const std::string& path, const std::string& role) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) note(st, path, role);
}

void note_input_fd(int fd, const std::string& path, const std::string& role) {
  struct stat st {};
  if (::fstat(fd, &st) == 0) note(st, path, role);
}

void forget_input(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return;
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  std::vector<Input> kept;
  for (Input& in : s.inputs)
    if (!same(st, in.dev, in.ino)) kept.push_back(std::move(in));
  s.inputs = std::move(kept);
}

bool is_input(const std::string& path, std::string* role) {
  struct stat own {
  }, target{};
  const bool has_own = ::lstat(path.c_str(), &own) == 0, has_target = ::stat(path.c_str(), &target) == 0;
  if (!has_own && !has_target) return false;
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  for (const Input& in : s.inputs) {
    if (!(has_own && same(own, in.dev, in.ino)) && !(has_target && same(target, in.dev, in.ino))) continue;
    // Still the input under its own name: an input deleted meanwhile may have given its inode to a new file.
    struct stat now {};
    if (::stat(in.path.c_str(), &now) != 0 || !same(now, in.dev, in.ino)) continue;
    if (role) *role = in.role;
    return true;
  }
  return false;
}

void check_not_input(const std::string& path, const char* who) {
  std::string role;
  if (!is_input(path, &role)) return;
  SB_FAIL("[{}] {} is an input of this command{}; choose another output name (nothing was written over it)", who, path,
          role.empty() ? std::string() : " (" + role + ")");
}

std::recursive_mutex& run_mutex() { return state().mutex; }

void begin_run() {
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  s.running = true;
  s.journaled = true;
}

bool run_journaled() {
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  return s.journaled;
}

void stop_journal() {
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  for (const Published& p : s.journal)
    if (!p.backup.empty()) {
      ::unlink(p.backup.c_str());
      s.temps.erase(p.backup);
    }
  s.journal.clear();
  s.journaled = false;
}

void journal_published(const std::string& path, bool replaced, const std::string& backup) {
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return;
  s.journal.push_back({path, backup, replaced, st.st_dev, st.st_ino});
  if (!backup.empty()) s.temps.erase(backup);  // the journal's now: restored or removed at the end
}

Abandoned end_run(bool success) {
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  Abandoned a;
  if (success)
    stop_journal();
  else
    a = abandon_run();
  s.inputs.clear();
  s.running = false;
  s.journaled = false;
  return a;
}

Abandoned abandon_run() {
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  Abandoned a;
  for (pid_t g : s.groups)
    if (::kill(-g, SIGKILL) == 0) ++a.process_groups;
  s.groups.clear();
  for (const auto& [path, dir] : s.temps) {
    std::error_code ec;
    if (dir ? std::filesystem::remove_all(path, ec) > 0 : ::unlink(path.c_str()) == 0) ++a.temps;
  }
  s.temps.clear();
  for (auto it = s.journal.rbegin(); it != s.journal.rend(); ++it) {
    struct stat st {};
    const bool ours = ::lstat(it->path.c_str(), &st) == 0 && same(st, it->dev, it->ino);
    if (!ours || (it->replaced && it->backup.empty())) continue;  // someone else's since, or no way back
    if (it->replaced ? ::rename(it->backup.c_str(), it->path.c_str()) == 0 : ::unlink(it->path.c_str()) == 0)
      ++a.outputs;
  }
  s.journal.clear();
  return a;
}

void track_temp(const std::string& path) {
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  s.temps[path] = false;
}

void track_temp_dir(const std::string& path) {
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  s.temps[path] = true;
}

void untrack_temp(const std::string& path) {
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  s.temps.erase(path);
}

void track_process_group(pid_t pgid) {
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  s.groups.insert(pgid);
}

void untrack_process_group(pid_t pgid) {
  State& s = state();
  std::lock_guard<std::recursive_mutex> lock(s.mutex);
  s.groups.erase(pgid);
}

}  // namespace sb::io
