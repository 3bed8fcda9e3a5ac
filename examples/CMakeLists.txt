# Small programs that use ocelli from outside, built with the project so that they keep
# compiling: stream/ reads the live stream (docs/stream.md).
add_executable(stream_client_example stream/stream_client.cc)
target_link_libraries(stream_client_example PRIVATE ocelli_proto PkgConfig::ZMQ)
set_target_properties(stream_client_example PROPERTIES
  OUTPUT_NAME stream-client-example RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
