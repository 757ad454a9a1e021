// Checkpoint container and its binary form (layout: docs/checkpoint-format.md). Reading is defensive in a
// fixed order — magic, version, declared size (truncation), CRC-64 (corruption), then a bounds-checked parse
// — so each bad file gets the most useful message, and a length field is always compared with the bytes
// that remain before it sizes anything. Checked by tests/io/test_checkpoint.cpp (round trips, determinism,
// every error, truncation at every byte, seeded fuzzing with and without a re-sealed checksum).
#include "io/checkpoint.h"

#include <array>
#include <cstring>

#include "io/atomic_file.h"
#include "io/input_file.h"

// Integers are written byte by byte (portable), but tensor payloads are copied as host memory, which is
// only the file's little-endian order on a little-endian host. Every platform skelblend targets is one.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "checkpoint tensor payloads assume a little-endian host");

namespace sb::io {
namespace {

constexpr size_t kFixedHeader = 24;                    // magic, version, kind length, file size
constexpr size_t kMinEntry = 1 + 4 + 1 + 8;            // tag, name length, 1-byte name, payload length
constexpr size_t kMinFile = kFixedHeader + 1 + 8 + 8;  // + 1-byte kind, entry count, checksum
constexpr uint32_t kMaxKind = 64;
constexpr uint32_t kMaxName = 1024;
constexpr uint32_t kMaxDims = 16;
// Bound on the product of a shape's dimensions (zeros counted as 1), so that even an empty tensor's
// strides cannot overflow int64 in the engine.
constexpr uint64_t kMaxElements = uint64_t(1) << 56;

// ---- CRC-64/XZ, slicing by 8 ----------------------------------------------------------------------
struct CrcTables {
  std::array<std::array<uint64_t, 256>, 8> t{};
  CrcTables() {
    const uint64_t poly = 0xC96C5795D7870F42ull;  // ECMA-182, bit-reflected
    for (uint64_t i = 0; i < 256; ++i) {
      uint64_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ poly : c >> 1;
      t[0][i] = c;
    }
    for (size_t s = 1; s < 8; ++s)
      for (size_t i = 0; i < 256; ++i) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xff];
  }
};

// ---- little-endian writer --------------------------------------------------------------------------
struct Writer {
  std::vector<uint8_t> out;
  void u8(uint8_t v) { out.push_back(v); }
  void u32(uint32_t v) {
    for (int i = 0; i < 4; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  void u64(uint64_t v) {
    for (int i = 0; i < 8; ++i) out.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  void bytes(const void* p, size_t n) {
    if (n) out.insert(out.end(), static_cast<const uint8_t*>(p), static_cast<const uint8_t*>(p) + n);
  }
  void patch_u64(size_t at, uint64_t v) {
    for (int i = 0; i < 8; ++i) out[at + i] = static_cast<uint8_t>(v >> (8 * i));
  }
};

uint32_t get_u32(const uint8_t* p) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t(p[i]) << (8 * i);
  return v;
}
uint64_t get_u64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= uint64_t(p[i]) << (8 * i);
  return v;
}

// ---- bounds-checked reader over [pos, end) ---------------------------------------------------------
struct Reader {
  const uint8_t* data;
  size_t pos, end;
  const std::string& src;
  std::string ctx;  // "entry 3 ('name')": which part of the file is being read

  void need(uint64_t n, const char* what) const {
    SB_CHECK(uint64_t(end - pos) >= n, "[checkpoint] {}: truncated at byte {}: expected {} ({} bytes) at byte {}{}{}",
             src, end, what, n, pos, ctx.empty() ? "" : " in ", ctx);
  }
  uint8_t u8(const char* what) {
    need(1, what);
    return data[pos++];
  }
  uint32_t u32(const char* what) {
    need(4, what);
    const uint32_t v = get_u32(data + pos);
    pos += 4;
    return v;
  }
  uint64_t u64(const char* what) {
    need(8, what);
    const uint64_t v = get_u64(data + pos);
    pos += 8;
    return v;
  }
  const uint8_t* take(uint64_t n, const char* what) {
    need(n, what);
    const uint8_t* p = data + pos;
    pos += static_cast<size_t>(n);
    return p;
  }
};

// Strict UTF-8: no overlong forms, no surrogates, nothing above U+10FFFF.
bool valid_utf8(const std::string& s) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  size_t i = 0;
  while (i < n) {
    const unsigned c = p[i];
    size_t len;
    uint32_t cp;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xE0) == 0xC0) {
      len = 2, cp = c & 0x1F;
    } else if ((c & 0xF0) == 0xE0) {
      len = 3, cp = c & 0x0F;
    } else if ((c & 0xF8) == 0xF0) {
      len = 4, cp = c & 0x07;
    } else {
      return false;
    }
    if (n - i < len) return false;
    for (size_t k = 1; k < len; ++k) {
      if ((p[i + k] & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (p[i + k] & 0x3F);
    }
    static const uint32_t kMin[5] = {0, 0, 0x80, 0x800, 0x10000};
    if (cp < kMin[len] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += len;
  }
  return true;
}

// Why `name` cannot be an entry name, or "" when it can.
std::string name_problem(const std::string& name) {
  if (name.empty()) return "an entry name must not be empty";
  if (name.size() > kMaxName) return fmt::format("an entry name is at most {} bytes, got {}", kMaxName, name.size());
  if (name.find('\0') != std::string::npos) return "an entry name must not contain NUL";
  if (!valid_utf8(name)) return "an entry name must be valid UTF-8";
  return "";
}

bool valid_kind(const std::string& k) {
  if (k.empty() || k.size() > kMaxKind) return false;
  for (char c : k)
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '.' || c == '-')) return false;
  return true;
}

// DType <-> file code (fixed numbers, independent of the enum's order).
uint8_t dtype_code(DType d) { return d == DType::F32 ? 1 : d == DType::F64 ? 2 : 3; }

// "FILE: " for messages, or nothing for a checkpoint built in memory.
std::string where(const std::string& source) { return source.empty() ? "" : source + ": "; }

}  // namespace

const char* entry_type_name(EntryType t) {
  switch (t) {
    case EntryType::Tensor:
      return "tensor";
    case EntryType::Text:
      return "text";
    case EntryType::I64:
      return "int64";
    case EntryType::F64:
      return "double";
  }
  return "unknown";
}

uint64_t crc64(const void* data, size_t size, uint64_t crc) {
  static const CrcTables tables;
  const auto& t = tables.t;
  const auto* p = static_cast<const uint8_t*>(data);
  uint64_t c = ~crc;
  while (size >= 8) {
    c ^= get_u64(p);
    c = t[7][c & 0xff] ^ t[6][(c >> 8) & 0xff] ^ t[5][(c >> 16) & 0xff] ^ t[4][(c >> 24) & 0xff] ^
        t[3][(c >> 32) & 0xff] ^ t[2][(c >> 40) & 0xff] ^ t[1][(c >> 48) & 0xff] ^ t[0][c >> 56];
    p += 8;
    size -= 8;
  }
  while (size--) c = t[0][(c ^ *p++) & 0xff] ^ (c >> 8);
  return ~c;
}

// ---- container ---------------------------------------------------------------------------------------

Checkpoint::Checkpoint(std::string kind) : kind_(std::move(kind)) {
  SB_CHECK(valid_kind(kind_), "[checkpoint] the kind must be 1-{} characters of [a-z0-9_.-], got '{}'", kMaxKind,
           kind_);
}

void Checkpoint::require_kind(const std::string& kind) const {
  SB_CHECK(kind_ == kind, "[checkpoint] {}holds a '{}', expected a '{}'", where(source_), kind_, kind);
}

void Checkpoint::add(Entry e) {
  const std::string problem = name_problem(e.name);
  SB_CHECK(problem.empty(), "[checkpoint] {}{}", where(source_), problem);
  SB_CHECK(!has(e.name), "[checkpoint] {}duplicate entry '{}'", where(source_), e.name);
  index_.emplace(e.name, entries_.size());
  entries_.push_back(std::move(e));
}

void Checkpoint::put_tensor(const std::string& name, const Tensor& t) {
  SB_CHECK(t.defined(), "[checkpoint] {}entry '{}': cannot store an undefined tensor", where(source_), name);
  SB_CHECK(t.dim() <= int64_t(kMaxDims), "[checkpoint] {}entry '{}': at most {} dimensions, got {}", where(source_),
           name, kMaxDims, t.describe());
  // detach: a snapshot must not extend the autograd graph; to(CPU) also makes it contiguous.
  Tensor c = t.detach().contiguous();
  if (c.device() != Device::CPU) c = c.to(Device::CPU);
  Entry e;
  e.name = name;
  e.type = EntryType::Tensor;
  e.dtype = c.dtype();
  e.shape = c.shape();
  e.bytes.resize(static_cast<size_t>(c.numel()) * dtype_size(c.dtype()));
  if (!e.bytes.empty()) std::memcpy(e.bytes.data(), c.raw_data(), e.bytes.size());
  add(std::move(e));
}

void Checkpoint::put_text(const std::string& name, std::string text) {
  SB_CHECK(valid_utf8(text), "[checkpoint] {}entry '{}': text must be valid UTF-8", where(source_), name);
  Entry e;
  e.name = name;
  e.type = EntryType::Text;
  e.text = std::move(text);
  add(std::move(e));
}

void Checkpoint::put_i64(const std::string& name, int64_t v) {
  Entry e;
  e.name = name;
  e.type = EntryType::I64;
  e.i64 = v;
  add(std::move(e));
}

void Checkpoint::put_f64(const std::string& name, double v) {
  Entry e;
  e.name = name;
  e.type = EntryType::F64;
  e.f64 = v;
  add(std::move(e));
}

std::vector<std::string> Checkpoint::names() const {
  std::vector<std::string> out;
  out.reserve(entries_.size());
  for (const auto& e : entries_) out.push_back(e.name);
  return out;
}

EntryType Checkpoint::type(const std::string& name) const {
  auto it = index_.find(name);
  SB_CHECK(it != index_.end(), "[checkpoint] {}no entry '{}'", where(source_), name);
  return entries_[it->second].type;
}

const Checkpoint::Entry& Checkpoint::find(const std::string& name, EntryType want) const {
  auto it = index_.find(name);
  SB_CHECK(it != index_.end(), "[checkpoint] {}no entry '{}'", where(source_), name);
  const Entry& e = entries_[it->second];
  auto article = [](EntryType t) { return t == EntryType::I64 ? "an" : "a"; };
  SB_CHECK(e.type == want, "[checkpoint] {}entry '{}' is {} {}, not {} {}", where(source_), name, article(e.type),
           entry_type_name(e.type), article(want), entry_type_name(want));
  return e;
}

Tensor Checkpoint::tensor(const std::string& name) const {
  const Entry& e = find(name, EntryType::Tensor);
  Tensor t = empty(e.shape, e.dtype, Device::CPU);
  if (!e.bytes.empty()) std::memcpy(t.raw_data(), e.bytes.data(), e.bytes.size());
  return t;
}

DType Checkpoint::tensor_dtype(const std::string& name) const { return find(name, EntryType::Tensor).dtype; }
const Shape& Checkpoint::tensor_shape(const std::string& name) const { return find(name, EntryType::Tensor).shape; }
const std::string& Checkpoint::text(const std::string& name) const { return find(name, EntryType::Text).text; }
int64_t Checkpoint::i64(const std::string& name) const { return find(name, EntryType::I64).i64; }
double Checkpoint::f64(const std::string& name) const { return find(name, EntryType::F64).f64; }

// ---- serialisation -----------------------------------------------------------------------------------

std::vector<uint8_t> Checkpoint::to_bytes() const {
  size_t estimate = kMinFile + kind_.size();
  for (const auto& e : entries_) estimate += 32 + e.name.size() + 8 * e.shape.size() + e.bytes.size() + e.text.size();
  Writer w;
  w.out.reserve(estimate);
  w.bytes(kCheckpointMagic, 8);
  w.u32(kCheckpointFormatVersion);
  w.u32(static_cast<uint32_t>(kind_.size()));
  const size_t size_at = w.out.size();
  w.u64(0);  // file size, patched below
  w.bytes(kind_.data(), kind_.size());
  w.u64(entries_.size());
  for (const auto& e : entries_) {
    w.u8(static_cast<uint8_t>(e.type));
    w.u32(static_cast<uint32_t>(e.name.size()));
    w.bytes(e.name.data(), e.name.size());
    switch (e.type) {
      case EntryType::Tensor:
        w.u8(dtype_code(e.dtype));
        w.u32(static_cast<uint32_t>(e.shape.size()));
        for (int64_t d : e.shape) w.u64(static_cast<uint64_t>(d));
        w.u64(e.bytes.size());
        w.bytes(e.bytes.data(), e.bytes.size());
        break;
      case EntryType::Text:
        w.u64(e.text.size());
        w.bytes(e.text.data(), e.text.size());
        break;
      case EntryType::I64:
        w.u64(8);
        w.u64(static_cast<uint64_t>(e.i64));
        break;
      case EntryType::F64: {
        uint64_t bits;
        std::memcpy(&bits, &e.f64, 8);
        w.u64(8);
        w.u64(bits);
        break;
      }
    }
  }
  w.patch_u64(size_at, w.out.size() + 8);
  w.u64(crc64(w.out.data(), w.out.size()));
  return std::move(w.out);
}

Checkpoint Checkpoint::from_bytes(const std::vector<uint8_t>& bytes, const std::string& source) {
  return from_bytes(bytes.data(), bytes.size(), source);
}

Checkpoint Checkpoint::from_bytes(const uint8_t* data, size_t size, const std::string& source) {
  const std::string& src = source;
  // 1. Magic: a short file that starts like one is truncated; anything else is foreign.
  if (size < 8) {
    SB_CHECK(size == 0 || std::memcmp(data, kCheckpointMagic, size) == 0,
             "[checkpoint] {}: not a skelblend model file (bad magic)", src);
    SB_FAIL("[checkpoint] {}: truncated at byte {}: expected the 8-byte magic", src, size);
  }
  SB_CHECK(std::memcmp(data, kCheckpointMagic, 8) == 0, "[checkpoint] {}: not a skelblend model file (bad magic)", src);
  // 2. Version, before anything else: a newer format may lay out the rest (and its checksum) differently.
  SB_CHECK(size >= 12, "[checkpoint] {}: truncated at byte {}: expected the format version (4 bytes) at byte 8", src,
           size);
  const uint32_t version = get_u32(data + 8);
  SB_CHECK(version != 0, "[checkpoint] {}: invalid format version 0", src);
  SB_CHECK(version <= kCheckpointFormatVersion,
           "[checkpoint] {}: written by a newer skelblend: format {}, this build reads up to {}", src, version,
           kCheckpointFormatVersion);
  // 3. Declared size: truncation (or bytes appended) is told apart from corruption.
  SB_CHECK(size >= kFixedHeader, "[checkpoint] {}: truncated at byte {}: expected the {}-byte header", src, size,
           kFixedHeader);
  const uint64_t declared = get_u64(data + 16);
  SB_CHECK(declared >= kMinFile, "[checkpoint] {}: the header declares an impossible file size {}", src, declared);
  SB_CHECK(size >= declared, "[checkpoint] {}: truncated at byte {}: expected {} bytes", src, size, declared);
  SB_CHECK(size == declared, "[checkpoint] {}: {} unexpected bytes after the end of the checkpoint at byte {}", src,
           size - declared, declared);
  // 4. Checksum over everything before it.
  const size_t body = size - 8;
  SB_CHECK(crc64(data, body) == get_u64(data + body), "[checkpoint] {}: checksum mismatch: the file is corrupted", src);

  // 5. Structure. Only a writer bug or a deliberately crafted file gets past the checksum with a bad
  // structure, but the parse is bounds-checked regardless: no length is trusted before it is compared
  // with the bytes that remain.
  Reader r{data, 12, body, src, ""};
  const uint32_t kind_len = r.u32("the kind length");
  r.pos = kFixedHeader;
  SB_CHECK(kind_len >= 1 && kind_len <= kMaxKind, "[checkpoint] {}: kind length {} is outside 1..{}", src, kind_len,
           kMaxKind);
  const uint8_t* kp = r.take(kind_len, "the kind");
  std::string kind(reinterpret_cast<const char*>(kp), kind_len);
  SB_CHECK(valid_kind(kind), "[checkpoint] {}: malformed kind (expected [a-z0-9_.-])", src);
  Checkpoint ck(kind);
  ck.source_ = source;
  ck.file_checksum_ = get_u64(data + body);

  const uint64_t count = r.u64("the entry count");
  SB_CHECK(count <= (r.end - r.pos) / kMinEntry, "[checkpoint] {}: {} entries cannot fit in the {} bytes that remain",
           src, count, r.end - r.pos);
  for (uint64_t i = 0; i < count; ++i) {
    r.ctx = fmt::format("entry {}", i);
    Entry e;
    const uint8_t tag = r.u8("a type tag");
    SB_CHECK(tag >= 1 && tag <= 4, "[checkpoint] {}: entry {} has an unknown type tag {}", src, i, tag);
    e.type = static_cast<EntryType>(tag);
    const uint32_t name_len = r.u32("the name length");
    SB_CHECK(name_len >= 1 && name_len <= kMaxName, "[checkpoint] {}: entry {}: name length {} is outside 1..{}", src,
             i, name_len, kMaxName);
    const uint8_t* np = r.take(name_len, "the name");
    e.name.assign(reinterpret_cast<const char*>(np), name_len);
    const std::string problem = name_problem(e.name);
    SB_CHECK(problem.empty(), "[checkpoint] {}: entry {}: {}", src, i, problem);
    SB_CHECK(!ck.has(e.name), "[checkpoint] {}: entry {}: duplicate entry '{}'", src, i, e.name);
    r.ctx = fmt::format("entry {} ('{}')", i, e.name);

    uint64_t expect_len = 0;  // for fixed-size payloads
    if (e.type == EntryType::Tensor) {
      const uint8_t code = r.u8("the dtype");
      SB_CHECK(code >= 1 && code <= 3, "[checkpoint] {}: entry '{}': unknown dtype code {}", src, e.name, code);
      e.dtype = code == 1 ? DType::F32 : code == 2 ? DType::F64 : DType::I64;
      const uint32_t ndim = r.u32("the dimension count");
      SB_CHECK(ndim <= kMaxDims, "[checkpoint] {}: entry '{}': {} dimensions, at most {}", src, e.name, ndim, kMaxDims);
      r.need(8 * uint64_t(ndim), "the shape");
      uint64_t bounded = 1, numel = 1;
      for (uint32_t d = 0; d < ndim; ++d) {
        const uint64_t v = r.u64("a dimension");
        SB_CHECK(v <= kMaxElements, "[checkpoint] {}: entry '{}': dimension {} is negative or too large ({})", src,
                 e.name, d, static_cast<int64_t>(v));
        const uint64_t m = v == 0 ? 1 : v;
        SB_CHECK(bounded <= kMaxElements / m, "[checkpoint] {}: entry '{}': the shape is too large", src, e.name);
        bounded *= m;
        numel *= v;  // <= bounded, cannot overflow
        e.shape.push_back(static_cast<int64_t>(v));
      }
      expect_len = numel * dtype_size(e.dtype);  // numel < 2^56, element size 8: fits
    } else if (e.type != EntryType::Text) {
      expect_len = 8;
    }
    const uint64_t len = r.u64("the payload length");
    if (e.type != EntryType::Text)
      SB_CHECK(len == expect_len, "[checkpoint] {}: entry '{}': payload is {} bytes, its {} needs {}", src, e.name, len,
               e.type == EntryType::Tensor ? "shape " + shape_str(e.shape) : std::string(entry_type_name(e.type)),
               expect_len);
    // The payload length is checked against what remains before a byte is allocated for it.
    const uint8_t* pp = r.take(len, "the payload");
    switch (e.type) {
      case EntryType::Tensor:
        e.bytes.assign(pp, pp + len);
        break;
      case EntryType::Text:
        e.text.assign(reinterpret_cast<const char*>(pp), static_cast<size_t>(len));
        SB_CHECK(valid_utf8(e.text), "[checkpoint] {}: entry '{}': text is not valid UTF-8", src, e.name);
        break;
      case EntryType::I64:
        e.i64 = static_cast<int64_t>(get_u64(pp));
        break;
      case EntryType::F64: {
        const uint64_t bits = get_u64(pp);
        std::memcpy(&e.f64, &bits, 8);
        break;
      }
    }
    ck.index_.emplace(e.name, ck.entries_.size());
    ck.entries_.push_back(std::move(e));
  }
  r.ctx.clear();
  SB_CHECK(r.pos == r.end, "[checkpoint] {}: {} stray bytes after the last entry", src, r.end - r.pos);
  return ck;
}

void Checkpoint::save(const std::string& path) const { write_file_atomic(path, to_bytes(), "checkpoint"); }

Checkpoint Checkpoint::load(const std::string& path) {
  // Regular files only, never more than a model file may be (io/input_file.h): a FIFO neither blocks nor
  // a device fills memory.
  return from_bytes(read_file_bytes(path, "checkpoint", kMaxModelFileBytes), path);
}

}  // namespace sb::io
