// Catch2 entry point for the whole suite (tests/* mirror the source folders).
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
