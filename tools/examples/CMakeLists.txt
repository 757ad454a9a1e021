# A standalone project built against an installed skelblend (find_package(skelblend)):
#   cmake -S tools/examples -B build-ex -DCMAKE_PREFIX_PATH=/where/it/was/installed && cmake --build build-ex
# blend_example is C only, against the C API (include/skelblend/skelblend.h). Built and run by
# tests/api/test_api_install.cpp.
cmake_minimum_required(VERSION 3.16)
project(skelblend_examples LANGUAGES C)

find_package(skelblend 0.1 REQUIRED)

add_executable(blend_example blend_example.c)
set_target_properties(blend_example PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
target_compile_options(blend_example PRIVATE -Wall -Wextra -Werror)
target_link_libraries(blend_example PRIVATE skelblend::skelblend)
