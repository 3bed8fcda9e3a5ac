# The cluster: wire messages, CURVE security, transport, frame-set assembly, and the
# node and main roles. The pipeline adapters (pipeline_cameras.*) are built when the
# pipeline layer exists.
set(OCELLI_CLUSTER_SRCS messages.cc security.cc transport.cc assembler.cc node.cc main_node.cc)
set(OCELLI_CLUSTER_DEPS ocelli_proto ocelli_util PkgConfig::ZMQ nlohmann_json::nlohmann_json
    opencv_core opencv_imgproc opencv_imgcodecs yaml-cpp Eigen3::Eigen)
ocelli_add_library(NAME cluster SRCS ${OCELLI_CLUSTER_SRCS} DEPS ${OCELLI_CLUSTER_DEPS})

ocelli_add_test(NAME cluster/messages_test SRCS messages_test.cc DEPS ocelli_cluster)
ocelli_add_test(NAME cluster/assembler_test SRCS assembler_test.cc DEPS ocelli_cluster)
ocelli_add_test(NAME cluster/cluster_test SRCS cluster_test.cc DEPS ocelli_cluster)
