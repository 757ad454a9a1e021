// The signal thread of the CLI (tools/signals.h).
#include "tools/signals.h"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <mutex>
#include <thread>

#include "io/run_journal.h"

namespace sb::cli {
namespace {

std::atomic<bool> g_stop_mode{false};
std::atomic<int> g_stop_signal{0};
std::atomic<bool> g_said{false};
std::string* g_verb = new std::string("skelblend");  // never destroyed: read while the process exits
std::string* g_stopping = new std::string();         // the stop mode's message for the first signal
std::string* g_saving = new std::string();           // the stop mode's message for a second signal
std::mutex* g_saving_mutex = new std::mutex();

sigset_t handled() {
  sigset_t s;
  sigemptyset(&s);
  sigaddset(&s, SIGINT);
  sigaddset(&s, SIGTERM);
  sigaddset(&s, SIGHUP);
  return s;
}

void say(const std::string& text) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(STDERR_FILENO, text.data() + done, text.size() - done);
    if (n <= 0) return;
    done += static_cast<size_t>(n);
  }
}

const char* signal_name(int sig) {
  switch (sig) {
    case SIGINT:
      return "Ctrl-C (SIGINT)";
    case SIGTERM:
      return "SIGTERM";
    case SIGHUP:
      return "SIGHUP";
  }
  return "a signal";
}

void wait_for_signals() {
  const sigset_t set = handled();
  for (;;) {
    int sig = 0;
    if (::sigwait(&set, &sig) != 0) continue;
    if (g_stop_mode.load()) {
      int none = 0;
      std::lock_guard<std::mutex> lock(*g_saving_mutex);
      if (g_stop_signal.compare_exchange_strong(none, sig))
        say("\n[" + *g_verb + "] " + signal_name(sig) + ": " + *g_stopping + "\n");
      else if (!g_said.exchange(true))
        say(*g_saving);
      continue;
    }
    // Under the run's lock, kept until the process ends: no temp file is created and nothing is published after
    // the cleanup, whatever the other threads were doing.
    io::run_mutex().lock();
    const io::Abandoned a = io::abandon_run();
    std::string msg = "\n[" + *g_verb + "] stopped by " + signal_name(sig);
    if (a.outputs > 0) msg += "; removed the " + std::to_string(a.outputs) + " output file(s) it had written";
    msg += "; nothing of this run is kept\n";
    say(msg);
    ::_exit(exit_code_for_signal(sig));
  }
}

}  // namespace

int exit_code_for_signal(int signo) { return 128 + signo; }

void start_signal_thread(const std::string& verb) {
  *g_verb = verb;
  const sigset_t set = handled();
  ::pthread_sigmask(SIG_BLOCK, &set, nullptr);
  std::thread(wait_for_signals).detach();
}

void reset_signals_in_child() {
  sigset_t none;
  sigemptyset(&none);
  ::sigprocmask(SIG_SETMASK, &none, nullptr);
  for (int s : {SIGINT, SIGTERM, SIGHUP, SIGPIPE}) ::signal(s, SIG_DFL);
}

StopOnSignal::StopOnSignal(std::string stopping, std::string saving) {
  {
    std::lock_guard<std::mutex> lock(*g_saving_mutex);
    *g_stopping = std::move(stopping);
    *g_saving = std::move(saving);
  }
  g_stop_signal = 0;
  g_said = false;
  g_stop_mode = true;
}

// The stop mode stays until the process ends: a signal after the command's last save, while it exits, must
// not turn a saved run into an abandoned one.
StopOnSignal::~StopOnSignal() = default;

bool StopOnSignal::requested() const { return g_stop_signal.load() != 0; }

int StopOnSignal::signal() const { return g_stop_signal.load(); }

}  // namespace sb::cli
