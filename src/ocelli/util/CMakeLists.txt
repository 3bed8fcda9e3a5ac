ocelli_add_library(NAME util
  SRCS string_util.cc process.cc atomic_file.cc input_file.cc
  DEPS Threads::Threads spdlog::spdlog Eigen3::Eigen)
ocelli_add_test(NAME util/util_test SRCS util_test.cc DEPS ocelli_util)
