// The fused-paths switch (engine/fusion.h).
#include "engine/fusion.h"

#include <atomic>
#include <cstdlib>
#include <cstring>

namespace sb::ops {

namespace {
std::atomic<int> g_override{-1};  // -1: none, else 0 or 1

bool from_environment() {
  static const bool on = [] {
    const char* v = std::getenv("SKELBLEND_FUSED");
    return !(v && std::strcmp(v, "0") == 0);
  }();
  return on;
}
}  // namespace

bool fused_paths() {
  const int o = g_override.load(std::memory_order_relaxed);
  return o >= 0 ? o == 1 : from_environment();
}

FusedOverride::FusedOverride(bool on) : previous_(g_override.exchange(on ? 1 : 0)) {}

FusedOverride::~FusedOverride() { g_override.store(previous_); }

}  // namespace sb::ops
