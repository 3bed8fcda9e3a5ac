# The `ocelli` executable: main.cc plus every *_command.cc here (each registers itself).
file(GLOB OCELLI_COMMAND_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_command.cc)
# `ocelli surface` needs the surface layer (CGAL).
if(NOT TARGET ocelli_surface)
  list(FILTER OCELLI_COMMAND_SRCS EXCLUDE REGEX "surface_command\\.cc$")
endif()
add_executable(ocelli main.cc ${OCELLI_COMMAND_SRCS})
target_compile_options(ocelli PRIVATE ${OCELLI_WARNINGS})
# Link every layer that exists.
foreach(layer ${OCELLI_LAYERS})
  if(TARGET ocelli_${layer})
    target_link_libraries(ocelli PRIVATE ocelli_${layer})
  endif()
endforeach()
target_link_libraries(ocelli PRIVATE CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
