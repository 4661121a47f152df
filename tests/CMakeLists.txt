find_package(GTest REQUIRED)
include(GoogleTest)

# Unit tests: one binary per layer, sources listed by name.
add_executable(engine_tests
  engine/calib/camera_model_test.cpp
  engine/calib/chessboard_test.cpp
  engine/calib/import_test.cpp
  engine/calib/points_solver_test.cpp
  engine/calib/quality_test.cpp
  engine/calib/vanishing_test.cpp
  engine/detect/detector_test.cpp
  engine/detect/shadow_test.cpp
  engine/detect/vibe_test.cpp
  engine/eval/detection_metrics_test.cpp
  engine/eval/ground_metrics_test.cpp
  engine/eval/mot_metrics_test.cpp
  engine/fuse/reporting_test.cpp
  engine/fuse/world_tracker_test.cpp
  engine/pipeline/camera_pipeline_test.cpp
  engine/position/ground_positioner_test.cpp
  engine/sim/live_scene_test.cpp
  engine/sim/renderer_test.cpp
  engine/sim/scene_test.cpp
  engine/sim/world_test.cpp
  engine/status_test.cpp
  engine/track/tracker_test.cpp
)
target_link_libraries(engine_tests PRIVATE campos::engine GTest::gmock_main campos_warnings)
target_include_directories(engine_tests PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(engine_tests PRIVATE CAMPOS_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
gtest_discover_tests(engine_tests DISCOVERY_TIMEOUT 60)

add_executable(api_tests
  api/api_test.cpp
  api/calibration_json_test.cpp
  api/calibration_resource_test.cpp
  api/camera_test.cpp
  api/live_resource_test.cpp
  api/stream_messages_test.cpp
  api/tracks_resource_test.cpp
)
target_link_libraries(api_tests PRIVATE campos::api GTest::gmock_main campos_warnings)
gtest_discover_tests(api_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES)

add_executable(server_tests
  server/calibration_store_test.cpp
  server/camera_store_test.cpp
  server/config_test.cpp
  server/health_command_test.cpp
  server/ingest/camera_capture_test.cpp
  server/ingest/frame_source_test.cpp
  server/ingest/rtsp_capture_test.cpp
  server/ingest/source_url_test.cpp
  server/live_service_test.cpp
  server/migrations_test.cpp
  server/rate_limiter_test.cpp
  server/stream_hub_test.cpp
  support/ws_client.cpp
  server/track_store_test.cpp
  server/track_writer_test.cpp
)
# Beast is header-only: every file that includes it must see the same configuration as
# campos_server's, or the linker mixes two versions of its templates (an ODR violation).
set_source_files_properties(support/ws_client.cpp PROPERTIES
  COMPILE_DEFINITIONS "BOOST_BEAST_USE_STD_STRING_VIEW;BOOST_ASIO_NO_DEPRECATED")
target_link_libraries(server_tests PRIVATE campos::server GTest::gmock_main campos_warnings)
gtest_discover_tests(server_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS threaded)

# A real RTSP server (gst-rtsp-server, in C) for the ingestion tests: tests/support/rtsp_server.c,
# run by tests/support/rtsp_fixture.cpp.
enable_language(C)
find_package(PkgConfig REQUIRED)
pkg_check_modules(GST_RTSP REQUIRED IMPORTED_TARGET gstreamer-rtsp-server-1.0)
add_executable(rtsp_server support/rtsp_server.c)
target_link_libraries(rtsp_server PRIVATE PkgConfig::GST_RTSP)
target_compile_options(rtsp_server PRIVATE -Wall -Wextra -Werror)
# The fixture stands in for a camera; it is not campos's code under test, so it is built without
# the sanitizers (CAMPOS_SANITIZE) in every build. Under ThreadSanitizer the instrumented server,
# its GStreamer threads uninstrumented, stalled when killed and started again under a camera.
if(CAMPOS_SANITIZE)
  target_compile_options(rtsp_server PRIVATE -fno-sanitize=all)
  target_link_options(rtsp_server PRIVATE -fno-sanitize=all)
endif()
target_sources(server_tests PRIVATE support/rtsp_fixture.cpp)
target_compile_definitions(server_tests PRIVATE CAMPOS_RTSP_SERVER="$<TARGET_FILE:rtsp_server>")
add_dependencies(server_tests rtsp_server)

# Integration tests: the real binary, real sockets, a real SQLite file.
add_executable(integration_tests
  integration/calibrate_command_test.cpp
  integration/detect_command_test.cpp
  integration/eval_command_test.cpp
  integration/fuse_command_test.cpp
  integration/live_test.cpp
  integration/serve_test.cpp
  integration/simulate_command_test.cpp
  integration/track_command_test.cpp
  support/campos_process.cpp
  support/http_client.cpp
  support/rtsp_fixture.cpp
  support/ws_client.cpp
)
target_link_libraries(integration_tests PRIVATE
  ${OpenCV_LIBS} nlohmann_json::nlohmann_json SQLite::SQLite3 Threads::Threads Boost::headers GTest::gmock_main campos_warnings)
target_include_directories(integration_tests PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(integration_tests PRIVATE CAMPOS_BINARY="$<TARGET_FILE:campos>"
                                                     CAMPOS_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
target_compile_definitions(integration_tests PRIVATE CAMPOS_RTSP_SERVER="$<TARGET_FILE:rtsp_server>")
add_dependencies(integration_tests campos rtsp_server)
gtest_discover_tests(integration_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "integration;threaded" TIMEOUT 300)

find_program(CAMPOS_NODE node REQUIRED)
# The dashboard end to end: headless Chromium against the real binary (tests/web). Not in the
# sanitizer builds: it tests the browser side, and the server's code runs there in the other tests.
if(CAMPOS_BUILD_WEB AND NOT CAMPOS_SANITIZE)
  add_test(NAME web.dashboard
           COMMAND ${CAMPOS_NODE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/web/dashboard.test.mjs)
  set_tests_properties(web.dashboard PROPERTIES
    LABELS "integration;web"
    TIMEOUT 900
    ENVIRONMENT "CAMPOS_BIN=$<TARGET_FILE:campos>;CAMPOS_WEB_ARTIFACTS=${CMAKE_BINARY_DIR}/web-artifacts;CAMPOS_NODE_MODULES=${PROJECT_SOURCE_DIR}/web/node_modules")
endif()

# The Dockerfile lint (npm's dockerfile-utils and the image's own rules: docker/lint.mjs), and
# proof that it reports each kind of problem. docker/test.sh builds and runs the image.
add_test(NAME docker.lint COMMAND ${CAMPOS_NODE} ${PROJECT_SOURCE_DIR}/docker/lint.mjs)
add_test(NAME docker.lint_reports_problems
         COMMAND ${CAMPOS_NODE} ${PROJECT_SOURCE_DIR}/docker/lint.mjs
                 ${CMAKE_CURRENT_SOURCE_DIR}/data/docker/bad.Dockerfile)
set_tests_properties(docker.lint_reports_problems PROPERTIES
  PASS_REGULAR_EXPRESSION "bad.Dockerfile:1: a \"# syntax=\" line.*bad.Dockerfile:3: the final image has no HEALTHCHECK.*docker lint: 10 problem")

# Checks on the tree itself.
add_test(NAME check.format COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-format)
add_test(NAME check.layers COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-layers ${PROJECT_SOURCE_DIR})
add_test(NAME check.layers_catches_violations
         COMMAND ${PROJECT_SOURCE_DIR}/tests/scripts/check_layers_test.sh ${PROJECT_SOURCE_DIR}/scripts/check-layers)
