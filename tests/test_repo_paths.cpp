// Drift caught by a test: every repository path that a source comment or a doc names
// (kernels/..., engine/..., tests/..., docs/..., bench/... with a file extension) must exist. Scans the
// source tree (SKELBLEND_SOURCE_DIR) without build folders; a path written after "shared/" lives outside the
// repository (the shared data and SPEC) and is skipped, as are patterns with wildcards or placeholders.
// Also: C and C++ lines keep to the 120 columns of .clang-format.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

const fs::path kRoot = SKELBLEND_SOURCE_DIR;

bool has_ext(const fs::path& p, std::initializer_list<const char*> exts) {
  for (const char* e : exts)
    if (p.extension() == e) return true;
  return false;
}

// Tracked-looking text files: everything below the root except build folders, dot folders and node_modules.
std::vector<fs::path> files(std::initializer_list<const char*> exts) {
  std::vector<fs::path> out;
  for (auto it = fs::recursive_directory_iterator(kRoot); it != fs::recursive_directory_iterator(); ++it) {
    const std::string name = it->path().filename().string();
    if (it->is_directory() && (name.rfind("build", 0) == 0 || name[0] == '.' || name == "node_modules" ||
                               name == "out" || name == "demo-output")) {
      it.disable_recursion_pending();
      continue;
    }
    if (it->is_regular_file() && has_ext(it->path(), exts)) out.push_back(it->path());
  }
  return out;
}

}  // namespace

TEST_CASE("repository paths named in comments and docs exist", "[meta]") {
  const std::regex ref(
      R"((^|[^A-Za-z0-9_./-])((kernels|engine|io|model|tools|tests|bench|docs|scripts)/[A-Za-z0-9_./-]*)"
      R"([A-Za-z0-9_]\.(h|cpp|cu|cuh|md|sh|py|txt))(?![A-Za-z0-9_]))");
  int checked = 0;
  for (const fs::path& f : files({".h", ".cpp", ".cu", ".cuh", ".md", ".sh", ".py", ".txt"})) {
    std::ifstream in(f);
    std::string line;
    int no = 0;
    while (std::getline(in, line)) {
      ++no;
      for (auto m = std::sregex_iterator(line.begin(), line.end(), ref); m != std::sregex_iterator(); ++m) {
        const std::string path = (*m)[2];
        const size_t at = static_cast<size_t>(m->position(2));
        if (at >= 7 && line.compare(at - 7, 7, "shared/") == 0) continue;
        ++checked;
        INFO(fs::relative(f, kRoot).string() << ":" << no << " names " << path);
        CHECK(fs::exists(kRoot / path));
      }
    }
  }
  CHECK(checked > 50);  // the scan found the references it is meant to check
}

TEST_CASE("C and C++ sources keep to the 120 columns of .clang-format", "[meta]") {
  // The tree is formatted with clang-format (.clang-format); this is the part of it a build can check
  // without clang-format installed. Counted in bytes, so a non-ASCII character counts more than once.
  int files_read = 0;
  for (const fs::path& f : files({".h", ".hpp", ".c", ".cpp", ".cu", ".cuh"})) {
    std::ifstream in(f);
    std::string line;
    int no = 0;
    ++files_read;
    while (std::getline(in, line)) {
      ++no;
      if (line.size() > 120) {
        INFO(fs::relative(f, kRoot).string() << ":" << no << " is " << line.size() << " columns");
        CHECK(line.size() <= 120);
      }
    }
  }
  CHECK(files_read > 100);
}
