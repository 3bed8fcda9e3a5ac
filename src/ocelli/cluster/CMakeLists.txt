# ocelli_cluster: wire messages, CURVE security, transport, frame-set assembly, the node
# and main roles. What a node runs per trigger and what the main runs per frame set
# come in as interfaces (NodeCameras, FrameSetProcessor); app/pipeline_roles.h plugs the
# pipeline's stages into them. The main's parts (main_node.h wires them): nodes
# (node_registry.h), trigger timing (trigger_scheduler.h), figures (main_stats.h).
ocelli_add_library(NAME cluster
  SRCS messages.cc security.cc transport.cc assembler.cc node.cc main_node.cc
       node_registry.cc trigger_scheduler.cc main_stats.cc
  DEPS ocelli_proto ocelli_scene ocelli_util PkgConfig::ZMQ nlohmann_json::nlohmann_json
       opencv_core opencv_imgproc opencv_imgcodecs Eigen3::Eigen)

ocelli_add_test(NAME cluster/messages_test SRCS messages_test.cc DEPS ocelli_cluster)
ocelli_add_test(NAME cluster/assembler_test SRCS assembler_test.cc DEPS ocelli_cluster)
ocelli_add_test(NAME cluster/cluster_test SRCS cluster_test.cc DEPS ocelli_cluster)
ocelli_add_test(NAME cluster/node_registry_test SRCS node_registry_test.cc DEPS ocelli_cluster)
ocelli_add_test(NAME cluster/trigger_scheduler_test SRCS trigger_scheduler_test.cc
  DEPS ocelli_cluster)
ocelli_add_test(NAME cluster/main_stats_test SRCS main_stats_test.cc DEPS ocelli_cluster)
