# campos::server: main, config, the HTTP transport (Beast), the SQLite store and migrations,
# logging. May depend on everything below it.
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
)

include(${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake)
# The demo's PETS calibration, carried by the binary.
campos_embed_files(
  OUTPUT ${CMAKE_BINARY_DIR}/generated/server/demo_files.cpp
  FUNCTION DemoFile
  BASE ${PROJECT_SOURCE_DIR}/tests/data/calib/pets2009
  FILES View_001.xml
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
    src/api.ts src/cameras_cache.ts src/coverage.ts src/geometry.ts src/main.ts src/site.ts src/stream.ts
    src/style.css src/types.ts src/ui.ts src/worldmap.ts
    src/views/calibrate.ts src/views/cameras.ts src/views/history.ts src/views/live.ts
    src/views/site.ts src/views/view.ts src/views/view3d.ts)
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

add_library(campos_server
  backup_command.cpp
  calibrate_command.cpp
  calibration_store.cpp
  camera_store.cpp
  cli.cpp
  config.cpp
  demo.cpp
  detect_command.cpp
  eval_command.cpp
  fuse_command.cpp
  health_command.cpp
  http_server.cpp
  rate_limiter.cpp
  site_store.cpp
  ingest/camera_capture.cpp
  ingest/ffmpeg_log.cpp
  ingest/frame_source.cpp
  ingest/source_check.cpp
  ingest/source_url.cpp
  ingest/stream_failure.cpp
  live_service.cpp
  log.cpp
  migrations.cpp
  offline_io.cpp
  progress.cpp
  serve.cpp
  simulate_command.cpp
  sqlite.cpp
  stream_hub.cpp
  track_command.cpp
  track_store.cpp
  track_writer.cpp
  web_assets.cpp
  ${CMAKE_BINARY_DIR}/generated/server/migrations_embedded.cpp
  ${CMAKE_BINARY_DIR}/generated/server/demo_files.cpp
  ${CMAKE_BINARY_DIR}/generated/server/web_files.cpp
)
add_library(campos::server ALIAS campos_server)
# The embedded files are string literals longer than the 65536 characters the standard asks
# compilers to support; g++ and clang take them, and clang's -Wpedantic says so.
set_source_files_properties(
  ${CMAKE_BINARY_DIR}/generated/server/migrations_embedded.cpp
  ${CMAKE_BINARY_DIR}/generated/server/demo_files.cpp
  ${CMAKE_BINARY_DIR}/generated/server/web_files.cpp
  PROPERTIES COMPILE_OPTIONS -Wno-overlength-strings)
# FFmpeg's log callback (ingest/ffmpeg_log.cpp): libavutil, the one OpenCV's FFmpeg backend is
# linked with (Debian's libavutil-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBAVUTIL REQUIRED IMPORTED_TARGET libavutil)
target_link_libraries(campos_server
  PUBLIC campos::api opencv_videoio opencv_imgcodecs Boost::headers SQLite::SQLite3 Threads::Threads
  PRIVATE PkgConfig::LIBAVUTIL campos_warnings)
# Beast/Asio: no deprecated interfaces, and a header-only build.
target_compile_definitions(campos_server PRIVATE BOOST_BEAST_USE_STD_STRING_VIEW BOOST_ASIO_NO_DEPRECATED)

add_executable(campos main.cpp)
target_link_libraries(campos PRIVATE campos::server campos_warnings)
set_target_properties(campos PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
