// skelblend CLI entry point: dispatches to the verbs registered by tools/cmd_*.cpp and maps errors to
// exit codes (1 error, 2 usage), printing one line on stderr first. Standard output that could not be
// written (a full disk, a closed descriptor, a broken pipe) is an error too: a report that silently went
// nowhere must not exit 0. Checked by tests/tools/test_cli_outputs.cpp.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>

#include "io/run_journal.h"
#include "tools/cli.h"
#include "tools/signals.h"

using namespace sb::cli;

static void print_help() {
  std::printf(
      "skelblend %s - train a skeleton-aware GAN pyramid on a few BVH clips and blend them\n\n"
      "usage: skelblend VERB [options]   (skelblend VERB --help for a verb's options)\n\nverbs:\n",
      SKELBLEND_VERSION);
  for (const auto& [name, v] : verbs()) std::printf("  %-12s %s\n", name.c_str(), v.summary.c_str());
  std::printf("\n  --version    print the version\n  --help       this text\n");
}

// Flushes stdout and turns a failed write into exit 1 with a message (unless the verb already failed).
static int finish(int rc, const std::string& verb) {
  errno = 0;
  const bool bad = std::fflush(stdout) != 0 || std::ferror(stdout) != 0;
  if (bad && rc == kExitOk) {
    const int e = errno;
    std::fprintf(stderr, "[%s] cannot write to standard output: %s\n", verb.c_str(),
                 e ? std::strerror(e) : "write error");
    return kExitError;
  }
  return rc;
}

int main(int argc, char** argv) {
  // A closed stdout would make the next file this process opens descriptor 1, and every report line would
  // land in that file (a model, a BVH). Refuse at once instead.
  if (::fcntl(STDOUT_FILENO, F_GETFD) < 0 && errno == EBADF) {
    std::fprintf(stderr, "skelblend: standard output is closed (use >/dev/null to discard it)\n");
    return kExitError;
  }
  // A closed pipe (skelblend inspect x | head -0) is a write error to report, not a silent death.
  std::signal(SIGPIPE, SIG_IGN);
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    print_help();
    return finish(args.empty() ? kExitUsage : kExitOk, "skelblend");
  }
  if (args[0] == "--version") {
    std::printf("skelblend %s\n", SKELBLEND_VERSION);
    return finish(kExitOk, "skelblend");
  }
  auto it = verbs().find(args[0]);
  if (it == verbs().end()) {
    std::fprintf(stderr, "skelblend: unknown verb '%s' (see skelblend --help)\n", args[0].c_str());
    return kExitUsage;
  }
  std::vector<std::string> rest(args.begin() + 1, args.end());
  // Before any other thread exists: SIGINT/SIGTERM/SIGHUP go to one thread of ours (tools/signals.h). From
  // here on the run notes its inputs and journals its outputs (io/run_journal.h): a verb that fails, or whose
  // report cannot be written to stdout, leaves none of its outputs behind.
  start_signal_thread(args[0]);
  sb::io::begin_run();
  int rc = kExitError;
  try {
    rc = finish(it->second.run(rest), args[0]);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s\n%s", e.message().c_str(), it->second.help.c_str());
    rc = kExitUsage;
  } catch (const sb::Error& e) {
    std::fprintf(stderr, "%s\n", e.message().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "[%s] %s\n", args[0].c_str(), e.what());
  }
  const sb::io::Abandoned a = sb::io::end_run(rc == kExitOk);
  if (a.outputs > 0)
    std::fprintf(stderr, "[%s] removed the %d output file(s) this run had written (it failed)\n", args[0].c_str(),
                 a.outputs);
  return rc;
}
