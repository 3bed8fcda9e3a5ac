# OCELLI_SANITIZE and OCELLI_FUZZ (top-level CMakeLists.txt): flags for every target of
# the build, set before any is defined. System libraries (OpenCV, yaml-cpp, protobuf,
# ZeroMQ) stay uninstrumented: ASan still sees their heap through its malloc, TSan does
# not see their own synchronisation (docs/robustness.md lists what that means). Tests are
# also built with OCELLI_SANITIZED (cmake/OcelliHelpers.cmake) to size their problems.
if(OCELLI_SANITIZE STREQUAL "address")
  # -fno-sanitize-recover: UBSan aborts on its first report instead of printing and
  # going on, so ctest sees the failure.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
elseif(OCELLI_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(NOT OCELLI_SANITIZE STREQUAL "")
  message(FATAL_ERROR "OCELLI_SANITIZE: '${OCELLI_SANITIZE}' is none of '', address, thread")
endif()
if(NOT OCELLI_SANITIZE STREQUAL "")
  # File:line in the reports at a fraction of full debug information's compile time.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    add_compile_options(-gline-tables-only)
  else()
    add_compile_options(-g1)
  endif()
endif()

if(OCELLI_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "OCELLI_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
  endif()
  if(NOT OCELLI_SANITIZE STREQUAL "address")
    message(FATAL_ERROR "OCELLI_FUZZ needs -DOCELLI_SANITIZE=address (a fuzzer without "
                        "ASan misses the overflows it is for)")
  endif()
  # Coverage for the fuzzers' guidance in every library; the fuzz targets add
  # -fsanitize=fuzzer (libFuzzer's main) when they link (fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
