# ocelli_bench: the benchmarks behind `ocelli bench`, each printing its figures beside a
# baseline measured in the same run (a read pass, OpenCV, the papers' algorithms).
ocelli_add_library(NAME bench
  SRCS detect_benchmark.cc render_benchmark.cc associate_benchmark.cc reconstruct_benchmark.cc
       track_benchmark.cc bodies_benchmark.cc
       cluster_benchmark.cc stream_benchmark.cc
  DEPS ocelli_app ocelli_stream ocelli_cluster ocelli_bodies ocelli_recon ocelli_track ocelli_detect ocelli_sim ocelli_camera
       ocelli_util nlohmann_json::nlohmann_json opencv_imgproc)
ocelli_add_test(NAME bench/associate_benchmark_test SRCS associate_benchmark_test.cc
  DEPS ocelli_bench)
ocelli_add_test(NAME bench/reconstruct_benchmark_test SRCS reconstruct_benchmark_test.cc
  DEPS ocelli_bench)
ocelli_add_test(NAME bench/bodies_benchmark_test SRCS bodies_benchmark_test.cc DEPS ocelli_bench)
