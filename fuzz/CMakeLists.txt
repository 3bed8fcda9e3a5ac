# libFuzzer targets, one per reader of outside bytes (docs/robustness.md). Built only with
# -DOCELLI_FUZZ=ON -DOCELLI_SANITIZE=address and clang (scripts/fuzz, `make fuzz`); each
# links only the layer whose reader it calls. Seeds: corpus/<name>/ (small valid files).
function(ocelli_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name}_fuzzer ${name}_fuzzer.cc)
  target_link_libraries(${name}_fuzzer PRIVATE ${ARG_DEPS})
  target_include_directories(${name}_fuzzer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_options(${name}_fuzzer PRIVATE ${OCELLI_WARNINGS})
  target_link_options(${name}_fuzzer PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name}_fuzzer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  set_property(GLOBAL APPEND PROPERTY OCELLI_FUZZERS ${name}_fuzzer)
endfunction()

ocelli_add_fuzzer(cluster_message DEPS ocelli_cluster)
ocelli_add_fuzzer(curve_keys DEPS ocelli_cluster)
ocelli_add_fuzzer(stream_frame DEPS ocelli_stream)
ocelli_add_fuzzer(rig_yaml DEPS ocelli_camera)
ocelli_add_fuzzer(scenario_yaml DEPS ocelli_sim)
ocelli_add_fuzzer(recorded_motion DEPS ocelli_sim)
ocelli_add_fuzzer(bodies_yaml DEPS ocelli_bodies)
ocelli_add_fuzzer(correspondences DEPS ocelli_calib)
ocelli_add_fuzzer(csv_tables DEPS ocelli_io)
ocelli_add_fuzzer(c3d DEPS ocelli_io)
ocelli_add_fuzzer(tracker_config DEPS ocelli_app)
ocelli_add_fuzzer(cluster_config DEPS ocelli_app)

get_property(fuzzers GLOBAL PROPERTY OCELLI_FUZZERS)
add_custom_target(fuzzers DEPENDS ${fuzzers})
