// Catch2 entry point for the whole suite (tests/* mirror the source folders).
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
// Test names must not contain ';', '[' or ']' (they break CMake's list when ctest registers the cases);
// tests/test_names.cpp checks it.
