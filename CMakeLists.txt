cmake_minimum_required(VERSION 3.25)
project(ocelli VERSION 0.1.0 LANGUAGES CXX C)

# ocelli: real-time multi-camera 3-D tracker of spherical markers.
# One CMake library per layer (src/ocelli/<layer>), each linking only to layers below.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(OCELLI_WERROR "Treat warnings as errors" ON)
option(OCELLI_BUILD_TESTS "Build unit tests" ON)
# Sanitized builds (scripts/sanitize, docs/robustness.md), each in a build folder of its
# own: "address" is ASan + UBSan (any report aborts the process, so a test with UB fails),
# "thread" is TSan. The normal build has none.
set(OCELLI_SANITIZE "" CACHE STRING "'' | address (ASan + UBSan) | thread (TSan)")
# The libFuzzer targets of fuzz/ (clang only; with OCELLI_SANITIZE=address). The whole
# engine is then compiled with fuzzer coverage too, so one sanitized build serves both
# the fuzzers and the ASan tests.
option(OCELLI_FUZZ "Build the libFuzzer targets (fuzz/)" OFF)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

include(cmake/FindDependencies.cmake)
include(cmake/Sanitizers.cmake)
include(cmake/OcelliHelpers.cmake)

if(OCELLI_BUILD_TESTS)
  enable_testing()
endif()

# Published data the tests read: inside the repository only (tests/data/<dataset>/SOURCE.md).
set(OCELLI_TEST_DATA_DIR "${CMAKE_SOURCE_DIR}/tests/data")
set(OCELLI_SOURCE_DIR "${CMAKE_SOURCE_DIR}")

add_subdirectory(proto)

# Layers, bottom-up (docs/architecture.md); each links only layers below it, and its
# headers are visible only to what links it (cmake/OcelliHelpers.cmake).
#   engine:       util geometry camera scene io sim detect calib track recon bodies capture
#                 pipeline cluster stream surface experiment
#   applications: app (single-process tracking, the cluster's runs and configs, folder
#                 jobs), server (the control app's HTTP API), bench (the benchmarks),
#                 exe (the `ocelli` command, a thin dispatcher)
set(OCELLI_LAYERS util geometry camera scene io sim detect calib track recon bodies capture
    pipeline cluster stream surface probe experiment app server bench exe)
foreach(layer ${OCELLI_LAYERS})
  if(EXISTS ${CMAKE_SOURCE_DIR}/src/ocelli/${layer}/CMakeLists.txt)
    add_subdirectory(src/ocelli/${layer})
  endif()
endforeach()

add_subdirectory(examples)

# The control app's page (web/: npm + Vite), served by `ocelli main` and `ocelli demo`.
add_subdirectory(web)

if(OCELLI_BUILD_TESTS)
  add_subdirectory(tests)
endif()

if(OCELLI_FUZZ)
  add_subdirectory(fuzz)
endif()
