// SIGINT, SIGTERM and SIGHUP for every verb (docs/outputs.md "Signals"). main() blocks them in every thread
// and one thread waits for them, so what a signal does is ordinary code, not a handler's: by default it
// abandons the run (io::abandon_run: child process groups killed, temp files removed, the outputs published so
// far rolled back) and exits with 128 + the signal's number (130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP).
// Once a StopOnSignal exists (train), a signal only asks the command to stop: the first is kept as the exit
// code's and is acknowledged on stderr, later ones say that the save goes on. Checked by
// tests/tools/test_cli_signals.cpp.
#pragma once
#include <string>

namespace sb::cli {

// Blocks the three signals in this thread (and so in every thread started later) and starts the thread that
// waits for them. Call once, first thing in main(), with the verb's name for the messages.
void start_signal_thread(const std::string& verb);

// 128 + signo.
int exit_code_for_signal(int signo);

// For a child process between fork and exec: the signal mask and dispositions of a fresh process.
void reset_signals_in_child();

// From its construction until the process ends, a signal sets the stop request instead of ending the process.
// The first one prints "[verb] SIGNAL: " and `stopping`, the second `saving` (once, however many come).
class StopOnSignal {
 public:
  StopOnSignal(std::string stopping, std::string saving);
  ~StopOnSignal();
  StopOnSignal(const StopOnSignal&) = delete;
  StopOnSignal& operator=(const StopOnSignal&) = delete;
  bool requested() const;
  int signal() const;  // the first signal received (0: none)
};

}  // namespace sb::cli
