find_package(GTest REQUIRED)
include(GoogleTest)

# Unity builds of the test programs: the files of each folder of tests/ compiled as one, so that
# GoogleTest's, OpenCV's and nlohmann-json's templates are compiled once a folder, not once a file
# (the test programs were half of each build's time). A folder's files must therefore not define
# the same name twice in one namespace; a new file recompiles its folder only.
option(CAMPOS_UNITY_TESTS "Compile each folder of the test programs as one file" ON)
function(campos_unity_by_folder target)
  if(NOT CAMPOS_UNITY_TESTS)
    return()
  endif()
  get_target_property(sources ${target} SOURCES)
  foreach(source IN LISTS sources)
    get_filename_component(folder "${source}" DIRECTORY)
    string(MAKE_C_IDENTIFIER "${folder}" group)
    set_source_files_properties(${source} PROPERTIES UNITY_GROUP "${group}")
  endforeach()
  set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
endfunction()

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

# The paths the build knows (the campos binary, the RTSP server, tests/data), compiled into one
# small file: no other file's compilation then depends on where the checkout lies, and the
# compiler cache serves them from one clone to the next.
add_library(campos_test_paths STATIC support/test_paths.cpp)
target_include_directories(campos_test_paths PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(campos_test_paths PRIVATE
  CAMPOS_BINARY="$<TARGET_FILE:campos>"
  CAMPOS_RTSP_SERVER="$<TARGET_FILE:rtsp_server>"
  CAMPOS_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
target_link_libraries(campos_test_paths PRIVATE campos_warnings)

# The helpers that drive real processes and sockets (the campos binary, the RTSP server, HTTP and
# WebSocket clients), compiled once for the tests and the benchmarks that use them.
# test_ca and tls_client: a CA and certificates made with OpenSSL's API, and HTTPS and WSS clients
# that check them (the TLS tests); run_program runs the other programs tests use (openssl, curl).
find_package(OpenSSL 3.0 REQUIRED)
add_library(campos_test_support STATIC
  support/campos_process.cpp
  support/http_client.cpp
  support/loopback.cpp
  support/rtsp_fixture.cpp
  support/run_program.cpp
  support/test_ca.cpp
  support/tls_client.cpp
  support/ws_client.cpp
)
target_link_libraries(campos_test_support
  PUBLIC campos_test_paths Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json Boost::headers OpenSSL::SSL OpenSSL::Crypto campos_warnings)
# Beast is header-only: every file that includes it must see the same configuration as
# campos_server's, or the linker mixes two versions of its templates (an ODR violation). PUBLIC:
# the programs linking these helpers compile their own Beast code the same way.
target_compile_definitions(campos_test_support PUBLIC BOOST_BEAST_USE_STD_STRING_VIEW BOOST_ASIO_NO_DEPRECATED)
# The programs the helpers run are built before anything that links them.
add_dependencies(campos_test_support campos rtsp_server)

# Unit tests: one binary per layer, sources listed by name.
add_executable(engine_tests
  engine/calib/camera_model_test.cpp
  engine/calib/import_test.cpp
  engine/calib/points_solver_test.cpp
  engine/calib/quality_test.cpp
  engine/calib/vanishing_test.cpp
  engine/detect/cnn_detector_test.cpp
  engine/detect/detector_test.cpp
  engine/detect/shadow_test.cpp
  engine/detect/vibe_test.cpp
  engine/eval/detection_metrics_test.cpp
  engine/eval/ground_metrics_test.cpp
  engine/eval/mot_metrics_test.cpp
  engine/fuse/coverage_test.cpp
  engine/fuse/reporting_test.cpp
  engine/fuse/world_tracker_test.cpp
  engine/pipeline/camera_pipeline_test.cpp
  engine/pipeline/frame_detector_test.cpp
  engine/position/ground_positioner_test.cpp
  engine/sim/live_scene_test.cpp
  engine/sim/plan_test.cpp
  engine/sim/renderer_test.cpp
  engine/sim/scene_test.cpp
  engine/sim/world_test.cpp
  engine/sha256_test.cpp
  engine/status_test.cpp
  engine/track/tracker_test.cpp
  engine/track/tracker_detections_test.cpp
)
target_link_libraries(engine_tests PRIVATE campos::engine campos_test_paths GTest::gmock_main campos_warnings)
campos_unity_by_folder(engine_tests)
gtest_discover_tests(engine_tests DISCOVERY_TIMEOUT 60)

# The engine's tests that read images (OpenCV's chessboard photos): apart, since imgcodecs makes
# every test process of its program load some 140 more shared libraries.
add_executable(engine_image_tests engine/calib/chessboard_test.cpp)
target_link_libraries(engine_image_tests PRIVATE
  campos::engine campos_test_paths opencv_imgcodecs GTest::gmock_main campos_warnings)
gtest_discover_tests(engine_image_tests DISCOVERY_TIMEOUT 60)

add_executable(api_tests
  api/api_test.cpp
  api/auth_test.cpp
  api/calibration_json_test.cpp
  api/calibration_resource_test.cpp
  api/camera_door_test.cpp
  api/camera_secrets_test.cpp
  api/camera_test.cpp
  api/http_test.cpp
  api/live_resource_test.cpp
  api/site_resource_test.cpp
  api/source_url_test.cpp
  api/stream_messages_test.cpp
  api/tracks_resource_test.cpp
)
target_link_libraries(api_tests PRIVATE campos::api GTest::gmock_main campos_warnings)
campos_unity_by_folder(api_tests)
gtest_discover_tests(api_tests DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES)

add_executable(server_tests
  server/cli/config_test.cpp
  server/cli/demo_test.cpp
  server/cli/flags_test.cpp
  server/cli/health_command_test.cpp
  server/cli/tls_config_test.cpp
  server/http/mjpeg_test.cpp
  server/http/origin_test.cpp
  server/http/rate_limiter_test.cpp
  server/http/stream_hub_test.cpp
  server/http/tls_server_test.cpp
  server/http/web_assets_test.cpp
  server/live/ingest/camera_capture_test.cpp
  server/live/ingest/ffmpeg_log_test.cpp
  server/live/ingest/frame_source_test.cpp
  server/live/ingest/rtsp_capture_test.cpp
  server/live/ingest/source_check_test.cpp
  server/live/ingest/stream_failure_test.cpp
  server/live/fusion_stage_test.cpp
  server/live/live_service_test.cpp
  server/store/backup_test.cpp
  server/live/metrics_test.cpp
  server/live/model_file_test.cpp
  server/live/scan_bus_test.cpp
  server/store/calibration_store_test.cpp
  server/store/camera_store_test.cpp
  server/store/migrations_test.cpp
  server/store/site_store_test.cpp
  server/store/track_store_test.cpp
  server/store/track_writer_test.cpp
)
# libavutil: ffmpeg_log_test calls av_log as FFmpeg does.
pkg_check_modules(LIBAVUTIL REQUIRED IMPORTED_TARGET libavutil)
target_link_libraries(server_tests PRIVATE
  campos::server campos_test_support PkgConfig::LIBAVUTIL GTest::gmock_main campos_warnings)
campos_unity_by_folder(server_tests)
gtest_discover_tests(server_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS threaded)

# Integration tests: the real binary, real sockets, a real SQLite file.
add_executable(integration_tests
  integration/calibrate_command_test.cpp
  integration/detect_command_test.cpp
  integration/door_test.cpp
  integration/eval_command_test.cpp
  integration/fuse_command_test.cpp
  integration/live_test.cpp
  integration/roles_test.cpp
  integration/secrets_test.cpp
  integration/serve_test.cpp
  integration/simulate_command_test.cpp
  integration/tls_test.cpp
  integration/track_command_test.cpp
)
target_link_libraries(integration_tests PRIVATE
  campos_test_support opencv_core opencv_imgproc opencv_videoio opencv_imgcodecs
  nlohmann_json::nlohmann_json SQLite::SQLite3 Boost::headers
  GTest::gmock_main campos_warnings)
campos_unity_by_folder(integration_tests)
gtest_discover_tests(integration_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 300
                     COST 100)
# COST 100: ctest starts these, the longest, first. Their second label is set below, after the
# discovered tests are defined: gtest_discover_tests passes its properties on as a flat list,
# which splits a list value (LABELS "integration;threaded" became LABELS integration, and the
# integration tests were left out of the ThreadSanitizer stage).
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/integration_labels.cmake
  "if(DEFINED integration_tests_TESTS)\n"
  "  set_tests_properties(\${integration_tests_TESTS} PROPERTIES LABELS \"integration;threaded\")\n"
  "endif()\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/integration_labels.cmake)

# The installed CNN detector on real PETS frames (scripts/setup installs the model; the video is
# fetched once, by the test fixture.pets_video, into build/data/vtest.avi of the checkout): apart
# from integration_tests, which drive the binary, since it calls the engine and server/live
# directly.
add_executable(cnn_integration_tests integration/cnn_pets_test.cpp)
target_link_libraries(cnn_integration_tests PRIVATE
  campos_live campos_test_paths opencv_videoio GTest::gmock_main campos_warnings)
add_test(NAME fixture.pets_video COMMAND ${PROJECT_SOURCE_DIR}/scripts/fetch-vtest)
set_tests_properties(fixture.pets_video PROPERTIES FIXTURES_SETUP pets_video LABELS integration)
gtest_discover_tests(cnn_integration_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS integration TIMEOUT 300 FIXTURES_REQUIRED pets_video)

# What scripts/test builds: every test program (with campos and the RTSP server they run); and
# what the ThreadSanitizer stage runs (the tests labelled threaded).
add_custom_target(campos_threaded_tests DEPENDS server_tests integration_tests)
# cnn_integration_tests: with the integration tests, not the threaded ones (one thread of its own).
add_custom_target(campos_tests DEPENDS engine_tests engine_image_tests api_tests campos_threaded_tests
                                     cnn_integration_tests)

find_program(CAMPOS_NODE node REQUIRED)
# The dashboard end to end: headless Chromium against the real binary (tests/web). Not in the
# sanitizer builds: it tests the browser side, and the server's code runs there in the other tests.
if(CAMPOS_BUILD_WEB AND NOT CAMPOS_SANITIZE)
  # One test a file: tests/web/<name>.test.mjs is web.<name>; support.mjs is what they share.
  file(GLOB web_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/*.test.mjs)
  foreach(web_test IN LISTS web_tests)
    get_filename_component(web_name ${web_test} NAME)
    string(REPLACE ".test.mjs" "" web_name ${web_name})
    add_test(NAME web.${web_name} COMMAND ${CAMPOS_NODE} --test --test-reporter=spec ${web_test})
    set_tests_properties(web.${web_name} PROPERTIES
      LABELS "integration;web"
      TIMEOUT 900
      ENVIRONMENT "CAMPOS_BIN=$<TARGET_FILE:campos>;CAMPOS_WEB_ARTIFACTS=${CMAKE_BINARY_DIR}/web-artifacts;CAMPOS_NODE_MODULES=${PROJECT_SOURCE_DIR}/web/node_modules")
  endforeach()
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

# The thread-safety annotations bite: misuses of a GUARDED_BY member fail clang's -Wthread-safety
# -Werror and correct uses compile. Whatever compiler builds the rest: clang++-14 is the sanitizer
# builds' compiler (scripts/setup installs it).
find_program(CAMPOS_CLANGXX_FOR_CHECKS NAMES clang++-14)
set(campos_static_checks docker.lint docker.lint_reports_problems check.format check.layers
    check.layers_catches_violations)
if(CAMPOS_CLANGXX_FOR_CHECKS)
  add_test(NAME check.thread_safety_catches_misuse
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/scripts/thread_safety_test.sh
                   ${CAMPOS_CLANGXX_FOR_CHECKS} ${PROJECT_SOURCE_DIR})
  list(APPEND campos_static_checks check.thread_safety_catches_misuse)
else()
  message(STATUS "clang++-14 not found: check.thread_safety_catches_misuse is not registered")
endif()

# These read the tree, not a build: the same in every build, so scripts/test runs them in the
# release stage only (ctest -LE static elsewhere).
set_tests_properties(${campos_static_checks} PROPERTIES LABELS static)
