# Benchmarks (see bench/README.md): built with -DCAMPOS_BUILD_BENCH=ON, run by scripts/bench-detect.
find_package(benchmark REQUIRED)

# Every benchmark program (scripts/test --all builds them; scripts/bench-* run them).
add_custom_target(benchmarks)

add_executable(detect_accuracy detect_accuracy.cpp)
target_link_libraries(detect_accuracy PRIVATE campos::engine opencv_videoio opencv_imgcodecs campos_warnings)

add_executable(detect_speed detect_speed.cpp)
target_link_libraries(detect_speed PRIVATE campos::engine opencv_videoio opencv_imgcodecs benchmark::benchmark campos_warnings)

# The CNN detector on PETS: ms per frame at each input size, persons' P/R/F1, MOT det output.
add_executable(cnn_speed cnn_speed.cpp)
target_link_libraries(cnn_speed PRIVATE campos::engine campos_live opencv_videoio opencv_imgcodecs campos_warnings)

add_executable(track_speed track_speed.cpp)
target_link_libraries(track_speed PRIVATE campos::engine benchmark::benchmark campos_warnings)

# The tracker on given detections, every K-th frame, with motion boxes between (PETS MOT rows).
add_executable(track_detections track_detections.cpp)
target_link_libraries(track_detections PRIVATE campos::engine opencv_videoio campos_warnings)

add_executable(calib_wildtrack calib_wildtrack.cpp)
target_link_libraries(calib_wildtrack PRIVATE campos::engine nlohmann_json::nlohmann_json campos_warnings)

add_executable(calib_vanishing calib_vanishing.cpp)
target_link_libraries(calib_vanishing PRIVATE campos::engine campos_warnings)

add_executable(wildtrack_export wildtrack_export.cpp)
target_link_libraries(wildtrack_export PRIVATE campos::api nlohmann_json::nlohmann_json campos_warnings)

add_executable(sim_render sim_render.cpp)
target_link_libraries(sim_render PRIVATE campos::engine campos_warnings)

add_executable(sim_accuracy sim_accuracy.cpp)
target_link_libraries(sim_accuracy PRIVATE campos::engine opencv_imgcodecs campos_warnings)

# The track store's sustained write rate against SQLite alone (scripts/bench-store).
add_executable(store_bench store_bench.cpp)
target_link_libraries(store_bench PRIVATE campos::server campos_warnings)

# The history benchmark's database: tracks at the demo's density through the track writer
# (scripts/bench-history, bench/history_bench.mjs).
add_executable(history_fill history_fill.cpp)
target_link_libraries(history_fill PRIVATE campos::server campos_warnings)

# The programs that drive the real `campos` binary use the tests' process, HTTP, WebSocket and
# RTSP helpers (tests/CMakeLists.txt: campos_test_support), so they need CAMPOS_BUILD_TESTS.
if(TARGET campos_test_support)
  # The live service end to end (scripts/bench-service): the real `campos` binary, real WebSocket
  # clients.
  add_executable(service_bench service_bench.cpp service_bench_fanout.cpp service_bench_support.cpp)
  target_link_libraries(service_bench PRIVATE
    campos_test_support opencv_core opencv_imgproc opencv_videoio opencv_imgcodecs
    nlohmann_json::nlohmann_json Threads::Threads Boost::headers
    campos_warnings)

  # Fault campaign: the RTSP server under a camera killed and restarted (scripts/fault-rtsp).
  add_executable(fault_rtsp fault_rtsp.cpp)
  target_link_libraries(fault_rtsp PRIVATE
    campos_test_support nlohmann_json::nlohmann_json Threads::Threads campos_warnings)

  # Fault campaign: kill -9 of the service while it ingests and writes (scripts/fault-kill).
  add_executable(fault_kill fault_kill.cpp)
  target_link_libraries(fault_kill PRIVATE
    campos_test_support nlohmann_json::nlohmann_json SQLite::SQLite3 Threads::Threads Boost::headers
    campos_warnings)
endif()

add_dependencies(benchmarks
  detect_accuracy detect_speed cnn_speed track_speed track_detections calib_wildtrack
  calib_vanishing wildtrack_export sim_render sim_accuracy store_bench
  history_fill)
if(TARGET campos_test_support)
  add_dependencies(benchmarks service_bench fault_rtsp fault_kill)
endif()
