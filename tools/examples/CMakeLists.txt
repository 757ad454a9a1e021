# A standalone project built against an installed skelblend (find_package(skelblend)):
#   cmake -S tools/examples -B build-ex -DCMAKE_PREFIX_PATH=/where/it/was/installed && cmake --build build-ex
# blend_example (one blend) and train_example (a quick training, then a blend with it) are C only, against
# the C API (include/skelblend/skelblend.h). Built and run by tests/api/test_api_install.cpp.
cmake_minimum_required(VERSION 3.16)
project(skelblend_examples LANGUAGES C)

find_package(skelblend 0.1 REQUIRED)

foreach(example blend_example train_example)
  add_executable(${example} ${example}.c)
  set_target_properties(${example} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
  target_compile_options(${example} PRIVATE -Wall -Wextra -Werror)
  target_link_libraries(${example} PRIVATE skelblend::skelblend)
endforeach()
