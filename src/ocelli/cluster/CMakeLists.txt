# The cluster: wire messages, CURVE security, transport, frame-set assembly, the node
# and main roles; with the pipeline layer also the pipeline's stages in those roles,
# config files and running the roles (run.h), and child processes.
set(OCELLI_CLUSTER_SRCS messages.cc security.cc transport.cc assembler.cc node.cc main_node.cc
    process.cc)
# The main's parts (main_node.h wires them): nodes, trigger timing, figures.
list(APPEND OCELLI_CLUSTER_SRCS node_registry.cc trigger_scheduler.cc main_stats.cc)
set(OCELLI_CLUSTER_DEPS ocelli_proto ocelli_util PkgConfig::ZMQ nlohmann_json::nlohmann_json
    opencv_core opencv_imgproc opencv_imgcodecs yaml-cpp Eigen3::Eigen)
if(TARGET ocelli_pipeline AND TARGET ocelli_capture)
  list(APPEND OCELLI_CLUSTER_SRCS pipeline_roles.cc config.cc run.cc benchmark.cc)
  list(APPEND OCELLI_CLUSTER_DEPS ocelli_pipeline ocelli_capture ocelli_sim ocelli_io)
endif()
ocelli_add_library(NAME cluster SRCS ${OCELLI_CLUSTER_SRCS} DEPS ${OCELLI_CLUSTER_DEPS})
if(TARGET ocelli_pipeline AND TARGET ocelli_capture)
  # The node/main/demo commands and the cluster bench are compiled only then.
  target_compile_definitions(ocelli_cluster PUBLIC OCELLI_HAVE_CLUSTER_RUN=1)
endif()

ocelli_add_test(NAME cluster/messages_test SRCS messages_test.cc DEPS ocelli_cluster)
ocelli_add_test(NAME cluster/assembler_test SRCS assembler_test.cc DEPS ocelli_cluster)
ocelli_add_test(NAME cluster/cluster_test SRCS cluster_test.cc DEPS ocelli_cluster)
ocelli_add_test(NAME cluster/node_registry_test SRCS node_registry_test.cc DEPS ocelli_cluster)
ocelli_add_test(NAME cluster/trigger_scheduler_test SRCS trigger_scheduler_test.cc
  DEPS ocelli_cluster)
ocelli_add_test(NAME cluster/main_stats_test SRCS main_stats_test.cc DEPS ocelli_cluster)
if(TARGET ocelli_pipeline AND TARGET ocelli_capture)
  ocelli_add_test(NAME cluster/config_test SRCS config_test.cc DEPS ocelli_cluster ocelli_sim)
endif()
