ocelli_add_library(NAME capture
  SRCS dir_source.cc sim_source.cc video_source.cc aravis_source.cc recorded_frames.cc recorded_source.cc
  DEPS ocelli_sim ocelli_io ocelli_camera ocelli_util opencv_core opencv_imgcodecs opencv_imgproc
       opencv_videoio PkgConfig::ARAVIS)
ocelli_add_test(NAME capture/capture_test SRCS capture_test.cc DEPS ocelli_capture)
ocelli_add_test(NAME capture/aravis_test SRCS aravis_test.cc DEPS ocelli_capture)
