// io/log_file: a log is never written through a link (docs/outputs.md, train's MODEL.log.jsonl): a new one is
// created exclusively, --force replaces a symbolic or hard link (its target untouched), --resume refuses a
// symbolic link or a file with other names and appends to a plain file.
#include <sys/stat.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <string>

#include "io/log_file.h"
#include "support/cli.h"
#include "support/files.h"

using namespace sb;
using sb::test::error_of;
using sb::test::put_file;
using sb::test::slurp;

namespace {

void write_and_close(std::FILE* f, const char* text) {
  REQUIRE(f);
  std::fputs(text, f);
  std::fclose(f);
}

bool is_symlink(const std::string& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0 && S_ISLNK(st.st_mode);
}

}  // namespace

TEST_CASE("log file: never written through a symbolic or hard link", "[io][outputs]") {
  const std::string d = sb::test::temp_dir(), victim = d + "/victim.skb", log = d + "/L.skb.log.jsonl";
  put_file(victim, "precious");
  for (const bool hard : {false, true}) {
    INFO((hard ? "hard link" : "symbolic link"));
    std::remove(log.c_str());
    REQUIRE((hard ? ::link(victim.c_str(), log.c_str()) : ::symlink(victim.c_str(), log.c_str())) == 0);
    // Created: the name is taken (a link is not followed).
    CHECK_THAT(error_of([&] { io::open_log_file(log, io::LogOpen::create, "train"); }),
               Catch::Contains("it exists (pass --force to overwrite it)"));
    // Appended (--resume): refused, before any work and at the open.
    const std::string why = hard ? "has 2 hard links; --resume does not append to a file that other names share"
                                 : "is a symbolic link; --resume appends to the log and never through a link";
    CHECK_THAT(error_of([&] { io::check_log_appendable(log, "train"); }),
               Catch::StartsWith("[train] " + log + " " + why));
    CHECK_THAT(error_of([&] { io::open_log_file(log, io::LogOpen::append, "train"); }),
               Catch::StartsWith("[train] " + log + " " + why));
    CHECK(slurp(victim) == "precious");
    // Replaced (--force): the link goes, its target stays.
    write_and_close(io::open_log_file(log, io::LogOpen::replace, "train"), "{\"group\": 1}\n");
    CHECK(slurp(victim) == "precious");
    CHECK_FALSE(is_symlink(log));
    CHECK(slurp(log) == "{\"group\": 1}\n");
  }
  // A plain log is appended to, and a missing one created.
  write_and_close(io::open_log_file(log, io::LogOpen::append, "train"), "{\"group\": 2}\n");
  CHECK(slurp(log) == "{\"group\": 1}\n{\"group\": 2}\n");
  write_and_close(io::open_log_file(d + "/new.log.jsonl", io::LogOpen::append, "train"), "x\n");
  CHECK(slurp(d + "/new.log.jsonl") == "x\n");
}
