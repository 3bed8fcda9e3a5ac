ocelli_add_library(NAME io
  SRCS csv_tables.cc trc_writer.cc c3d.cc track_files.cc body_files.cc frame_folder.cc
       yaml_reader.cc
  DEPS ocelli_util Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json)
ocelli_add_test(NAME io/io_test SRCS io_test.cc DEPS ocelli_io)
