// What one run of a command reads, is writing and has started, so that (docs/outputs.md):
// - no output is written over a file the run reads: every input is noted by device and inode (io/input_file.h
//   notes each file it reads; the verbs note their named inputs up front, so the refusal comes before any
//   work), and publishing refuses a target that is one, by its own name or through a link, with or without
//   --force;
// - a run that fails or is stopped by a signal leaves nothing behind: its live temp files are tracked (and
//   removed), the outputs it published are journaled (a new file is removed, a replaced one gets its old
//   contents back from its hard-linked backup) and its child process groups (headless Chromium) are killed.
// One process-wide state behind one lock. Creating a temp file, publishing and journaling happen under it,
// so abandon_run() (the CLI's signal thread calls it) sees a publish before or after, never half of one.
// Outside a run (begin_run() not called: the embedding API, most tests) inputs are not noted and nothing is
// journaled; temps and process groups are tracked always. Checked by tests/io/test_run_journal.cpp and, end to
// end, tests/tools/test_cli_signals.cpp.
#pragma once
#include <sys/types.h>

#include <mutex>
#include <string>

namespace sb::io {

// ---- inputs ----------------------------------------------------------------------------------------------------
// Notes the file at `path` (through links; nothing when there is none) as read by this run, as `role` ("the
// model file", "a JSON map"; may be empty). No effect outside a run.
void note_input(const std::string& path, const std::string& role);
// The same for the file open as `fd` (the very file that was read) under the name `path`.
void note_input_fd(int fd, const std::string& path, const std::string& role);
// The file at `path` is no input any more (train --resume replaces the model it resumed).
void forget_input(const std::string& path);
// Whether the file at `path` (the name itself, or what a link there points to) is a noted input that is still
// at its own name (same device and inode); its role in `role`.
bool is_input(const std::string& path, std::string* role = nullptr);
// Throws "[who] PATH is an input of this command (ROLE); choose another output name" when is_input(path).
void check_not_input(const std::string& path, const char* who);

// ---- the run ---------------------------------------------------------------------------------------------------
// The lock of this state (recursive: publishing takes it, and what it calls takes it again).
std::recursive_mutex& run_mutex();
// From here on inputs are noted and io::OutputSet journals what it publishes (the CLI, around every verb).
void begin_run();
bool run_journaled();
// What is published so far stays (its backups go) and nothing more is journaled: train, whose checkpoints are
// kept whatever happens later.
void stop_journal();
// io::OutputSet after a publish: `path` (its device and inode now), whether it replaced a file, and the
// hard-linked backup of that file ("" when it was new, or where the file system has no hard links: such a
// replace cannot be undone and is left in place). The journal owns the backup from here on.
void journal_published(const std::string& path, bool replaced, const std::string& backup);
// The end of the run: on success the backups go and the outputs stay; otherwise abandon_run(). Either way the
// inputs are forgotten and the run is over. Returns abandon_run's counts (zero on success).
struct Abandoned {
  int temps = 0, outputs = 0, process_groups = 0;
};
Abandoned end_run(bool success);
// Everything this run leaves, undone: kills the tracked process groups, removes the live temp files (and temp
// directories), rolls the journal back (newest first; a file that is no longer the one published is left alone).
Abandoned abandon_run();

// ---- what is live now ------------------------------------------------------------------------------------------
void track_temp(const std::string& path);      // a temp file (unlinked by abandon_run)
void track_temp_dir(const std::string& path);  // a temp directory (removed with its contents)
void untrack_temp(const std::string& path);
void track_process_group(pid_t pgid);
void untrack_process_group(pid_t pgid);

}  // namespace sb::io
