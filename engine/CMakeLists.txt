# campos::engine: everything that can be computed without a socket, a thread or a file.
# May depend on the C++ standard library, OpenCV and Eigen only (scripts/check-layers enforces it).
add_library(campos_engine
  status.cpp
)
add_library(campos::engine ALIAS campos_engine)
target_include_directories(campos_engine PUBLIC
  ${PROJECT_SOURCE_DIR}
  ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(campos_engine
  PUBLIC ${OpenCV_LIBS} Eigen3::Eigen
  PRIVATE campos_warnings)
