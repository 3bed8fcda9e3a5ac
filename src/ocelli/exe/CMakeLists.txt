# The `ocelli` executable: main.cc plus every *_command.cc here (each registers itself
# and only parses flags; the work is in the libraries).
file(GLOB OCELLI_COMMAND_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_command.cc)
add_executable(ocelli main.cc ${OCELLI_COMMAND_SRCS})
target_compile_options(ocelli PRIVATE ${OCELLI_WARNINGS})
# exe's own headers (command.h, bench.h) through an include root of its own, like a layer's.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/include/exe/ocelli)
file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/include/exe/ocelli/exe SYMBOLIC)
target_include_directories(ocelli PRIVATE ${CMAKE_BINARY_DIR}/include/exe)
target_link_libraries(ocelli PRIVATE ocelli_server ocelli_app ocelli_stream ocelli_bench ocelli_experiment ocelli_surface ocelli_probe
  ocelli_calib ocelli_capture ocelli_cluster ocelli_sim ocelli_io ocelli_camera ocelli_util
  CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
