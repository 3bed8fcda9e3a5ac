# Multi-process and end-to-end tests: they start the `ocelli` binary as child processes
# (nodes, mains) on loopback, and across network namespaces when run as root.
ocelli_add_test(NAME tests/cluster_multiprocess_test SRCS cluster_multiprocess_test.cc
                DEPS ocelli_app)
target_compile_definitions(tests_cluster_multiprocess_test PRIVATE OCELLI_EXE="$<TARGET_FILE:ocelli>")
add_dependencies(tests_cluster_multiprocess_test ocelli)
set_tests_properties(tests/cluster_multiprocess_test PROPERTIES TIMEOUT 300 RESOURCE_LOCK cpu_heavy)
# The control app in a browser (node + Chromium + playwright-core).
add_subdirectory(web)
# The commands on a full disk (a tmpfs the test mounts: root only, skipped otherwise).
ocelli_add_test(NAME tests/full_disk_test SRCS full_disk_test.cc DEPS ocelli_io)
target_compile_definitions(tests_full_disk_test PRIVATE OCELLI_EXE="$<TARGET_FILE:ocelli>")
add_dependencies(tests_full_disk_test ocelli)
# Hostile and careless inputs to the command: named errors, exit 2, nothing written.
ocelli_add_test(NAME tests/hostile_input_test SRCS hostile_input_test.cc DEPS ocelli_camera)
target_compile_definitions(tests_hostile_input_test PRIVATE OCELLI_EXE="$<TARGET_FILE:ocelli>")
add_dependencies(tests_hostile_input_test ocelli)
# The live stream read by separate processes: the Python and C++ examples and oscdump.
ocelli_add_test(NAME tests/stream_demo_test SRCS stream_demo_test.cc DEPS ocelli_io)
target_compile_definitions(tests_stream_demo_test PRIVATE OCELLI_EXE="$<TARGET_FILE:ocelli>"
  OCELLI_STREAM_CLIENT_EXAMPLE="$<TARGET_FILE:stream_client_example>")
add_dependencies(tests_stream_demo_test ocelli stream_client_example)
set_tests_properties(tests/stream_demo_test PROPERTIES TIMEOUT 300 RESOURCE_LOCK cpu_heavy)
# Board, wand and world calibration with the command, against the simulator's truth.
ocelli_add_test(NAME tests/room_calibration_test SRCS room_calibration_test.cc DEPS ocelli_util nlohmann_json::nlohmann_json)
target_compile_definitions(tests_room_calibration_test PRIVATE OCELLI_EXE="$<TARGET_FILE:ocelli>")
add_dependencies(tests_room_calibration_test ocelli)
set_tests_properties(tests/room_calibration_test PROPERTIES TIMEOUT 300 RESOURCE_LOCK cpu_heavy)
# The default sphere centre on lit and retro-reflective balls, with the command.
ocelli_add_test(NAME tests/lit_ball_test SRCS lit_ball_test.cc DEPS ocelli_util nlohmann_json::nlohmann_json)
target_compile_definitions(tests_lit_ball_test PRIVATE OCELLI_EXE="$<TARGET_FILE:ocelli>")
add_dependencies(tests_lit_ball_test ocelli)
set_tests_properties(tests/lit_ball_test PROPERTIES TIMEOUT 300 RESOURCE_LOCK cpu_heavy)
# The stylus probe with the command (docs/probe.md): pivot, touch, fit; refused inputs.
ocelli_add_test(NAME tests/probe_cli_test SRCS probe_cli_test.cc DEPS ocelli_util nlohmann_json::nlohmann_json)
target_compile_definitions(tests_probe_cli_test PRIVATE OCELLI_EXE="$<TARGET_FILE:ocelli>")
add_dependencies(tests_probe_cli_test ocelli)
set_tests_properties(tests/probe_cli_test PROPERTIES TIMEOUT 300 RESOURCE_LOCK cpu_heavy)

# studio-8 rendered and tracked end to end (8 cameras of 1280x1024: rendering dominates).
ocelli_add_test(NAME tests/studio_test SRCS studio_test.cc DEPS ocelli_app)
set_tests_properties(tests/studio_test PROPERTIES TIMEOUT 400 RESOURCE_LOCK cpu_heavy)

# The docs say what the commands do: every ```sh block of README.md and docs/*.md runs as
# written, on the simulator, in a temporary folder per doc (scripts/doc-test says how
# blocks are marked). One test per doc, so a failure names its doc and the docs' blocks
# can be read apart. Docs with commands render and track, so they do not run beside the
# other heavy tests; the others only have their fences checked. What the docs promise is
# the Release build's behaviour: sanitized builds (scripts/sanitize) leave them out, where
# a page's minutes of rendering would take an hour.
find_program(OCELLI_PYTHON3 python3 REQUIRED)
if(OCELLI_SANITIZE STREQUAL "")
  file(GLOB OCELLI_DOCS CONFIGURE_DEPENDS RELATIVE ${CMAKE_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/docs/*.md)
  foreach(doc README.md ${OCELLI_DOCS})
    get_filename_component(doc_name ${doc} NAME_WE)
    add_test(NAME docs/${doc_name}
             COMMAND ${OCELLI_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/doc-test
                     --ocelli $<TARGET_FILE:ocelli> ${CMAKE_SOURCE_DIR}/${doc}
             WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/test-cwd)
    set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${doc})
    file(STRINGS ${CMAKE_SOURCE_DIR}/${doc} doc_commands REGEX "^[ ]*```(sh|bash|shell)")
    if(doc_commands)
      set_tests_properties(docs/${doc_name} PROPERTIES TIMEOUT 600 RESOURCE_LOCK cpu_heavy)
    endif()
  endforeach()
endif()
# The runner itself: a failing block, a missing output, a failing background command are
# caught; unmarked fences and unknown directives refused.
add_test(NAME docs/doc_test_self_test
         COMMAND ${OCELLI_PYTHON3} ${CMAKE_SOURCE_DIR}/scripts/doc-test --self-test
         WORKING_DIRECTORY ${CMAKE_BINARY_DIR}/test-cwd)
