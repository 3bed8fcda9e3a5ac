# The control app's server: HTTP + WebSocket (Boost.Beast, header-only), recordings, and,
# with the cluster and calibration layers, the backend over the cluster's main
# (main_backend.h) with calibration from the page.
find_package(Boost 1.74 REQUIRED)
set(OCELLI_SERVER_SRCS control_server.cc recorder.cc)
set(OCELLI_SERVER_DEPS ocelli_util ocelli_io Boost::headers Threads::Threads
    nlohmann_json::nlohmann_json)
set(OCELLI_SERVER_HAVE_MAIN OFF)
if(TARGET ocelli_cluster AND TARGET ocelli_calib AND TARGET ocelli_pipeline AND TARGET ocelli_sim)
  set(OCELLI_SERVER_HAVE_MAIN ON)
  list(APPEND OCELLI_SERVER_SRCS main_backend.cc calibration_session.cc control_app.cc)
  list(APPEND OCELLI_SERVER_DEPS ocelli_cluster ocelli_calib ocelli_sim ocelli_camera
       ocelli_pipeline)
endif()
ocelli_add_library(NAME server SRCS ${OCELLI_SERVER_SRCS} DEPS ${OCELLI_SERVER_DEPS})
if(OCELLI_SERVER_HAVE_MAIN)
  # `ocelli main` and `ocelli demo` serve the control app only then.
  target_compile_definitions(ocelli_server PUBLIC OCELLI_HAVE_CONTROL_SERVER=1)
  ocelli_add_test(NAME server/main_backend_test SRCS main_backend_test.cc DEPS ocelli_server)
endif()
ocelli_add_test(NAME server/control_server_test SRCS control_server_test.cc DEPS ocelli_server)
ocelli_add_test(NAME server/recorder_test SRCS recorder_test.cc DEPS ocelli_server)
