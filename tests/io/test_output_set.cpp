// io/atomic_file's guarantees about outputs (docs/outputs.md): no replacing without permission, also of
// a file created between staging and publishing; all of an output set or none of it; nothing but regular
// files (and links) replaced; stale temp files of dead runs removed only when provably ours; the
// pre-flight check of a target; an output stream's pieces published whole or not at all.
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <functional>

#include "base/check.h"
#include "io/atomic_file.h"
#include "support/cli.h"
#include "support/files.h"

using namespace sb;
using sb::test::error_of;
using sb::test::listing;
using sb::test::put_file;
using sb::test::slurp;

namespace {

// The pid of a process that has exited (and been reaped): no live process has it, for a while.
long dead_pid() {
  const pid_t p = ::fork();
  if (p == 0) ::_exit(0);
  int st = 0;
  ::waitpid(p, &st, 0);
  return static_cast<long>(p);
}

}  // namespace

TEST_CASE("output set: a file created after staging is never replaced without --force", "[io][outputs]") {
  const std::string d = sb::test::temp_dir(), out = d + "/o.bvh";
  io::OutputSet set("blend", io::Replace::never);
  set.stage(out, std::string("HIERARCHY new"));
  put_file(out, "someone else's");  // appears while the command computes
  const std::string msg = error_of([&] { set.commit(); });
  CHECK_THAT(msg, Catch::StartsWith("[blend] " + out + " exists (it appeared while this command ran)"));
  CHECK(slurp(out) == "someone else's");
  CHECK(listing(d) == std::vector<std::string>{"o.bvh"});  // and no temp file is left

  // The single-file writer in no-replace mode refuses too; in replace mode it replaces.
  CHECK_THAT(error_of([&] { io::write_file_atomic(out, std::string("x"), "convert", io::Replace::never); }),
             Catch::Contains("exists"));
  io::write_file_atomic(out, std::string("x"), "convert", io::Replace::regular);
  CHECK(slurp(out) == "x");
}

TEST_CASE("output set: all files land or none (a failing member undoes the others)", "[io][outputs]") {
  const std::string d = sb::test::temp_dir();
  const std::string bvh = d + "/o.bvh", json = d + "/o.json", csv = d + "/o.contacts.csv";
  SECTION("new files") {
    io::OutputSet set("blend", io::Replace::never);
    set.stage(bvh, std::string("HIERARCHY"));
    set.stage(json, std::string("{}"));
    set.stage(csv, std::string("frame"));
    std::filesystem::create_directory(json);  // the sidecar cannot take its place
    CHECK_THAT(error_of([&] { set.commit(); }), Catch::Contains(json));
    CHECK(listing(d) == std::vector<std::string>{"o.json"});  // no BVH, no CSV, no temp
  }
  SECTION("replacing files: the old contents come back") {
    put_file(bvh, "old bvh");
    put_file(json, "old json");
    put_file(csv, "old csv");
    io::OutputSet set("blend", io::Replace::regular);
    set.stage(bvh, std::string("new bvh"));
    set.stage(json, std::string("new json"));
    set.stage(csv, std::string("new csv"));
    std::filesystem::remove(csv);
    std::filesystem::create_directory(csv);
    CHECK_THAT(error_of([&] { set.commit(); }), Catch::Contains("is a directory"));
    CHECK(slurp(bvh) == "old bvh");
    CHECK(slurp(json) == "old json");
    CHECK(listing(d) == std::vector<std::string>{"o.bvh", "o.contacts.csv", "o.json"});
  }
  SECTION("a replaced symbolic link comes back as the link") {
    put_file(d + "/target", "target");
    REQUIRE(::symlink("target", bvh.c_str()) == 0);
    io::OutputSet set("blend", io::Replace::regular);
    set.stage(bvh, std::string("new bvh"));
    set.stage(json, std::string("new json"));
    std::filesystem::create_directory(json);
    CHECK_THAT(error_of([&] { set.commit(); }), Catch::Contains("is a directory"));
    CHECK(std::filesystem::is_symlink(bvh));
    CHECK(slurp(bvh) == "target");
    CHECK(listing(d) == std::vector<std::string>{"o.bvh", "o.json", "target"});
  }
  SECTION("success leaves exactly the outputs") {
    put_file(bvh, "old");
    io::OutputSet set("blend", io::Replace::regular);
    set.stage(bvh, std::string("new bvh"));
    set.stage(json, std::string("new json"));
    set.commit();
    CHECK(slurp(bvh) == "new bvh");
    CHECK(slurp(json) == "new json");
    CHECK(listing(d) == std::vector<std::string>{"o.bvh", "o.json"});
  }
  SECTION("a set never committed leaves nothing") {
    {
      io::OutputSet set("blend", io::Replace::never);
      set.stage(bvh, std::string("x"));
    }
    CHECK(listing(d).empty());
  }
}

TEST_CASE("output set: only regular files and links are replaced, even with --force", "[io][outputs]") {
  const std::string d = sb::test::temp_dir();
  const std::string fifo = d + "/pipe.bvh";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  CHECK_THAT(error_of([&] { io::write_file_atomic(fifo, std::string("x"), "blend"); }),
             Catch::StartsWith("[blend] " + fifo + " is a FIFO; only a regular file can be replaced"));
  struct stat st {};
  REQUIRE(::lstat(fifo.c_str(), &st) == 0);
  CHECK(S_ISFIFO(st.st_mode));
  // A device node (as root, rename would happily replace /dev/full): refused before and at publishing.
  CHECK_THAT(error_of([] { io::check_output_path("/dev/full", io::Replace::regular, {}, "blend"); }),
             Catch::Contains("is a character device; only a regular file can be replaced"));
  CHECK_THAT(error_of([&] { io::check_output_path(d, io::Replace::regular, {}, "train"); }),
             Catch::Contains("is a directory"));
  // A symbolic link is a name like any other: --force replaces the link, never its target.
  const std::string target = d + "/target", link = d + "/link.bvh";
  put_file(target, "target");
  REQUIRE(::symlink(target.c_str(), link.c_str()) == 0);
  CHECK_THAT(error_of([&] { io::check_output_path(link, io::Replace::never, {}, "blend"); }),
             Catch::Contains("exists; pass --force"));
  io::write_file_atomic(link, std::string("new"), "blend", io::Replace::regular);
  CHECK(slurp(target) == "target");
  CHECK(slurp(link) == "new");
}

TEST_CASE("output set: the pre-flight check of a target", "[io][outputs]") {
  const std::string d = sb::test::temp_dir(), in = d + "/in.bvh";
  put_file(in, "HIERARCHY");
  // Never an input, whatever the mode; also not through a link to it.
  CHECK(error_of([&] {
          io::check_output_path(in, io::Replace::regular, {{in, "input clip"}}, "train");
        }) == "[train] " + in + " is the input clip; choose another output name");
  REQUIRE(::symlink(in.c_str(), (d + "/ln").c_str()) == 0);
  CHECK_THAT(error_of([&] {
               io::check_output_path(d + "/ln", io::Replace::regular, {{in, "input clip"}}, "t");
             }),
             Catch::Contains("is the input clip"));
  CHECK_THAT(error_of([&] { io::check_output_path(d + "/no/x.skb", io::Replace::never, {}, "train"); }),
             Catch::Contains("does not exist"));
  // A name whose temp file would be too long for the file system: refused before any work.
  const std::string longname = d + "/" + std::string(245, 'm') + ".skb";
  CHECK_THAT(error_of([&] { io::check_output_path(longname, io::Replace::never, {}, "train"); }),
             Catch::Contains("cannot create files there") && Catch::Contains("too long"));
  io::check_output_path(d + "/fine.skb", io::Replace::never, {{in, "input clip"}}, "train");
  CHECK(listing(d) == std::vector<std::string>{"in.bvh", "ln"});  // the probe is gone
}

TEST_CASE("output set: stale temps are removed only when provably ours", "[io][outputs]") {
  const std::string d = sb::test::temp_dir(), out = d + "/m.skb";
  const std::string header = "SKELBLEND-MODEL\n";
  const long dead = dead_pid();
  const std::string p = std::to_string(dead);
  put_file(out + ".tmp." + p + ".0", header + "half a model");                     // dead, ours: removed
  put_file(out + ".tmp." + p + ".1.tmp." + p + ".0", header + "nested");           // a save into a temp
  put_file(out + ".tmp." + p + ".2", "not a model at all");                        // wrong header: kept
  put_file(out + ".tmp." + std::to_string(::getppid()) + ".0", header + "alive");  // live pid: kept
  put_file(out + ".tmp." + p + ".x", header);                                      // not our pattern: kept
  put_file(d + "/other.skb.tmp." + p + ".0", header);                              // another output: kept
  CHECK(io::remove_stale_temps(out, header) == 2);
  std::vector<std::string> kept{"m.skb.tmp." + p + ".2", "m.skb.tmp." + p + ".x",
                                "m.skb.tmp." + std::to_string(::getppid()) + ".0", "other.skb.tmp." + p + ".0"};
  std::sort(kept.begin(), kept.end());
  CHECK(listing(d) == kept);
  // Staging a file cleans its stale temps by the staged data's own first bytes.
  put_file(d + "/o.bvh.tmp." + p + ".3", "HIERARCHY\nROOT Hips (killed run)");
  io::write_file_atomic(d + "/o.bvh", std::string("HIERARCHY\nROOT Hips {}"), "blend", io::Replace::never);
  CHECK_FALSE(io::path_exists(d + "/o.bvh.tmp." + p + ".3"));
}

TEST_CASE("output stream: written in pieces, published whole on commit, nothing left without it", "[io][outputs]") {
  const std::string d = sb::test::temp_dir(), out = d + "/o.bvh";
  {
    io::OutputStream s(out, "convert", io::Replace::never);
    s.write("HIERARCHY\nROOT Hips\n");
    CHECK_FALSE(io::path_exists(out));  // only a temp file so far
    CHECK(listing(d).size() == 1);
    s.write(std::string(3 << 20, 'x'));
    s.commit();
  }
  CHECK(slurp(out) == "HIERARCHY\nROOT Hips\n" + std::string(3 << 20, 'x'));
  CHECK(listing(d) == std::vector<std::string>{"o.bvh"});
  // Not committed (an error mid-way): its temp file goes, the existing file stays.
  {
    io::OutputStream s(out, "convert", io::Replace::regular);
    s.write("HIERARCHY\npartial");
  }
  CHECK(listing(d) == std::vector<std::string>{"o.bvh"});
  CHECK(slurp(out).size() == 20 + (3u << 20));
  // Without --force an existing file is refused at commit, and the temp file goes too.
  {
    io::OutputStream s(out, "convert", io::Replace::never);
    s.write("HIERARCHY\nother\n");
    CHECK_THAT(error_of([&] { s.commit(); }), Catch::Contains(out) && Catch::StartsWith("[convert]"));
  }
  CHECK(listing(d) == std::vector<std::string>{"o.bvh"});
  // With it, the file is replaced; a stale temp of a dead run with this output's first bytes goes first.
  const std::string stale = out + ".tmp." + std::to_string(dead_pid()) + ".0";
  put_file(stale, "HIERARCHY\nROOT Hips\nold");
  {
    io::OutputStream s(out, "convert", io::Replace::regular);
    s.write("HIERARCHY\nROOT Hips\nnew\n");
    s.commit();
  }
  CHECK(slurp(out) == "HIERARCHY\nROOT Hips\nnew\n");
  CHECK(listing(d) == std::vector<std::string>{"o.bvh"});
}
