# ocelli_stream: the live stream to other programs (docs/stream.md): every frame set's
# markers and bodies as protobuf and JSON over ZeroMQ PUB (CURVE as the cluster), and as
# OSC over UDP (liblo).
ocelli_add_library(NAME stream
  SRCS stream_encoding.cc live_stream.cc stream_client.cc
  DEPS ocelli_cluster ocelli_proto ocelli_scene ocelli_io ocelli_util PkgConfig::ZMQ PkgConfig::LIBLO
       nlohmann_json::nlohmann_json spdlog::spdlog Eigen3::Eigen)

ocelli_add_test(NAME stream/live_stream_test SRCS live_stream_test.cc DEPS ocelli_stream)
