// io/run_journal's guarantees in-process (docs/outputs.md "Never over an input", "A failed run leaves
// nothing"): within a run, a file that was read is never written over, by its name, through a symbolic link or
// through a hard link, with or without --force; the outputs a run published are undone when it fails (a new
// file removed, a replaced one back) and kept when it succeeds, with no backup or temp file left either way.
#include <sys/stat.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "io/atomic_file.h"
#include "io/input_file.h"
#include "io/run_journal.h"
#include "support/cli.h"
#include "support/files.h"

using namespace sb;
using sb::test::error_of;
using sb::test::listing;
using sb::test::put_file;
using sb::test::slurp;

namespace {

// A run for the length of a scope, ended as a failure unless told otherwise (so no test leaves one open).
struct Run {
  bool ok = false;
  Run() { io::begin_run(); }
  ~Run() { io::end_run(ok); }
};

}  // namespace

TEST_CASE("run journal: no file the run read is written over, by name or through a link", "[io][outputs]") {
  const std::string d = sb::test::temp_dir(), map = d + "/s3.json";
  put_file(map, "{\"segments\": []}");
  Run run;
  (void)io::read_input_file(map, 1000, "idmap", "a JSON map");
  REQUIRE(::symlink(map.c_str(), (d + "/link.json").c_str()) == 0);
  REQUIRE(::link(map.c_str(), (d + "/hard.json").c_str()) == 0);
  for (const std::string& target : {map, d + "/link.json", d + "/hard.json"}) {
    for (const io::Replace mode : {io::Replace::regular, io::Replace::never}) {
      const std::string err = error_of([&] { io::write_file_atomic(target, std::string("{}"), "blend", mode); });
      INFO(target);
      CHECK(err == "[blend] " + target +
                       " is an input of this command (a JSON map); choose another output name (nothing was written "
                       "over it)");
      CHECK(slurp(map) == "{\"segments\": []}");
    }
    CHECK_THAT(error_of([&] { io::check_output_path(target, io::Replace::regular, {}, "blend"); }),
               Catch::Contains("is an input of this command (a JSON map)"));
  }
  // An output set checks every member before the first lands: nothing of it is written.
  {
    io::OutputSet set("blend", io::Replace::regular);
    set.stage(d + "/s3.bvh", std::string("HIERARCHY"));
    set.stage(d + "/hard.json", std::string("{}"));
    CHECK_THAT(error_of([&] { set.commit(); }), Catch::Contains("hard.json is an input of this command"));
  }
  CHECK(listing(d) == std::vector<std::string>{"hard.json", "link.json", "s3.json"});
  // Declared up front (before it is read) works the same; an input that was deleted meanwhile is no longer one.
  const std::string clip = d + "/walk.bvh";
  put_file(clip, "HIERARCHY");
  io::note_input(clip, "");
  CHECK(error_of([&] { io::write_file_atomic(clip, std::string("x"), "convert"); }) ==
        "[convert] " + clip + " is an input of this command; choose another output name (nothing was written over it)");
  io::forget_input(clip);
  io::write_file_atomic(clip, std::string("x"), "convert");
  CHECK(slurp(clip) == "x");
  run.ok = true;
}

TEST_CASE("run journal: a failed run undoes its outputs, a successful one keeps them", "[io][outputs]") {
  const std::string d = sb::test::temp_dir(), old = d + "/old.bvh", fresh = d + "/new.bvh";
  put_file(old, "my old file");
  {
    Run run;
    io::write_file_atomic(fresh, std::string("new"), "generate", io::Replace::never);
    io::write_file_atomic(old, std::string("replaced"), "generate", io::Replace::regular);
    CHECK(slurp(old) == "replaced");
    CHECK(listing(d).size() == 3);  // the replaced file's backup is kept while the run lasts
  }
  CHECK(listing(d) == std::vector<std::string>{"old.bvh"});
  CHECK(slurp(old) == "my old file");
  {
    Run run;
    io::write_file_atomic(fresh, std::string("new"), "generate", io::Replace::never);
    io::write_file_atomic(old, std::string("replaced"), "generate", io::Replace::regular);
    run.ok = true;
  }
  CHECK(listing(d) == std::vector<std::string>{"new.bvh", "old.bvh"});
  CHECK(slurp(old) == "replaced");
  // Outside a run (the embedding API) nothing is journaled: a later failure is the caller's business.
  io::write_file_atomic(d + "/api.bvh", std::string("x"), "skelblend", io::Replace::never);
  io::end_run(false);
  CHECK(slurp(d + "/api.bvh") == "x");
  // stop_journal (train): what was published so far stays whatever happens after.
  {
    Run run;
    io::write_file_atomic(d + "/m.skb", std::string("model"), "train", io::Replace::never);
    io::stop_journal();
    io::write_file_atomic(d + "/m2.skb", std::string("model"), "train", io::Replace::never);
  }
  CHECK(slurp(d + "/m.skb") == "model");
  CHECK(slurp(d + "/m2.skb") == "model");
}

TEST_CASE("run journal: abandoning a run removes its live temp files and directories", "[io][outputs]") {
  const std::string d = sb::test::temp_dir();
  Run run;
  put_file(d + "/o.bvh.tmp.1.2", "half");
  io::track_temp(d + "/o.bvh.tmp.1.2");
  REQUIRE(::mkdir((d + "/browser").c_str(), 0700) == 0);
  put_file(d + "/browser/page.html", "x");
  io::track_temp_dir(d + "/browser");
  io::write_file_atomic(d + "/o.json", std::string("{}"), "blend");
  const io::Abandoned a = io::abandon_run();
  CHECK(a.temps == 2);
  CHECK(a.outputs == 1);
  CHECK(listing(d).empty());
}
