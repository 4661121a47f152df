# campos::api: REST resources, validation, JSON mapping, the error model and OpenAPI.
# May depend on engine/ and nlohmann-json; never on sockets, threads, SQLite or Beast.
add_library(campos_api
  api.cpp
  audit.cpp
  audit_resource.cpp
  auth.cpp
  calibration_json.cpp
  calibration_resource.cpp
  camera.cpp
  cameras_resource.cpp
  correspondence_json.cpp
  health_resource.cpp
  http.cpp
  live_resource.cpp
  openapi.cpp
  problem.cpp
  router.cpp
  scene_json.cpp
  site.cpp
  site_resource.cpp
  source_url.cpp
  stream_messages.cpp
  track_query.cpp
  tracks_resource.cpp
  vanishing_json.cpp
)
add_library(campos::api ALIAS campos_api)
# libFuzzer's coverage (the asan preset): every fuzz target runs the API.
target_compile_options(campos_api PRIVATE ${CAMPOS_FUZZ_COVERAGE})
target_link_libraries(campos_api
  PUBLIC campos::engine nlohmann_json::nlohmann_json
  PRIVATE campos_warnings)
