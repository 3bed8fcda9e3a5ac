# ocelli_server: the control app's server: HTTP + WebSocket (Boost.Beast, header-only),
# the backend over the cluster's main (main_backend.h), recordings, calibration from the
# page (calibration_session.h), and the whole started from `ocelli main` / `ocelli demo`
# (control_app.h). The page itself is web/.
find_package(Boost 1.74 REQUIRED)
ocelli_add_library(NAME server
  SRCS control_server.cc recorder.cc main_backend.cc calibration_session.cc control_app.cc
  DEPS ocelli_app ocelli_cluster ocelli_calib ocelli_pipeline ocelli_detect ocelli_sim
       ocelli_camera ocelli_io ocelli_util Boost::headers Threads::Threads
       nlohmann_json::nlohmann_json)
ocelli_add_test(NAME server/control_server_test SRCS control_server_test.cc DEPS ocelli_server)
ocelli_add_test(NAME server/recorder_test SRCS recorder_test.cc DEPS ocelli_server)
ocelli_add_test(NAME server/main_backend_test SRCS main_backend_test.cc DEPS ocelli_server)
