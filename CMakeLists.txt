cmake_minimum_required(VERSION 3.25)

# The compiler cache (Debian's ccache, installed by scripts/setup), when found: a second build of
# the same sources, in any build folder of any clone, takes its objects from the cache. base_dir
# makes the compilations' paths relative to the checkout and nohashdir leaves the build folder out
# of the key, so that clones in other folders share the cache (tests/support/test_paths.cpp is the
# one file that names absolute paths). Set before project(), so that every language of the build,
# C included, goes through it.
option(CAMPOS_CCACHE "Compile through ccache when it is installed" ON)
if(CAMPOS_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(CAMPOS_CCACHE_PROGRAM ccache)
  if(CAMPOS_CCACHE_PROGRAM)
    set(campos_launcher ${CMAKE_COMMAND} -E env
        CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} CCACHE_NOHASHDIR=1
        ${CAMPOS_CCACHE_PROGRAM})
    set(CMAKE_CXX_COMPILER_LAUNCHER ${campos_launcher})
    set(CMAKE_C_COMPILER_LAUNCHER ${campos_launcher})
  endif()
endif()

project(campos VERSION 0.1.0 DESCRIPTION "Camera positioning service" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(CAMPOS_BUILD_TESTS "Build the tests" ON)
option(CAMPOS_BUILD_BENCH "Build the benchmarks" OFF)
option(CAMPOS_BUILD_WEB "Build the dashboard (web/; needs Node.js and npm) and embed it" ON)
option(CAMPOS_SANITIZE "Sanitizers to build with: address,undefined or thread (empty: none)" "")
option(CAMPOS_BUILD_FUZZ "Build the libFuzzer fuzz targets (tests/fuzz; needs clang)" OFF)

if(CAMPOS_BUILD_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR
    "CAMPOS_BUILD_FUZZ needs clang (libFuzzer is clang's -fsanitize=fuzzer), but the C++ compiler "
    "is ${CMAKE_CXX_COMPILER_ID} (${CMAKE_CXX_COMPILER}). Use the fuzz preset (cmake --preset "
    "fuzz, which takes clang++-14) or configure a new build folder with "
    "-DCMAKE_CXX_COMPILER=clang++-14.")
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Warnings as errors on every target of ours. Third-party headers come from /usr/include and are
# system headers, so their warnings do not count.
add_library(campos_warnings INTERFACE)
target_compile_options(campos_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Woverloaded-virtual -Wimplicit-fallthrough -Werror)
# clang checks the thread-safety annotations (engine/thread_annotations.hpp); the sanitizer
# presets build with clang, so scripts/test --all checks them.
if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  target_compile_options(campos_warnings INTERFACE -Wthread-safety)
endif()

if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # At -O3 (CMAKE_BUILD_TYPE=Release) g++ 12 reports -Wrestrict inside libstdc++'s std::string
  # concatenation (GCC bug 105329), a false positive; the presets build at -O2 and keep it.
  target_compile_options(campos_warnings INTERFACE $<$<CONFIG:Release>:-Wno-restrict>)
endif()

if(CAMPOS_SANITIZE)
  string(REPLACE "," ";" campos_sanitizers "${CAMPOS_SANITIZE}")
  foreach(s IN LISTS campos_sanitizers)
    if(NOT s MATCHES "^(address|undefined|thread|leak)$")
      message(FATAL_ERROR "CAMPOS_SANITIZE: unknown sanitizer '${s}'")
    endif()
  endforeach()
  add_compile_options(-fsanitize=${CAMPOS_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${CAMPOS_SANITIZE})
  if("address" IN_LIST campos_sanitizers AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # With ASan's instrumentation at -O1, g++ 12 reports -Wmaybe-uninitialized inside libstdc++'s
    # <regex> (a known false positive). The release build keeps the warning, as an error.
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
  if("thread" IN_LIST campos_sanitizers AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # g++ 12 warns that TSan does not model std::atomic_thread_fence, which Asio uses around
    # handler memory; Asio's mutexes, which order the shared state, are modelled.
    add_compile_options(-Wno-tsan)
  endif()
endif()

# libFuzzer's coverage feedback comes from the libraries the fuzz targets run, the engine's and
# the API's, not only from the targets' own files (those link with -fsanitize=fuzzer, which adds
# libFuzzer's main: tests/fuzz). engine/ and api/ add this to their targets; the server and the
# tests, which no fuzz target runs, are left without it.
set(CAMPOS_FUZZ_COVERAGE "")
if(CAMPOS_BUILD_FUZZ)
  set(CAMPOS_FUZZ_COVERAGE -fsanitize=fuzzer-no-link)
endif()

# The version, generated once so that the engine, the API and the CLI agree.
configure_file(cmake/version.hpp.in ${CMAKE_BINARY_DIR}/generated/engine/version.hpp @ONLY)

find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc video videoio imgcodecs calib3d dnn)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(engine)
add_subdirectory(api)
add_subdirectory(server)

if(CAMPOS_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CAMPOS_BUILD_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
if(CAMPOS_BUILD_BENCH)
  add_subdirectory(bench)
endif()
