# campos::server: server/cli (main and the subcommands), serve.cpp, and the rooms it wires:
# server/http, server/store, server/live; server/log.hpp is shared by all of them.
include(${PROJECT_SOURCE_DIR}/cmake/embed_migrations.cmake)
campos_embed_migrations(
  OUTPUT ${CMAKE_BINARY_DIR}/generated/server/migrations_embedded.cpp
  DIRECTORY ${PROJECT_SOURCE_DIR}/migrations
  FILES
    0001_cameras.sql
    0002_calibrations.sql
    0003_tracks.sql
    0004_camera_options.sql
    0005_site.sql
    0006_tracks_by_end.sql
    0007_audit.sql
    0008_track_class.sql
)

# The dashboard (web/), built with Vite into the build tree, then embedded: the binary serves it at
# / and needs no folder beside it. Without CAMPOS_BUILD_WEB a one-line page says so.
# CAMPOS_WEB_DIST takes a dashboard another build folder has built (scripts/test gives the
# sanitizer builds the release build's, which then need no Node.js and no second Vite build).
set(CAMPOS_WEB_DIST "" CACHE PATH
    "A built dashboard (a Vite output folder with index.html) to embed instead of building web/")
set(web_dist ${CMAKE_BINARY_DIR}/web/dist)
if(CAMPOS_WEB_DIST)
  if(NOT EXISTS ${CAMPOS_WEB_DIST}/index.html)
    message(FATAL_ERROR "CAMPOS_WEB_DIST: ${CAMPOS_WEB_DIST}/index.html does not exist; build the "
                        "dashboard there first (for example the release preset's build/release/web/dist)")
  endif()
  set(web_dist ${CAMPOS_WEB_DIST})
elseif(CAMPOS_BUILD_WEB)
  set(web_dir ${PROJECT_SOURCE_DIR}/web)
  set(web_inputs
    index.html package.json package-lock.json tsconfig.json vite.config.ts
    src/api.ts src/cameras_cache.ts src/classes.ts src/coverage.ts src/geometry.ts src/main.ts src/session.ts src/site.ts
    src/stream.ts src/style.css src/types.ts src/ui.ts src/worldmap.ts
    src/views/calibrate.ts src/views/cameras.ts src/views/history.ts src/views/live.ts
    src/views/site.ts src/views/view.ts src/views/view3d.ts
    src/views/calibrate/draft.ts src/views/calibrate/lines.ts src/views/calibrate/paint.ts
    src/views/calibrate/pair_map.ts src/views/calibrate/points.ts src/views/calibrate/report.ts
    src/views/calibrate/results.ts src/views/calibrate/snapshot.ts src/views/calibrate/snapshot_canvas.ts
    src/views/calibrate/state.ts
    src/views/history/faint_lines.ts src/views/history/heatmap.ts src/views/history/replay.ts
    src/views/history/track_export.ts src/views/history/track_list.ts src/views/history/tracks.ts)
  list(TRANSFORM web_inputs PREPEND ${web_dir}/)
  add_custom_command(
    OUTPUT ${web_dist}/index.html
    COMMAND ${PROJECT_SOURCE_DIR}/scripts/build-web ${web_dist}
    DEPENDS ${web_inputs} ${PROJECT_SOURCE_DIR}/scripts/build-web
    COMMENT "Building the dashboard (web/) with Vite"
    VERBATIM)
else()
  file(WRITE ${web_dist}/index.html
    "<!doctype html><title>campos</title><p>This campos was built without its dashboard "
    "(CAMPOS_BUILD_WEB=OFF). The API is described at <a href=\"/api/v1/openapi.json\">"
    "/api/v1/openapi.json</a>.\n")
endif()
add_custom_command(
  OUTPUT ${CMAKE_BINARY_DIR}/generated/server/web_files.cpp
  COMMAND ${CMAKE_COMMAND} -DDIR=${web_dist} -DOUTPUT=${CMAKE_BINARY_DIR}/generated/server/web_files.cpp
          -DFUNCTION=WebFile -P ${PROJECT_SOURCE_DIR}/cmake/embed_dir.cmake
  DEPENDS ${web_dist}/index.html ${PROJECT_SOURCE_DIR}/cmake/embed_dir.cmake
  COMMENT "Embedding the dashboard"
  VERBATIM)

# The rooms of server/, one library each (docs/architecture.md): a forbidden dependency between
# them fails to link, and scripts/check-layers fails on a forbidden include.
add_library(campos_log log.cpp)
target_link_libraries(campos_log PUBLIC campos::engine campos::api PRIVATE campos_warnings)

# server/store: the SQLite connection and statements, migrations, repositories, track writer,
# backup.
add_library(campos_store
  store/audit_store.cpp
  store/backup.cpp
  store/calibration_store.cpp
  store/camera_store.cpp
  store/migrations.cpp
  store/site_store.cpp
  store/sqlite.cpp
  store/track_store.cpp
  store/track_writer.cpp
  ${CMAKE_BINARY_DIR}/generated/server/migrations_embedded.cpp
)
target_link_libraries(campos_store PUBLIC campos::api campos_log SQLite::SQLite3 Threads::Threads
                                   PRIVATE campos_warnings)

# server/http: the Beast listener, HTTP and WebSocket sessions over TCP or TLS, stream hub,
# limits, origins (CORS, the TLS port's redirect), web assets. TLS is OpenSSL's (Debian's
# libssl-dev, 3.0), inside server/http only: its public header is plain C++.
find_package(OpenSSL 3.0 REQUIRED)
add_library(campos_http
  http/http_server.cpp
  http/origin.cpp
  http/rate_limiter.cpp
  http/stream_hub.cpp
  http/tls_context.cpp
  http/web_assets.cpp
  ${CMAKE_BINARY_DIR}/generated/server/web_files.cpp
)
target_link_libraries(campos_http PUBLIC campos::api campos_log Boost::headers Threads::Threads
                                  PRIVATE OpenSSL::SSL OpenSSL::Crypto campos_warnings)
# Beast/Asio: no deprecated interfaces, and a header-only build.
target_compile_definitions(campos_http PRIVATE BOOST_BEAST_USE_STD_STRING_VIEW BOOST_ASIO_NO_DEPRECATED)

# server/live: ingest, the camera scheduler, the ScanBus, the fusion stage, the sinks' feeding.
# FFmpeg's log callback (ingest/ffmpeg_log.cpp): libavutil, the one OpenCV's FFmpeg backend is
# linked with (Debian's libavutil-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBAVUTIL REQUIRED IMPORTED_TARGET libavutil)
add_library(campos_live
  live/ingest/camera_capture.cpp
  live/ingest/ffmpeg_log.cpp
  live/ingest/frame_source.cpp
  live/ingest/source_check.cpp
  live/ingest/stream_failure.cpp
  live/camera_scheduler.cpp
  live/camera_stage.cpp
  live/capture_stage.cpp
  live/fusion_stage.cpp
  live/live_service.cpp
  live/metrics.cpp
  live/model_file.cpp
  live/scan_bus.cpp
)
# live/ feeds the track writer of store/; the stream reaches http/ only through serve.cpp.
target_link_libraries(campos_live
  PUBLIC campos::api campos_log opencv_videoio opencv_imgcodecs Threads::Threads
         campos_store
  PRIVATE PkgConfig::LIBAVUTIL campos_warnings)

# server/cli and serve.cpp: every subcommand, and `serve` wiring the rooms together. Every
# command parses its flags with CLI11 (cli/flags.hpp; Debian's libcli11-dev, header-only).
find_package(CLI11 CONFIG REQUIRED)
add_library(campos_server
  cli/backup_command.cpp
  cli/calibrate_command.cpp
  cli/calibration_files.cpp
  cli/cli.cpp
  cli/config.cpp
  cli/demo.cpp
  cli/detect_command.cpp
  cli/detector_choice.cpp
  cli/eval_command.cpp
  cli/flags.cpp
  cli/fuse_command.cpp
  cli/health_command.cpp
  cli/offline_io.cpp
  cli/progress.cpp
  cli/simulate_command.cpp
  cli/track_command.cpp
  serve.cpp
)
add_library(campos::server ALIAS campos_server)
target_link_libraries(campos_server
  PUBLIC campos::api campos_store campos_http campos_live opencv_videoio opencv_imgcodecs
         Boost::headers SQLite::SQLite3 Threads::Threads CLI11::CLI11
  PRIVATE OpenSSL::SSL OpenSSL::Crypto campos_warnings)
target_compile_definitions(campos_server PRIVATE BOOST_BEAST_USE_STD_STRING_VIEW BOOST_ASIO_NO_DEPRECATED)
# The embedded files are string literals longer than the 65536 characters the standard asks
# compilers to support; g++ and clang take them, and clang's -Wpedantic says so.
set_source_files_properties(
  ${CMAKE_BINARY_DIR}/generated/server/migrations_embedded.cpp
  ${CMAKE_BINARY_DIR}/generated/server/web_files.cpp
  PROPERTIES COMPILE_OPTIONS -Wno-overlength-strings)

add_executable(campos cli/main.cpp)
target_link_libraries(campos PRIVATE campos::server campos_warnings)
set_target_properties(campos PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
