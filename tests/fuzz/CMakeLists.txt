# Fuzz targets (tests/fuzz/fuzz_<name>.cpp, one LLVMFuzzerTestOneInput each).
#
# Every build (GCC too) compiles each harness with replay_main.cpp into
# fuzz_replay_<name> and runs the checked-in corpus (corpus/<name>/: seeds
# and the regression inputs of past findings) as the CTest
# "fuzz: <name> corpus replay". With -DFIREBOT_FUZZ=ON (clang-14 and
# libfuzzer-14-dev, see scripts/fuzz.sh) the harness is also linked with
# libFuzzer into fuzz_<name>, and "fuzz: <name> live 10 s" fuzzes it for 10 s.
#
# Each target links only the layers its reader needs; readers of an upper
# layer whose library would drag in much more (slam, reports, bench, places)
# compile their one source file into the target instead.

set(FIREBOT_FUZZ_CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

# The replay main, compiled once for every replay (with the readers' checks).
add_library(firebot_fuzz_replay_main OBJECT replay_main.cpp)
target_link_libraries(firebot_fuzz_replay_main PRIVATE firebot_warnings)
target_compile_options(firebot_fuzz_replay_main PRIVATE ${FIREBOT_PARSER_SANITIZE_OPTIONS})

function(firebot_fuzz_target name)
  cmake_parse_arguments(FZ "" "" "LIBS;SOURCES;LAYERS" ${ARGN})
  set(extra_includes)
  foreach(layer ${FZ_LAYERS})
    list(APPEND extra_includes ${CMAKE_BINARY_DIR}/layers/${layer})
  endforeach()
  set(sources fuzz_${name}.cpp)
  foreach(source ${FZ_SOURCES})
    list(APPEND sources ${PROJECT_SOURCE_DIR}/${source})
  endforeach()

  add_executable(fuzz_replay_${name} $<TARGET_OBJECTS:firebot_fuzz_replay_main> ${sources})
  target_include_directories(fuzz_replay_${name} PRIVATE ${extra_includes})
  target_link_libraries(fuzz_replay_${name} PRIVATE ${FZ_LIBS} firebot_warnings)
  target_compile_options(fuzz_replay_${name} PRIVATE ${FIREBOT_PARSER_SANITIZE_OPTIONS})
  add_test(NAME "fuzz: ${name} corpus replay"
           COMMAND fuzz_replay_${name} ${FIREBOT_FUZZ_CORPUS}/${name})
  set_tests_properties("fuzz: ${name} corpus replay" PROPERTIES TIMEOUT 120)

  if(FIREBOT_FUZZ)
    add_executable(fuzz_${name} ${sources})
    target_include_directories(fuzz_${name} PRIVATE ${extra_includes})
    target_link_libraries(fuzz_${name} PRIVATE ${FZ_LIBS} firebot_warnings)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_test(NAME "fuzz: ${name} live 10 s"
             COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/fuzz.sh ${name} 10)
    set_tests_properties("fuzz: ${name} live 10 s" PROPERTIES TIMEOUT 120
                         ENVIRONMENT "FIREBOT_FUZZ_BUILD=${CMAKE_BINARY_DIR}")
  endif()
endfunction()

firebot_fuzz_target(calib_euroc LIBS firebot_core)
firebot_fuzz_target(calib_opencv LIBS firebot_core)
firebot_fuzz_target(calib_ros LIBS firebot_core)
firebot_fuzz_target(asl_csv LIBS firebot_datasets)
firebot_fuzz_target(png LIBS firebot_datasets)
firebot_fuzz_target(cdr_ros2 LIBS firebot_datasets)
firebot_fuzz_target(run_file LIBS firebot_core SOURCES reports/run_file.cpp LAYERS reports)
firebot_fuzz_target(baseline LIBS firebot_core SOURCES bench/baseline.cpp LAYERS bench)
# The merge's sources come with the bench library, built anyway: compiling
# them again for the replay cost the sanitizer build a minute. Its replay
# then runs without UBSan's null and alignment checks (the sanitizer build
# keeps those for core and datasets); the live fuzz build has every check.
firebot_fuzz_target(merge_shard LIBS firebot_bench)
firebot_fuzz_target(vocabulary LIBS firebot_features SOURCES places/vocabulary.cpp LAYERS places)
# The pipelines need every plugin registered (the OBJECT library).
firebot_fuzz_target(config_json LIBS firebot_plugins firebot_features SOURCES slam/slam_config.cpp LAYERS slam)
