// A log file that grows beside an output (train's MODEL.log.jsonl), opened so that nothing is ever written
// through a link (docs/outputs.md): a new log is created exclusively (O_EXCL, which also fails on a link); a
// log that --force replaces is a new file renamed over the name (a symbolic or hard link there is replaced,
// what it points to untouched); a log that --resume appends to must be a regular file under no other name: a
// symbolic link is refused (O_NOFOLLOW, also against one that appears after the check), and so is a file with
// other hard links. Checked by tests/io/test_log_file.cpp and tests/tools/test_cli_signals.cpp.
#pragma once
#include <cstdio>
#include <string>

namespace sb::io {

enum class LogOpen {
  create,   // the name must be free (no --force): "[who] PATH exists (pass --force to overwrite it)"
  replace,  // --force: a new empty log takes the name's place
  append,   // --resume: appended to (created if absent)
};

// Opens the log for writing; errors name the file and the reason, tagged with `who`.
std::FILE* open_log_file(const std::string& path, LogOpen how, const char* who);

// Before any work, for --resume: throws unless the log is absent or a regular file with one name.
void check_log_appendable(const std::string& path, const char* who);

}  // namespace sb::io
