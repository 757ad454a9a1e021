// skelblend CLI entry point: dispatches to the verbs registered by tools/cmd_*.cpp and maps errors to
// exit codes (1 error, 2 usage), printing one line on stderr first.
#include <cstdio>
#include <exception>

#include "tools/cli.h"

using namespace sb::cli;

static void print_help() {
  std::printf(
      "skelblend %s - train a skeleton-aware GAN pyramid on a few BVH clips and blend them\n\n"
      "usage: skelblend VERB [options]   (skelblend VERB --help for a verb's options)\n\nverbs:\n",
      SKELBLEND_VERSION);
  for (const auto& [name, v] : verbs()) std::printf("  %-12s %s\n", name.c_str(), v.summary.c_str());
  std::printf("\n  --version    print the version\n  --help       this text\n");
}

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    print_help();
    return args.empty() ? kExitUsage : kExitOk;
  }
  if (args[0] == "--version") {
    std::printf("skelblend %s\n", SKELBLEND_VERSION);
    return kExitOk;
  }
  auto it = verbs().find(args[0]);
  if (it == verbs().end()) {
    std::fprintf(stderr, "skelblend: unknown verb '%s' (see skelblend --help)\n", args[0].c_str());
    return kExitUsage;
  }
  std::vector<std::string> rest(args.begin() + 1, args.end());
  try {
    return it->second.run(rest);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s\n%s", e.message().c_str(), it->second.help.c_str());
    return kExitUsage;
  } catch (const sb::Error& e) {
    std::fprintf(stderr, "%s\n", e.message().c_str());
    return kExitError;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "[%s] %s\n", args[0].c_str(), e.what());
    return kExitError;
  }
}
