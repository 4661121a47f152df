# campos::engine: everything that can be computed without a socket, a thread or a file.
# May depend on the C++ standard library, OpenCV and Eigen only (scripts/check-layers enforces it).
add_library(campos_engine
  assignment.cpp
  object_class.cpp
  sha256.cpp
  status.cpp
  calib/calibration.cpp
  calib/camera_model.cpp
  calib/chessboard.cpp
  calib/import.cpp
  calib/import_tsai.cpp
  calib/points_solver.cpp
  calib/quality.cpp
  calib/vanishing.cpp
  calib/vanishing_fit.cpp
  calib/vanishing_input.cpp
  detect/blobs.cpp
  detect/cnn_detector.cpp
  detect/detector.cpp
  detect/mog2.cpp
  detect/shadow.cpp
  detect/vibe.cpp
  eval/detection_metrics.cpp
  eval/ground_metrics.cpp
  eval/mot_metrics.cpp
  fuse/coverage.cpp
  fuse/similarity.cpp
  fuse/reporting.cpp
  fuse/world_tracker.cpp
  pipeline/camera_pipeline.cpp
  pipeline/frame_detector.cpp
  position/ground_positioner.cpp
  sim/ground.cpp
  sim/live_scene.cpp
  sim/plan.cpp
  sim/raster.cpp
  sim/renderer.cpp
  sim/renderer_setup.cpp
  sim/scene.cpp
  sim/shapes.cpp
  sim/world.cpp
  track/kalman_box.cpp
  track/tracker.cpp
)
# The per-pixel loops of the sample-based model, the mask's closing and the ground mean are
# written for the vectoriser, which GCC runs fully only at -O3.
if(CMAKE_BUILD_TYPE MATCHES "Rel")
  set_source_files_properties(detect/vibe.cpp detect/blobs.cpp detect/shadow.cpp
                              PROPERTIES COMPILE_OPTIONS "-O3")
endif()
# Under ThreadSanitizer every byte those loops and the simulator's renderer touch went through
# its shadow memory: four simulated 768x576 cameras processed about 8 frames a minute each, too
# few for the live tests. Their data belongs to one camera's thread for the whole frame (the
# hand-offs between threads, in server/, stay instrumented), so they are left uninstrumented
# there, as OpenCV's own kernels are.
if(CAMPOS_SANITIZE MATCHES "thread")
  set_property(SOURCE detect/vibe.cpp detect/blobs.cpp detect/shadow.cpp sim/renderer.cpp
                      sim/renderer_setup.cpp sim/raster.cpp
               APPEND PROPERTY COMPILE_OPTIONS "-fno-sanitize=thread")
endif()
# libFuzzer's coverage (CAMPOS_FUZZ_COVERAGE, the asan preset), but for the per-pixel loops and
# the renderer, which no fuzz target reaches and the other tests run for many frames.
target_compile_options(campos_engine PRIVATE ${CAMPOS_FUZZ_COVERAGE})
if(CAMPOS_FUZZ_COVERAGE)
  set_property(SOURCE detect/vibe.cpp detect/blobs.cpp detect/shadow.cpp sim/renderer.cpp
                      sim/renderer_setup.cpp sim/raster.cpp
               APPEND PROPERTY COMPILE_OPTIONS "-fno-sanitize=fuzzer-no-link")
endif()
add_library(campos::engine ALIAS campos_engine)
target_include_directories(campos_engine PUBLIC
  ${PROJECT_SOURCE_DIR}
  ${CMAKE_BINARY_DIR}/generated)
# The OpenCV modules the engine computes with (dnn: the CNN detector; it adds protobuf and a few
# small libraries). Not videoio or imgcodecs: the engine reads no files or streams, and those two
# bring some 240 shared libraries (FFmpeg, GStreamer, GDAL) that every program linking them loads
# at its start (0.3 s, and 0.5 s under AddressSanitizer, per test).
target_link_libraries(campos_engine
  PUBLIC opencv_core opencv_imgproc opencv_video opencv_calib3d opencv_dnn Eigen3::Eigen
  PRIVATE campos_warnings)
