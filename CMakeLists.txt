# skelblend: a skeleton-aware GAN pyramid for single-shot animation blending (see docs/architecture.md).
cmake_minimum_required(VERSION 3.20)
project(skelblend VERSION 0.1.0 LANGUAGES CXX)

set(SKELBLEND_CUDA "AUTO" CACHE STRING "Build the CUDA backend: AUTO (when nvcc is found), ON or OFF")
set_property(CACHE SKELBLEND_CUDA PROPERTY STRINGS AUTO ON OFF)
option(SKELBLEND_OPENMP "Use OpenMP for the CPU kernels" ON)
option(SKELBLEND_BUILD_TESTS "Build the Catch2 test suite" ON)
option(SKELBLEND_BUILD_BENCH "Build the benchmarks in bench/" OFF)
option(SKELBLEND_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Every static library also goes into the shared libskelblend.so (embedding API, below).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# IEEE semantics are part of the contract (NaN checks, bitwise determinism): no -ffast-math, no -Ofast,
# and no floating-point contraction, so the same expression rounds the same way in every translation unit.
# -fno-math-errno: nothing reads errno, and without it sqrt cannot be vectorised (it changes no result).
set(SKELBLEND_CXX_FLAGS -Wall -Wextra -Wno-unused-parameter -ffp-contract=off -fno-math-errno)
set(CMAKE_CXX_FLAGS_RELEASE "-O2")

# The CLI binary lands at build/skelblend.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

if(SKELBLEND_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
# Model files, maps and sidecars are read with nlohmann-json (io/json.cpp); FBX, glTF 2.0 and Collada clips
# with Assimp (io/scene_reader.cpp). Both are Debian packages that scripts/setup.sh installs (README.md).
find_package(nlohmann_json 3.10 QUIET)
if(NOT nlohmann_json_FOUND)
  message(FATAL_ERROR "skelblend reads JSON with nlohmann-json, which was not found: "
                      "install Debian's nlohmann-json3-dev (bash scripts/setup.sh)")
endif()
find_package(assimp 5.2 QUIET)
if(NOT assimp_FOUND)
  message(FATAL_ERROR "skelblend reads FBX, glTF and Collada with Assimp, which was not found: "
                      "install Debian's libassimp-dev (bash scripts/setup.sh)")
endif()
find_package(Threads REQUIRED)
if(SKELBLEND_OPENMP)
  find_package(OpenMP REQUIRED COMPONENTS CXX)
endif()

# ---- CUDA detection ---------------------------------------------------------------------------
set(SKELBLEND_HAS_CUDA OFF)
if(SKELBLEND_CUDA STREQUAL "ON" OR SKELBLEND_CUDA STREQUAL "AUTO")
  include(CheckLanguage)
  if(NOT CMAKE_CUDA_COMPILER)
    find_program(SKELBLEND_NVCC nvcc HINTS /usr/local/cuda/bin ENV CUDA_HOME PATH_SUFFIXES bin)
    if(SKELBLEND_NVCC)
      set(CMAKE_CUDA_COMPILER ${SKELBLEND_NVCC})
    endif()
  endif()
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    # The GPU in this machine when there is one (so the demo runs on whatever card it finds), else Hopper
    # (H100/H200, the cards the kernels are tuned and measured on); -DCMAKE_CUDA_ARCHITECTURES overrides.
    # Set before enable_language, which would otherwise pick the compiler's default.
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      set(CMAKE_CUDA_ARCHITECTURES 90)
      execute_process(COMMAND nvidia-smi --query-gpu=compute_cap --format=csv,noheader
                      OUTPUT_VARIABLE SKELBLEND_GPU_CC RESULT_VARIABLE SKELBLEND_SMI_RC ERROR_QUIET
                      OUTPUT_STRIP_TRAILING_WHITESPACE)
      if(SKELBLEND_SMI_RC EQUAL 0 AND SKELBLEND_GPU_CC MATCHES "^([0-9]+)\\.([0-9]+)")
        set(CMAKE_CUDA_ARCHITECTURES "${CMAKE_MATCH_1}${CMAKE_MATCH_2}")
      endif()
    endif()
    enable_language(CUDA)
    set(SKELBLEND_HAS_CUDA ON)
  elseif(SKELBLEND_CUDA STREQUAL "ON")
    message(FATAL_ERROR "SKELBLEND_CUDA=ON but no CUDA compiler (nvcc) was found")
  endif()
endif()
if(SKELBLEND_HAS_CUDA)
  set(CMAKE_CUDA_STANDARD 17)
  find_package(CUDAToolkit REQUIRED)
  message(STATUS "skelblend: CUDA backend ON (${CMAKE_CUDA_COMPILER}, sm_${CMAKE_CUDA_ARCHITECTURES})")
else()
  message(STATUS "skelblend: CUDA backend OFF (CPU-only build; CUDA ops throw '[op] has no CUDA build')")
endif()

# Each library globs its own folder, so adding a file needs no edit here.
function(skelblend_library name dir)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  add_library(${name} STATIC ${srcs} ${ARGN})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:${SKELBLEND_CXX_FLAGS}>)
  target_compile_definitions(${name} PUBLIC EIGEN_DONT_PARALLELIZE SKELBLEND_VERSION="${PROJECT_VERSION}")
  target_link_libraries(${name} PUBLIC fmt::fmt Eigen3::Eigen Threads::Threads)
  if(SKELBLEND_OPENMP)
    target_link_libraries(${name} PUBLIC OpenMP::OpenMP_CXX)
  endif()
endfunction()

# kernels: CPU kernels always; CUDA kernels (.cu) or the no-CUDA stub.
file(GLOB_RECURSE SKELBLEND_CPU_KERNELS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/kernels/cpu/*.cpp)
if(SKELBLEND_HAS_CUDA)
  file(GLOB_RECURSE SKELBLEND_CUDA_KERNELS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/kernels/cuda/*.cu)
else()
  # no_cuda.cpp defines every CUDA entry point (kernel twins and runtime, graph and profile entry points)
  # from the lists that declare them (kernels/kernel_list.h), throwing "[op] has no CUDA build".
  set(SKELBLEND_CUDA_KERNELS ${CMAKE_CURRENT_SOURCE_DIR}/kernels/cuda/no_cuda.cpp)
endif()
# SIMD width chosen at run time (kernels/cpu/simd.h): the files listed here are compiled twice more, with
# -DSB_SIMD_ISA=1 (AVX2) and 2 (AVX-512F), each variant in its own namespace (kernels/cpu/simd_target.h
# switches the ISA by pragma after the includes), beside the baseline build of the same file. x86-64 with
# GCC only (the pragma and __builtin_cpu_supports); elsewhere the baseline alone is built.
set(SKELBLEND_SIMD_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/kernels/cpu/skeleton_conv.cpp)
set(SKELBLEND_SIMD_OBJECTS)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(SKELBLEND_SIMD_VARIANTS ON)
  foreach(isa 1 2)
    add_library(skelblend_kernels_isa${isa} OBJECT ${SKELBLEND_SIMD_SOURCES})
    target_include_directories(skelblend_kernels_isa${isa} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_options(skelblend_kernels_isa${isa} PRIVATE ${SKELBLEND_CXX_FLAGS})
    target_compile_definitions(skelblend_kernels_isa${isa} PRIVATE SB_SIMD_ISA=${isa} EIGEN_DONT_PARALLELIZE)
    target_link_libraries(skelblend_kernels_isa${isa} PRIVATE fmt::fmt Eigen3::Eigen)
    if(SKELBLEND_OPENMP)
      target_link_libraries(skelblend_kernels_isa${isa} PRIVATE OpenMP::OpenMP_CXX)
    endif()
    list(APPEND SKELBLEND_SIMD_OBJECTS $<TARGET_OBJECTS:skelblend_kernels_isa${isa}>)
  endforeach()
endif()
add_library(skelblend_kernels STATIC ${SKELBLEND_CPU_KERNELS} ${SKELBLEND_CUDA_KERNELS} ${SKELBLEND_SIMD_OBJECTS})
target_include_directories(skelblend_kernels PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
if(SKELBLEND_SIMD_VARIANTS)  # only the files that name the variants (other files' flags stay as they were)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/kernels/cpu/simd.cpp
                              ${CMAKE_CURRENT_SOURCE_DIR}/kernels/cpu/skeleton_conv_dispatch.cpp
                              PROPERTIES COMPILE_DEFINITIONS SKELBLEND_SIMD_VARIANTS=1)
endif()
target_compile_options(skelblend_kernels PRIVATE $<$<COMPILE_LANGUAGE:CXX>:${SKELBLEND_CXX_FLAGS}>
                                                 $<$<COMPILE_LANGUAGE:CUDA>:--fmad=false -Xcompiler=-Wall --default-stream per-thread>)
target_link_libraries(skelblend_kernels PUBLIC fmt::fmt Eigen3::Eigen Threads::Threads)
target_compile_definitions(skelblend_kernels PUBLIC EIGEN_DONT_PARALLELIZE)
if(SKELBLEND_OPENMP)
  target_link_libraries(skelblend_kernels PUBLIC OpenMP::OpenMP_CXX)
endif()
if(SKELBLEND_HAS_CUDA)
  target_compile_definitions(skelblend_kernels PUBLIC SKELBLEND_HAS_CUDA=1)
  target_link_libraries(skelblend_kernels PUBLIC CUDA::cudart_static)  # the binary runs wherever the driver is
endif()

skelblend_library(skelblend_engine engine)
target_link_libraries(skelblend_engine PUBLIC skelblend_kernels)
skelblend_library(skelblend_io io)
target_link_libraries(skelblend_io PUBLIC skelblend_engine PRIVATE nlohmann_json::nlohmann_json assimp::assimp)
skelblend_library(skelblend_model model)
target_link_libraries(skelblend_model PUBLIC skelblend_io skelblend_engine)

file(GLOB_RECURSE SKELBLEND_TOOL_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/*.cpp)
list(FILTER SKELBLEND_TOOL_SRCS EXCLUDE REGEX "/tools/examples/")  # a standalone project of its own
add_executable(skelblend ${SKELBLEND_TOOL_SRCS})
target_compile_options(skelblend PRIVATE ${SKELBLEND_CXX_FLAGS})
target_link_libraries(skelblend PRIVATE skelblend_model)
# `skelblend view` reads viewer/ (page, program, npm-installed three.js) at run time (docs/viewer.md).
target_compile_definitions(skelblend PRIVATE SKELBLEND_VIEWER_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/viewer")
if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/viewer/node_modules/three/package.json)
  message(STATUS "skelblend: viewer's three.js not installed; `skelblend view` needs: npm ci --prefix viewer")
endif()

if(SKELBLEND_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
  enable_testing()
  file(GLOB_RECURSE SKELBLEND_TEST_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/*.cpp)
  add_executable(skelblend_tests ${SKELBLEND_TEST_SRCS})
  target_compile_options(skelblend_tests PRIVATE ${SKELBLEND_CXX_FLAGS})
  target_include_directories(skelblend_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  target_link_libraries(skelblend_tests PRIVATE skelblend_model Catch2::Catch2)
  target_compile_definitions(skelblend_tests PRIVATE
    SKELBLEND_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}" SKELBLEND_BINARY="$<TARGET_FILE:skelblend>")
  add_dependencies(skelblend_tests skelblend)
  include(Catch)
  catch_discover_tests(skelblend_tests PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=2")
  # tests/blender: the Blender add-on in `blender -b` (docs/blender.md). Without Blender the test reports
  # a skip with the reason (exit 77), or fails under CI=true; a Blender installed after configuring is
  # found at test time.
  find_program(SKELBLEND_BLENDER blender)
  if(NOT SKELBLEND_BLENDER)
    set(SKELBLEND_BLENDER "")
    message(STATUS "skelblend: blender not found; the blender_addon test will skip (apt-get install blender)")
  endif()
  add_test(NAME blender_addon COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/blender/run_test.sh
                                      $<TARGET_FILE:skelblend> "${SKELBLEND_BLENDER}")
  set_tests_properties(blender_addon PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 ENVIRONMENT "OMP_NUM_THREADS=2")
endif()

if(SKELBLEND_BUILD_BENCH)
  file(GLOB SKELBLEND_BENCH_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  foreach(src ${SKELBLEND_BENCH_SRCS})
    get_filename_component(bname ${src} NAME_WE)
    add_executable(${bname} ${src})
    target_compile_options(${bname} PRIVATE ${SKELBLEND_CXX_FLAGS})
    target_link_libraries(${bname} PRIVATE skelblend_model)
    set_target_properties(${bname} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bench)
  endforeach()
endif()

# ---- embedding API: libskelblend.so, headers, CMake package, pkg-config (docs/api.md) -------------
# api/ is the room above model/ (session, output building, the C++ and C entry points); the CLI and the
# tests link it statically, embedders get the shared library with only sb_* and skelblend:: exported.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
skelblend_library(skelblend_api api)
target_include_directories(skelblend_api PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(skelblend_api PUBLIC skelblend_model)
target_link_libraries(skelblend PRIVATE skelblend_api)

set(SKELBLEND_ABI_VERSION 1)  # = SKELBLEND_ABI_VERSION in include/skelblend/skelblend.h: the .so's SONAME
file(GLOB SKELBLEND_API_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/api/*.cpp)
add_library(skelblend_shared SHARED ${SKELBLEND_API_SRCS})
target_compile_options(skelblend_shared PRIVATE ${SKELBLEND_CXX_FLAGS})
target_include_directories(skelblend_shared PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                   $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(skelblend_shared PRIVATE skelblend_model)
set_target_properties(skelblend_shared PROPERTIES
  OUTPUT_NAME skelblend EXPORT_NAME skelblend VERSION ${PROJECT_VERSION} SOVERSION ${SKELBLEND_ABI_VERSION}
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib
  LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/api/skelblend.map)
target_link_options(skelblend_shared PRIVATE -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/api/skelblend.map
                                             -Wl,--no-undefined)

install(TARGETS skelblend RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS skelblend_shared EXPORT skelblendTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/include/skelblend DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT skelblendTargets NAMESPACE skelblend:: FILE skelblendTargets.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/skelblend)
configure_package_config_file(${CMAKE_CURRENT_SOURCE_DIR}/api/cmake/skelblendConfig.cmake.in
  ${CMAKE_BINARY_DIR}/skelblendConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/skelblend)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/skelblendConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/skelblendConfig.cmake ${CMAKE_BINARY_DIR}/skelblendConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/skelblend)
# The prefix relative to the .pc file, so an install with `cmake --install --prefix P` finds itself.
file(RELATIVE_PATH SKELBLEND_PC_PREFIX /p/${CMAKE_INSTALL_LIBDIR}/pkgconfig /p)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/api/cmake/skelblend.pc.in ${CMAKE_BINARY_DIR}/skelblend.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/skelblend.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)

if(SKELBLEND_BUILD_TESTS)
  # tests/api: the C and C++ API in-process, and an install + build of tools/examples against the package.
  target_link_libraries(skelblend_tests PRIVATE skelblend_api)
  add_dependencies(skelblend_tests skelblend_shared)
  target_compile_definitions(skelblend_tests PRIVATE SKELBLEND_BUILD_DIR="${CMAKE_BINARY_DIR}"
                             SKELBLEND_CMAKE="${CMAKE_COMMAND}" SKELBLEND_CMAKE_GENERATOR="${CMAKE_GENERATOR}")
endif()
if(SKELBLEND_BUILD_BENCH)
  target_link_libraries(bench_api PRIVATE skelblend_api)  # bench/bench_api.cpp: the embedding API's speed
  target_link_libraries(bench_bvh_parse PRIVATE assimp::assimp)  # writes the scene files it times
endif()
