// The checkpoint container (io/checkpoint.h) and atomic file writes (io/atomic_file.h): every entry type
// and dtype round-trips bit for bit, identical entries give identical bytes, the CRC-64 matches its
// published check value, saving replaces a file only through rename and leaves no temp file, and every bad
// file (foreign, newer, corrupted, truncated at any byte, structurally broken behind a valid checksum,
// seeded random damage) is an sb::Error naming the file, never a crash or a huge allocation.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "engine/ops.h"
#include "io/atomic_file.h"
#include "io/checkpoint.h"

using sb::io::Checkpoint;
using sb::io::EntryType;

namespace {

// A private directory under /tmp, removed with everything in it.
struct TempDir {
  std::string path;
  TempDir() {
    char tmpl[] = "/tmp/skelblend-ckpt-XXXXXX";
    REQUIRE(::mkdtemp(tmpl) != nullptr);
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string operator/(const std::string& name) const { return path + "/" + name; }
  std::vector<std::string> listing() const {
    std::vector<std::string> out;
    for (const auto& e : std::filesystem::directory_iterator(path)) out.push_back(e.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
  }
};

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const sb::Error& e) {
    return e.message();
  }
  FAIL("expected an sb::Error");
  return "";
}

template <class T>
std::vector<uint8_t> bits_of(const sb::Tensor& t) {
  std::vector<T> v = t.to_std<T>();
  std::vector<uint8_t> out(v.size() * sizeof(T));
  if (!out.empty()) std::memcpy(out.data(), v.data(), out.size());
  return out;
}

std::vector<uint8_t> tensor_bits(const sb::Tensor& t) {
  switch (t.dtype()) {
    case sb::DType::F32:
      return bits_of<float>(t);
    case sb::DType::F64:
      return bits_of<double>(t);
    default:
      return bits_of<int64_t>(t);
  }
}

float f32_from_bits(uint32_t b) {
  float f;
  std::memcpy(&f, &b, 4);
  return f;
}
double f64_from_bits(uint64_t b) {
  double d;
  std::memcpy(&d, &b, 8);
  return d;
}

// Floats whose bits a lossy path would change: NaN payloads, -0, infinities, subnormals.
sb::Tensor awkward_f32() {
  sb::Tensor t = sb::empty({2, 4}, sb::DType::F32);
  const uint32_t b[8] = {0x7fc00001u, 0xffc12345u, 0x80000000u, 0x7f800000u,
                         0xff800000u, 0x00000001u, 0x3f800000u, 0xc0490fdbu};
  float* p = t.data<float>();
  for (int i = 0; i < 8; ++i) p[i] = f32_from_bits(b[i]);
  return t;
}

sb::Tensor awkward_f64() {
  sb::Tensor t = sb::empty({3}, sb::DType::F64);
  double* p = t.data<double>();
  p[0] = f64_from_bits(0x7ff8000000000abcull);  // quiet NaN with a payload
  p[1] = -0.0;
  p[2] = std::numeric_limits<double>::denorm_min();
  return t;
}

// One of everything, small enough that "every truncation point" stays cheap.
Checkpoint sample() {
  Checkpoint c("model");
  c.put_text("options", R"({"preset":"quick","stages":7,"name":"Mädchen ☃ 𝄞"})");
  c.put_i64("iterations", 1234567890123ll);
  c.put_f64("amplitude", 0.1);
  c.put_tensor("g.w", sb::from_vector({1, 2, 3, 4, 5, 6}, {2, 3}, sb::DType::F32));
  c.put_tensor("g.b", sb::from_vector({-1.5, 2.25}, {2}, sb::DType::F64));
  c.put_tensor("rng", sb::from_indices({7, -8, 9}, {3}));
  c.put_tensor("scalar", sb::scalar_tensor(3.5, sb::DType::F32));
  c.put_tensor("none", sb::empty({0}, sb::DType::F64));
  c.put_text("empty", "");
  return c;
}

void put_le64(std::vector<uint8_t>& b, size_t at, uint64_t v) {
  for (int i = 0; i < 8; ++i) b[at + i] = static_cast<uint8_t>(v >> (8 * i));
}

// Makes a damaged image pass the size and checksum checks, so the structural parse is what gets tested.
void reseal(std::vector<uint8_t>& b) {
  REQUIRE(b.size() >= 32);
  put_le64(b, 16, b.size());
  put_le64(b, b.size() - 8, sb::io::crc64(b.data(), b.size() - 8));
}

// Byte-at-a-time CRC-64/XZ, straight from the definition, to check the sliced implementation.
uint64_t crc64_reference(const uint8_t* p, size_t n) {
  uint64_t c = ~uint64_t(0);
  for (size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0xC96C5795D7870F42ull : c >> 1;
  }
  return ~c;
}

}  // namespace

TEST_CASE("checkpoint: CRC-64/XZ matches its check value and a bitwise reference", "[io][checkpoint]") {
  const char* check = "123456789";
  CHECK(sb::io::crc64(check, 9) == 0x995DC9BBDF1939FAull);
  CHECK(sb::io::crc64(nullptr, 0) == 0);
  std::mt19937_64 rng(11);
  std::vector<uint8_t> buf(1000);
  for (auto& x : buf) x = static_cast<uint8_t>(rng());
  for (size_t n : {1, 7, 8, 9, 15, 16, 17, 63, 64, 65, 999, 1000}) {
    INFO("n = " << n);
    CHECK(sb::io::crc64(buf.data(), n) == crc64_reference(buf.data(), n));
    // Chaining over a split equals one pass.
    CHECK(sb::io::crc64(buf.data() + n / 3, n - n / 3, sb::io::crc64(buf.data(), n / 3)) ==
          crc64_reference(buf.data(), n));
  }
}

TEST_CASE("checkpoint: every entry type and dtype round-trips bit for bit", "[io][checkpoint]") {
  Checkpoint c("model");
  c.put_tensor("f32", awkward_f32());
  c.put_tensor("f64", awkward_f64());
  c.put_tensor("i64", sb::from_indices(
                          {std::numeric_limits<int64_t>::min(), -1, 0, std::numeric_limits<int64_t>::max()}, {2, 2}));
  c.put_tensor("0d", sb::scalar_tensor(-2.5, sb::DType::F64));
  c.put_tensor("empty1", sb::empty({0}, sb::DType::F32));
  c.put_tensor("empty3", sb::empty({3, 0, 2}, sb::DType::I64));
  // A non-contiguous view is stored as its logical (row-major) values.
  sb::Tensor base = sb::from_vector({0, 1, 2, 3, 4, 5}, {2, 3}, sb::DType::F32);
  c.put_tensor("view", sb::ops::transpose(base, 0, 1));
  c.put_text("json", "{\n  \"k\": [1, 2],\n  \"s\": \"ü€😀\"\n}\n");
  c.put_text("blank", "");
  c.put_i64("i_min", std::numeric_limits<int64_t>::min());
  c.put_i64("i_max", std::numeric_limits<int64_t>::max());
  c.put_f64("nan", f64_from_bits(0xfff0000000000001ull));  // signalling-NaN bits must survive
  c.put_f64("neg0", -0.0);
  c.put_f64("inf", -std::numeric_limits<double>::infinity());

  const Checkpoint r = Checkpoint::from_bytes(c.to_bytes());
  CHECK(r.kind() == "model");
  CHECK(r.names() == c.names());
  CHECK(r.names().front() == "f32");
  CHECK(r.size() == 14);
  for (const auto& name : {"f32", "f64", "i64", "0d", "empty1", "empty3", "view"}) {
    INFO(name);
    const sb::Tensor a = c.tensor(name), b = r.tensor(name);
    CHECK(r.type(name) == EntryType::Tensor);
    CHECK(b.dtype() == a.dtype());
    CHECK(b.shape() == a.shape());
    CHECK(b.is_contiguous());
    CHECK(b.device() == sb::Device::CPU);
    CHECK(tensor_bits(b) == tensor_bits(a));
    CHECK(r.tensor_dtype(name) == a.dtype());
    CHECK(r.tensor_shape(name) == a.shape());
  }
  CHECK(tensor_bits(r.tensor("f32")) == tensor_bits(awkward_f32()));
  CHECK(r.tensor("0d").dim() == 0);
  CHECK(r.tensor("0d").item() == -2.5);
  CHECK(r.tensor("empty3").shape() == sb::Shape{3, 0, 2});
  CHECK(r.tensor("view").shape() == sb::Shape{3, 2});
  CHECK(r.tensor("view").to_vector() == std::vector<double>{0, 3, 1, 4, 2, 5});
  CHECK(r.text("json") == c.text("json"));
  CHECK(r.text("blank").empty());
  CHECK(r.type("json") == EntryType::Text);
  CHECK(r.i64("i_min") == std::numeric_limits<int64_t>::min());
  CHECK(r.i64("i_max") == std::numeric_limits<int64_t>::max());
  CHECK(r.type("i_max") == EntryType::I64);
  const double nan = r.f64("nan");
  uint64_t nan_bits;
  std::memcpy(&nan_bits, &nan, 8);
  CHECK(nan_bits == 0xfff0000000000001ull);
  CHECK(std::signbit(r.f64("neg0")));
  CHECK(r.f64("inf") == -std::numeric_limits<double>::infinity());
  CHECK(r.type("neg0") == EntryType::F64);
}

TEST_CASE("checkpoint: put_tensor takes a snapshot", "[io][checkpoint]") {
  sb::Tensor w = sb::from_vector({1, 2}, {2}, sb::DType::F32).set_requires_grad();
  Checkpoint c;
  c.put_tensor("w", w);
  w.fill_(9);  // the trainer keeps training after a save
  CHECK(c.tensor("w").to_vector() == std::vector<double>{1, 2});
  CHECK_FALSE(c.tensor("w").requires_grad());
  // The returned tensor is a copy too.
  c.tensor("w").fill_(5);
  CHECK(c.tensor("w").to_vector() == std::vector<double>{1, 2});
}

TEST_CASE("checkpoint: the same entries give byte-identical files", "[io][checkpoint]") {
  const std::vector<uint8_t> a = sample().to_bytes(), b = sample().to_bytes();
  CHECK(a == b);
  // Re-serialising what was read gives the same bytes back, and the stored checksum is the file's last 8.
  const Checkpoint r = Checkpoint::from_bytes(a);
  CHECK(r.to_bytes() == a);
  uint64_t tail = 0;
  for (int i = 0; i < 8; ++i) tail |= uint64_t(a[a.size() - 8 + i]) << (8 * i);
  CHECK(r.file_checksum() == tail);
  CHECK(Checkpoint().file_checksum() == 0);
  // Nothing about where or when it was written: two saves under different names are identical.
  TempDir dir;
  sample().save(dir / "one.skb");
  sample().save(dir / "two.skb");
  CHECK(sb::io::read_file_bytes(dir / "one.skb") == a);
  CHECK(sb::io::read_file_bytes(dir / "two.skb") == a);
  // The documented header (docs/checkpoint-format.md).
  REQUIRE(a.size() > 40);
  CHECK(std::memcmp(a.data(), "SKBLEND\0", 8) == 0);
  CHECK(a[8] == 1);
  CHECK((a[9] | a[10] | a[11]) == 0);
  CHECK(a[12] == 5);
  CHECK(std::memcmp(a.data() + 24, "model", 5) == 0);
  CHECK(a[29] == 9);  // entry count
  // Insertion order is part of the content.
  Checkpoint x, y;
  x.put_i64("a", 1);
  x.put_i64("b", 2);
  y.put_i64("b", 2);
  y.put_i64("a", 1);
  CHECK(x.to_bytes() != y.to_bytes());
}

TEST_CASE("checkpoint: API misuse is an error", "[io][checkpoint]") {
  Checkpoint c;
  c.put_i64("n", 1);
  CHECK(message_of([&] { c.put_f64("n", 2); }) == "[checkpoint] duplicate entry 'n'");
  CHECK(message_of([&] { c.put_text("", "x"); }) == "[checkpoint] an entry name must not be empty");
  CHECK(message_of([&] { c.put_i64(std::string("a\0b", 3), 1); }).find("NUL") != std::string::npos);
  CHECK(message_of([&] { c.put_i64(std::string(1025, 'x'), 1); }).find("at most 1024") != std::string::npos);
  CHECK(message_of([&] { c.put_text("bad", "\xC3\x28"); }).find("UTF-8") != std::string::npos);
  CHECK(message_of([&] { c.put_text("overlong", "\xC0\xAF"); }).find("UTF-8") != std::string::npos);
  CHECK(message_of([&] { c.put_text("surrogate", "\xED\xA0\x80"); }).find("UTF-8") != std::string::npos);
  CHECK(message_of([&] { c.put_tensor("u", sb::Tensor()); }).find("undefined") != std::string::npos);
  CHECK(message_of([&] { c.i64("missing"); }) == "[checkpoint] no entry 'missing'");
  CHECK(message_of([&] { c.tensor("n"); }) == "[checkpoint] entry 'n' is an int64, not a tensor");
  CHECK(message_of([&] { c.type("missing"); }) == "[checkpoint] no entry 'missing'");
  CHECK(message_of([] { Checkpoint bad("Model"); }).find("kind") != std::string::npos);
  CHECK(message_of([] { Checkpoint bad(""); }).find("kind") != std::string::npos);
  CHECK(c.names() == std::vector<std::string>{"n"});  // failed puts added nothing
  CHECK_NOTHROW(c.require_kind("model"));
  CHECK(message_of([&] { c.require_kind("cache"); }) == "[checkpoint] holds a 'model', expected a 'cache'");

  // Loaded from a file, the getters name it.
  TempDir dir;
  const std::string path = dir / "m.skb";
  c.save(path);
  const Checkpoint r = Checkpoint::load(path);
  CHECK(r.source() == path);
  CHECK(message_of([&] { r.text("opts"); }) == "[checkpoint] " + path + ": no entry 'opts'");
  CHECK(message_of([&] { r.f64("n"); }) == "[checkpoint] " + path + ": entry 'n' is an int64, not a double");
  CHECK(message_of([&] { r.require_kind("cache"); }) ==
        "[checkpoint] " + path + ": holds a 'model', expected a 'cache'");
}

TEST_CASE("atomic_file: writes replace through rename and never leave a temp file", "[io][checkpoint]") {
  TempDir dir;
  const std::string path = dir / "out.bin";
  sb::io::write_file_atomic(path, std::string("first"));
  CHECK(dir.listing() == std::vector<std::string>{"out.bin"});
  CHECK(sb::io::read_file_bytes(path) == std::vector<uint8_t>{'f', 'i', 'r', 's', 't'});

  // Replacing: a reader that opened the old file keeps the old, complete bytes (a new inode took the
  // name), which an in-place rewrite could not give.
  struct stat before {
  }, after{};
  REQUIRE(::stat(path.c_str(), &before) == 0);
  const int fd = ::open(path.c_str(), O_RDONLY);
  REQUIRE(fd >= 0);
  sb::io::write_file_atomic(path, std::vector<uint8_t>{1, 2, 3});
  REQUIRE(::stat(path.c_str(), &after) == 0);
  CHECK(after.st_ino != before.st_ino);
  char old[16] = {};
  CHECK(::pread(fd, old, sizeof old, 0) == 5);
  CHECK(std::string(old, 5) == "first");
  ::close(fd);
  CHECK(sb::io::read_file_bytes(path) == std::vector<uint8_t>{1, 2, 3});
  CHECK(dir.listing() == std::vector<std::string>{"out.bin"});

  // Empty files are files too.
  sb::io::write_file_atomic(dir / "empty", nullptr, 0);
  CHECK(sb::io::read_file_bytes(dir / "empty").empty());
  std::filesystem::remove(dir / "empty");

  // Failures: a missing directory, and a target that is a directory (never replaced, see
  // tests/io/test_output_set.cpp). Both throw naming the path; neither leaves a temp file or touches the target.
  CHECK(message_of([&] {
          sb::io::write_file_atomic(dir / "no/such/dir/f", std::string("x"));
        }).find("[io] " + dir.path + "/no/such/dir/f: cannot create the temp file") == 0);
  const std::string blocker = dir / "blocker";
  std::filesystem::create_directory(blocker);
  sb::io::write_file_atomic(blocker + "/inside", std::string("keep"));
  const std::string msg = message_of([&] { sb::io::write_file_atomic(blocker, std::string("x"), "checkpoint"); });
  CHECK(msg.find("[checkpoint] " + blocker + " is a directory") == 0);
  CHECK(dir.listing() == std::vector<std::string>{"blocker", "out.bin"});
  CHECK(message_of([&] { sb::io::write_file_atomic(dir.path + "/", std::string("x")); }).find("directory") !=
        std::string::npos);
  CHECK(message_of([] { sb::io::write_file_atomic("", std::string("x")); }).find("empty path") != std::string::npos);

  // Reading refuses what is not a regular file (a device would never end), and names missing files.
  CHECK(message_of([&] { sb::io::read_file_bytes(blocker); }).find("not a regular file") != std::string::npos);
  CHECK(message_of([] { sb::io::read_file_bytes("/dev/zero"); }).find("not a regular file") != std::string::npos);
  CHECK(message_of([&] { sb::io::read_file_bytes(dir / "missing"); }).find("cannot open") != std::string::npos);
  CHECK(sb::io::path_exists(path));
  CHECK(sb::io::path_exists(blocker));
  CHECK_FALSE(sb::io::path_exists(dir / "missing"));
}

TEST_CASE("checkpoint: save and load through a file", "[io][checkpoint]") {
  TempDir dir;
  const std::string path = dir / "model.skb";
  sample().save(path);
  sample().save(path);  // save replaces; the --force policy is the CLI's
  CHECK(dir.listing() == std::vector<std::string>{"model.skb"});
  const Checkpoint r = Checkpoint::load(path);
  CHECK(r.names() == sample().names());
  CHECK(r.text("options") == sample().text("options"));
  CHECK(r.tensor("g.w").to_vector() == std::vector<double>{1, 2, 3, 4, 5, 6});
  CHECK(r.tensor("rng").to_std<int64_t>() == std::vector<int64_t>{7, -8, 9});
  CHECK(message_of([&] { Checkpoint::load(dir / "missing.skb"); }).find("[checkpoint] " + dir.path) == 0);
  CHECK(message_of([&] { Checkpoint::load(dir.path); }).find("not a regular file") != std::string::npos);
}

TEST_CASE("checkpoint: foreign, newer and corrupted files are named errors", "[io][checkpoint]") {
  const std::vector<uint8_t> good = sample().to_bytes();
  TempDir dir;
  const std::string path = dir / "bad.skb";
  auto load_error = [&](const std::vector<uint8_t>& bytes) {
    sb::io::write_file_atomic(path, bytes);
    return message_of([&] { Checkpoint::load(path); });
  };
  const std::string pre = "[checkpoint] " + path + ": ";

  // Foreign: a BVH file, a file sharing only part of the magic, a file of zeros.
  const std::string bvh = "HIERARCHY\nROOT Hips\n{\n";
  CHECK(load_error({bvh.begin(), bvh.end()}) == pre + "not a skelblend model file (bad magic)");
  CHECK(load_error({'S', 'K', 'B', 'L', 'E', 'N', 'D', 'X', 1, 0, 0, 0}) ==
        pre + "not a skelblend model file (bad magic)");
  CHECK(load_error({'S', 'K', 'X'}) == pre + "not a skelblend model file (bad magic)");
  CHECK(load_error(std::vector<uint8_t>(100, 0)) == pre + "not a skelblend model file (bad magic)");

  // Newer (and nonsense) versions are refused before the checksum, whose place a newer layout may move.
  std::vector<uint8_t> newer = good;
  newer[8] = 2;
  CHECK(load_error(newer) == pre + "written by a newer skelblend: format 2, this build reads up to 1");
  newer[8] = 0;
  newer[11] = 0x80;
  CHECK(load_error(newer) == pre + "written by a newer skelblend: format 2147483648, this build reads up to 1");
  std::vector<uint8_t> zero = good;
  zero[8] = 0;
  CHECK(load_error(zero) == pre + "invalid format version 0");

  // Corruption anywhere after the header, the checksum itself included.
  for (size_t at : {size_t(24), size_t(40), good.size() / 2, good.size() - 9, good.size() - 1}) {
    std::vector<uint8_t> bad = good;
    bad[at] ^= 0x10;
    INFO("byte " << at);
    CHECK(load_error(bad) == pre + "checksum mismatch: the file is corrupted");
  }

  // Appended bytes and a declared size that cannot be.
  std::vector<uint8_t> longer = good;
  longer.push_back(0);
  CHECK(load_error(longer) ==
        pre + fmt::format("1 unexpected bytes after the end of the checkpoint at byte {}", good.size()));
  std::vector<uint8_t> tiny = good;
  put_le64(tiny, 16, 3);
  CHECK(load_error(tiny) == pre + "the header declares an impossible file size 3");
  std::vector<uint8_t> huge = good;
  put_le64(huge, 16, ~uint64_t(0));
  CHECK(load_error(huge) ==
        pre + fmt::format("truncated at byte {}: expected 18446744073709551615 bytes", good.size()));
  CHECK(load_error({}) == pre + "truncated at byte 0: expected the 8-byte magic");
}

TEST_CASE("checkpoint: truncation at every byte is reported as truncation", "[io][checkpoint]") {
  const std::vector<uint8_t> good = sample().to_bytes();
  for (size_t n = 0; n < good.size(); ++n) {
    INFO("kept " << n << " of " << good.size() << " bytes");
    const std::string msg = message_of([&] { Checkpoint::from_bytes(good.data(), n, "cut.skb"); });
    CHECK(msg.find(fmt::format("[checkpoint] cut.skb: truncated at byte {}: expected ", n)) == 0);
  }
}

TEST_CASE("checkpoint: broken structure behind a valid checksum is still an error", "[io][checkpoint]") {
  // Hand-made images: the parser must check every length against what remains (no allocation from a
  // length field) and reject what this build cannot read. Layout: docs/checkpoint-format.md.
  Checkpoint one;
  one.put_tensor("w", sb::from_vector({1, 2, 3, 4, 5, 6}, {2, 3}, sb::DType::F64));
  const std::vector<uint8_t> good = one.to_bytes();
  // header 24, kind "model" 24..29, count 29..37, entry: tag 37, name length 38..42, name 42, dtype 43,
  // ndim 44..48, dims 48..64, payload length 64..72, payload 72..120, checksum 120..128.
  REQUIRE(good.size() == 128);
  REQUIRE(good[37] == 1);
  auto error_after = [&](size_t at, std::vector<uint8_t> value) {
    std::vector<uint8_t> b = good;
    std::copy(value.begin(), value.end(), b.begin() + at);
    reseal(b);
    return message_of([&] { Checkpoint::from_bytes(b, "x.skb"); });
  };
  const std::vector<uint8_t> ff8(8, 0xff), ff4(4, 0xff);
  CHECK(error_after(12, ff4) == "[checkpoint] x.skb: kind length 4294967295 is outside 1..64");
  CHECK(error_after(24, {'M'}) == "[checkpoint] x.skb: malformed kind (expected [a-z0-9_.-])");
  CHECK(error_after(29, ff8).find("entries cannot fit in the") != std::string::npos);
  CHECK(error_after(29, {2, 0, 0, 0, 0, 0, 0, 0}).find("truncated at byte 120: expected a type tag (1 bytes)") !=
        std::string::npos);
  CHECK(error_after(37, {9}) == "[checkpoint] x.skb: entry 0 has an unknown type tag 9");
  CHECK(error_after(38, ff4) == "[checkpoint] x.skb: entry 0: name length 4294967295 is outside 1..1024");
  CHECK(error_after(38, {0, 0, 0, 0}) == "[checkpoint] x.skb: entry 0: name length 0 is outside 1..1024");
  CHECK(error_after(38, {0, 4, 0, 0}).find("truncated at byte 120: expected the name (1024 bytes)") !=
        std::string::npos);
  CHECK(error_after(42, {0xff}) == "[checkpoint] x.skb: entry 0: an entry name must be valid UTF-8");
  CHECK(error_after(43, {7}) == "[checkpoint] x.skb: entry 'w': unknown dtype code 7");
  CHECK(error_after(44, ff4) == "[checkpoint] x.skb: entry 'w': 4294967295 dimensions, at most 16");
  CHECK(error_after(44, {16, 0, 0, 0}).find("expected the shape (128 bytes)") != std::string::npos);
  CHECK(error_after(48, ff8) == "[checkpoint] x.skb: entry 'w': dimension 0 is negative or too large (-1)");
  CHECK(error_after(48, {0, 0, 0, 0, 0, 0, 0, 2}).find("dimension 0 is negative or too large") != std::string::npos);
  // Zero elements but a shape whose strides would overflow ([0, 2^40, 2^40]): refused, not handed to the
  // engine; likewise a product of dimensions beyond 2^56 ([2^30, 2^30]).
  CHECK(error_after(44, {3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0}) ==
        "[checkpoint] x.skb: entry 'w': the shape is too large");
  CHECK(error_after(48, {0, 0, 0, 0x40, 0, 0, 0, 0, 0, 0, 0, 0x40, 0, 0, 0, 0}) ==
        "[checkpoint] x.skb: entry 'w': the shape is too large");
  CHECK(error_after(64, ff8) ==
        "[checkpoint] x.skb: entry 'w': payload is 18446744073709551615 bytes, its shape [2, 3] needs 48");
  // A consistent but huge tensor (2^40 x 2^12 float64 = 32 PiB) is refused on length, before allocation.
  CHECK(error_after(48, {0, 0, 0, 0, 0, 1, 0, 0, 0, 0x10, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x80, 0})
            .find("expected the payload (36028797018963968 bytes)") != std::string::npos);
  // Two entries with one name, and bytes that belong to no entry.
  Checkpoint two;
  two.put_i64("a", 1);
  two.put_i64("b", 2);
  std::vector<uint8_t> dup = two.to_bytes();
  const size_t second_name = 37 + 1 + 4 + 1 + 8 + 8 + 1 + 4;
  REQUIRE(dup[second_name] == 'b');
  dup[second_name] = 'a';
  reseal(dup);
  CHECK(message_of([&] { Checkpoint::from_bytes(dup, "x.skb"); }) ==
        "[checkpoint] x.skb: entry 1: duplicate entry 'a'");
  std::vector<uint8_t> stray = good;
  stray.insert(stray.end() - 8, {0, 0, 0});
  reseal(stray);
  CHECK(message_of([&] { Checkpoint::from_bytes(stray, "x.skb"); }) ==
        "[checkpoint] x.skb: 3 stray bytes after the last entry");
  // Text payloads are checked as UTF-8 on the way in, too.
  Checkpoint text;
  text.put_text("t", "ab");
  std::vector<uint8_t> bad_text = text.to_bytes();
  bad_text[bad_text.size() - 9] = 0xff;
  reseal(bad_text);
  CHECK(message_of([&] { Checkpoint::from_bytes(bad_text, "x.skb"); }) ==
        "[checkpoint] x.skb: entry 't': text is not valid UTF-8");
}

TEST_CASE("checkpoint: fuzz — randomly damaged files throw sb::Error", "[io][checkpoint]") {
  const std::vector<uint8_t> good = sample().to_bytes();
  std::mt19937_64 rng(20250704);
  auto below = [&](size_t n) { return static_cast<size_t>(rng() % n); };
  int rejected = 0, loaded_resealed = 0, rejected_resealed = 0;
  for (int iter = 0; iter < 600; ++iter) {
    std::vector<uint8_t> b = good;
    const int kind = static_cast<int>(below(6));
    switch (kind) {
      case 0:  // flip a few bits
        for (size_t k = 1 + below(8); k > 0; --k) b[below(b.size())] ^= static_cast<uint8_t>(1u << below(8));
        break;
      case 1:  // overwrite a run of bytes with different ones
        for (size_t at = below(b.size()), k = 1 + below(16); k > 0 && at < b.size(); --k, ++at)
          b[at] ^= static_cast<uint8_t>(1 + below(255));
        break;
      case 2:  // truncate
        b.resize(below(b.size()));
        break;
      case 3:  // insert random bytes
        for (size_t at = below(b.size() + 1), k = 1 + below(16); k > 0; --k)
          b.insert(b.begin() + at, static_cast<uint8_t>(rng()));
        break;
      case 4: {  // duplicate a chunk (splice)
        const size_t from = below(b.size()), len = 1 + below(std::min<size_t>(32, b.size() - from));
        const std::vector<uint8_t> chunk(b.begin() + from, b.begin() + from + len);
        b.insert(b.begin() + below(b.size() + 1), chunk.begin(), chunk.end());
        break;
      }
      default: {  // an extreme value over an 8-byte window (length fields)
        static const uint64_t extremes[] = {~uint64_t(0),     uint64_t(1) << 63, uint64_t(1) << 32, 0xffffffffull, 0,
                                            uint64_t(1) << 40};
        const size_t at = below(b.size() - 8);
        const uint64_t v = extremes[below(6)];
        bool same = true;
        for (int i = 0; i < 8; ++i) same = same && b[at + i] == static_cast<uint8_t>(v >> (8 * i));
        if (same) {
          b[at] ^= 1;
        } else {
          put_le64(b, at, v);
        }
        break;
      }
    }
    if (b == good) b[below(b.size())] ^= 0x80;  // flips that cancelled out
    INFO("iteration " << iter << ", mutation " << kind << ", size " << b.size());
    REQUIRE(b != good);
    // As damaged: the size or checksum check must catch it.
    CHECK_THROWS_AS(Checkpoint::from_bytes(b, "fuzz.skb"), sb::Error);
    ++rejected;
    // Re-sealed with a valid size and checksum, so the structural parse faces the damage: it may load
    // (the damage hit only payload bytes) or throw sb::Error, nothing else.
    if (b.size() >= 41 && std::memcmp(b.data(), good.data(), 12) == 0) {
      reseal(b);
      try {
        const Checkpoint r = Checkpoint::from_bytes(b, "fuzz.skb");
        CHECK(r.to_bytes() == b);  // whatever loads re-serialises to the same image
        ++loaded_resealed;
      } catch (const sb::Error&) {
        ++rejected_resealed;
      }
    }
  }
  CHECK(rejected == 600);
  // Both outcomes occurred, so the re-sealed half exercised the parser's error paths and its success path.
  CHECK(loaded_resealed > 10);
  CHECK(rejected_resealed > 100);
}
