# libFuzzer targets (clang's -fsanitize=fuzzer), built with CAMPOS_BUILD_FUZZ by the asan preset
# together with AddressSanitizer and UndefinedBehaviorSanitizer (CAMPOS_SANITIZE). One executable
# per input kind, each fuzz_<name>.cpp with its seed corpus in corpus/fuzz_<name>/ and, where it
# helps, a dictionary <name>.dict. scripts/fuzz runs the long campaign; the ctest tests below are
# the short one (labelled fuzz). See README.md here for the input layouts and the invariants.
if(NOT CAMPOS_SANITIZE MATCHES "address")
  message(WARNING "CAMPOS_BUILD_FUZZ without CAMPOS_SANITIZE=address,undefined: the fuzz targets "
                  "will find only crashes and failed invariants, not memory errors")
endif()

# Every fuzz target (scripts/fuzz builds this, and so only what the targets need).
add_custom_target(fuzzers)

# Options every run takes: a hang (an input taking 10 s) and memory beyond 2 GiB are failures.
# -entropic=0: libFuzzer's default (entropic) schedule spent more time updating its feature
# frequencies than running the solvers (53 % of fuzz_vanishing_input's time under perf); the
# classic schedule doubles the executions per second of fuzz_rest_api and fuzz_vanishing_input.
set(CAMPOS_FUZZ_FLAGS -timeout=10 -rss_limit_mb=2048 -entropic=0)

# What scripts/fuzz runs: the common options, then one line per target, "name max_len dictionary
# corpus".
set(CAMPOS_FUZZ_TARGETS_FILE ${CMAKE_CURRENT_BINARY_DIR}/fuzz_targets.txt)
list(JOIN CAMPOS_FUZZ_FLAGS " " flags_line)
file(WRITE ${CAMPOS_FUZZ_TARGETS_FILE} "flags ${flags_line}\n")

# campos_add_fuzzer(NAME MAX_LEN bytes RUNS n [DICT file]): the executable NAME from NAME.cpp and
# its two tests:
#   fuzz.NAME.corpus  every committed seed once (-runs=0 over corpus/NAME)
#   fuzz.NAME.short   RUNS executions from the seeds (a fixed -seed, so a failure reproduces),
#                     new inputs kept in the build tree (ctest-corpus/NAME, emptied first), never
#                     in the repository
# A run passes when libFuzzer exits 0: no crash, leak, timeout, out-of-memory or broken invariant.
function(campos_add_fuzzer name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "MAX_LEN;RUNS;DICT" "")
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE campos::api campos_warnings)
  # tests/support's in-memory repositories are header-only: included by path from the root.
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzzers ${name})

  set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set(work ${CMAKE_CURRENT_BINARY_DIR}/ctest-corpus/${name})
  set(flags ${CAMPOS_FUZZ_FLAGS} -max_len=${arg_MAX_LEN}
            -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/artifacts/${name}- -create_missing_dirs=1)
  set(dict "-")
  if(arg_DICT)
    set(dict ${CMAKE_CURRENT_SOURCE_DIR}/${arg_DICT})
    list(APPEND flags -dict=${dict})
  endif()
  file(APPEND ${CAMPOS_FUZZ_TARGETS_FILE} "${name} ${arg_MAX_LEN} ${dict} ${corpus}\n")
  set(environment "ASAN_OPTIONS=detect_leaks=1" "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")

  add_test(NAME fuzz.${name}.corpus COMMAND ${name} ${flags} -runs=0 ${corpus})
  add_test(NAME fuzz.${name}.clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${work})
  # The first folder receives the new inputs; the committed corpus is only read.
  add_test(NAME fuzz.${name}.short
           COMMAND ${name} ${flags} -runs=${arg_RUNS} -seed=1 -print_final_stats=1 ${work} ${corpus})
  set_tests_properties(fuzz.${name}.clean PROPERTIES LABELS fuzz FIXTURES_SETUP ${name}_work)
  set_tests_properties(fuzz.${name}.corpus fuzz.${name}.short PROPERTIES
    LABELS fuzz ENVIRONMENT "${environment}" TIMEOUT 300)
  set_tests_properties(fuzz.${name}.short PROPERTIES FIXTURES_REQUIRED ${name}_work)
endfunction()

# RUNS: about 10-20 s each on the 2-core development machine (README.md here has the rates).
campos_add_fuzzer(fuzz_rest_api MAX_LEN 4096 RUNS 20000 DICT rest_api.dict)
campos_add_fuzzer(fuzz_calibration_import MAX_LEN 8192 RUNS 50000 DICT calibration_import.dict)
campos_add_fuzzer(fuzz_vanishing_input MAX_LEN 4096 RUNS 60000 DICT vanishing_input.dict)
campos_add_fuzzer(fuzz_stream_subscribe MAX_LEN 4096 RUNS 40000 DICT stream_subscribe.dict)
campos_add_fuzzer(fuzz_cnn_model MAX_LEN 16384 RUNS 30000)
