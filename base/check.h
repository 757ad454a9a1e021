// The check macros of skelblend: SB_CHECK(cond, "[op] expected {}, got {}", a, b) and SB_FAIL(...) throw
// sb::Error (base/error.h) with a fmt-formatted message; message() keeps the user-facing one-liner.
#pragma once
#include <fmt/format.h>

#include "base/error.h"

// SB_CHECK(cond, "[op] expected {}, got {}", a, b): throws sb::Error unless cond holds.
#define SB_CHECK(cond, ...)                                     \
  do {                                                          \
    if (!(cond)) ::sb::throw_error(::fmt::format(__VA_ARGS__)); \
  } while (0)
#define SB_FAIL(...) ::sb::throw_error(::fmt::format(__VA_ARGS__))
