# ocelli_add_library(NAME <layer> [SRCS a.cc b.cc] DEPS ocelli_util Eigen3::Eigen ...)
#   Defines the library ocelli_<layer> (static; header-only without SRCS). Its headers
#   are included as "ocelli/<layer>/x.h" through an include root of its own
#   (build/include/<layer>), which its users get only by linking it: a layer that
#   includes a header of a library it does not link fails to compile.
# ocelli_add_test(NAME <layer>/foo_test SRCS foo_test.cc DEPS ocelli_<layer> ...)
#   Defines a GoogleTest executable registered in ctest as <layer>/foo_test.

# -Wno-restrict: GCC 12 reports false positives inside std::string at -O3 (GCC bug 105329);
# clang (the sanitized and fuzz builds) has no such warning.
set(OCELLI_WARNINGS -Wall -Wextra -Wno-unused-parameter -Wno-missing-field-initializers)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  list(APPEND OCELLI_WARNINGS -Wno-restrict)
endif()
if(OCELLI_WERROR)
  list(APPEND OCELLI_WARNINGS -Werror)
endif()

function(ocelli_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;DEPS" ${ARGN})
  set(root ${CMAKE_BINARY_DIR}/include/${ARG_NAME})
  file(MAKE_DIRECTORY ${root}/ocelli)
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR} ${root}/ocelli/${ARG_NAME} SYMBOLIC)
  if(ARG_SRCS)
    add_library(ocelli_${ARG_NAME} STATIC ${ARG_SRCS})
    target_link_libraries(ocelli_${ARG_NAME} PUBLIC ${ARG_DEPS})
    target_compile_options(ocelli_${ARG_NAME} PRIVATE ${OCELLI_WARNINGS})
    target_include_directories(ocelli_${ARG_NAME} PUBLIC ${root})
  else()
    add_library(ocelli_${ARG_NAME} INTERFACE)
    target_link_libraries(ocelli_${ARG_NAME} INTERFACE ${ARG_DEPS})
    target_include_directories(ocelli_${ARG_NAME} INTERFACE ${root})
  endif()
endfunction()

function(ocelli_add_test)
  if(NOT OCELLI_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "NAME" "SRCS;DEPS" ${ARGN})
  string(REPLACE "/" "_" target ${ARG_NAME})
  add_executable(${target} ${ARG_SRCS})
  target_link_libraries(${target} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_compile_options(${target} PRIVATE ${OCELLI_WARNINGS})
  target_compile_definitions(${target} PRIVATE
    OCELLI_TEST_DATA_DIR="${OCELLI_TEST_DATA_DIR}"
    OCELLI_SOURCE_DIR="${OCELLI_SOURCE_DIR}")
  # Under a sanitizer (5-20x slower) a test may give itself a smaller problem; tests
  # only, so the engine's objects are the same with or without it.
  if(NOT OCELLI_SANITIZE STREQUAL "")
    target_compile_definitions(${target} PRIVATE OCELLI_SANITIZED=1)
  endif()
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  # Tests run in an empty folder of their own, not in the build or source tree: a test
  # that found its data through the working directory would pass only by luck.
  file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/test-cwd)
  add_test(NAME ${ARG_NAME} COMMAND ${target} WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/test-cwd)
endfunction()
