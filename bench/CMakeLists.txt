# Benchmarks (see bench/README.md): built with -DCAMPOS_BUILD_BENCH=ON, run by scripts/bench-detect.
find_package(benchmark REQUIRED)

add_executable(detect_accuracy detect_accuracy.cpp)
target_link_libraries(detect_accuracy PRIVATE campos::engine campos_warnings)

add_executable(detect_speed detect_speed.cpp)
target_link_libraries(detect_speed PRIVATE campos::engine benchmark::benchmark campos_warnings)

add_executable(track_speed track_speed.cpp)
target_link_libraries(track_speed PRIVATE campos::engine benchmark::benchmark campos_warnings)

add_executable(calib_wildtrack calib_wildtrack.cpp)
target_link_libraries(calib_wildtrack PRIVATE campos::engine nlohmann_json::nlohmann_json campos_warnings)

add_executable(calib_vanishing calib_vanishing.cpp)
target_link_libraries(calib_vanishing PRIVATE campos::engine campos_warnings)

add_executable(wildtrack_export wildtrack_export.cpp)
target_link_libraries(wildtrack_export PRIVATE campos::api nlohmann_json::nlohmann_json campos_warnings)

add_executable(sim_render sim_render.cpp)
target_link_libraries(sim_render PRIVATE campos::engine campos_warnings)

add_executable(sim_accuracy sim_accuracy.cpp)
target_link_libraries(sim_accuracy PRIVATE campos::engine campos_warnings)

# The live service end to end (scripts/bench-service): runs the real `campos` binary, with the
# tests' process, HTTP and WebSocket helpers.
add_executable(service_bench
  service_bench.cpp
  ${PROJECT_SOURCE_DIR}/tests/support/campos_process.cpp
  ${PROJECT_SOURCE_DIR}/tests/support/http_client.cpp
  ${PROJECT_SOURCE_DIR}/tests/support/ws_client.cpp
)
target_link_libraries(service_bench PRIVATE
  ${OpenCV_LIBS} nlohmann_json::nlohmann_json Threads::Threads Boost::headers campos_warnings)
target_include_directories(service_bench PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(service_bench PRIVATE CAMPOS_BINARY="$<TARGET_FILE:campos>")
add_dependencies(service_bench campos)

# The track store's sustained write rate against SQLite alone (scripts/bench-store).
add_executable(store_bench store_bench.cpp)
target_link_libraries(store_bench PRIVATE campos::server campos_warnings)

# Fault campaign: the RTSP server under a camera killed and restarted (scripts/fault-rtsp).
# It needs the tests' RTSP server (CAMPOS_BUILD_TESTS).
if(TARGET rtsp_server)
  add_executable(fault_rtsp
    fault_rtsp.cpp
    ${PROJECT_SOURCE_DIR}/tests/support/campos_process.cpp
    ${PROJECT_SOURCE_DIR}/tests/support/http_client.cpp
    ${PROJECT_SOURCE_DIR}/tests/support/rtsp_fixture.cpp
  )
  target_link_libraries(fault_rtsp PRIVATE nlohmann_json::nlohmann_json Threads::Threads campos_warnings)
  target_include_directories(fault_rtsp PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(fault_rtsp PRIVATE CAMPOS_BINARY="$<TARGET_FILE:campos>"
                                                CAMPOS_RTSP_SERVER="$<TARGET_FILE:rtsp_server>")
  add_dependencies(fault_rtsp campos rtsp_server)
endif()

# Fault campaign: kill -9 of the service while it ingests and writes (scripts/fault-kill).
add_executable(fault_kill
  fault_kill.cpp
  ${PROJECT_SOURCE_DIR}/tests/support/campos_process.cpp
  ${PROJECT_SOURCE_DIR}/tests/support/ws_client.cpp
)
target_link_libraries(fault_kill PRIVATE
  nlohmann_json::nlohmann_json SQLite::SQLite3 Threads::Threads Boost::headers campos_warnings)
target_include_directories(fault_kill PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(fault_kill PRIVATE CAMPOS_BINARY="$<TARGET_FILE:campos>")
add_dependencies(fault_kill campos)
