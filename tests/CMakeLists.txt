# Each test executable and fuzz replay has its own few sources: no unity batches.
set(CMAKE_UNITY_BUILD OFF)

find_package(Catch2 2 REQUIRED)
include(Catch)

# Under the sanitizers (FIREBOT_SANITIZE) the test code itself is compiled
# without UBSan, which cost 2.2 times the compile time of a test file
# (test_slam_system.cpp: 40.8 s against 18.6 s with ASan alone, measured
# side by side); the libraries it calls keep both. ASan stays on: Eigen
# chooses its allocator by __SANITIZE_ADDRESS__, so mixing instrumented and
# plain files frees memory the other allocated (ASan: bad-free).
set(FIREBOT_TEST_CODE_OPTIONS)
if(FIREBOT_SANITIZE)
  set(FIREBOT_TEST_CODE_OPTIONS -fno-sanitize=undefined)
endif()

# One Catch2 main compiled once, shared by every test executable.
add_library(firebot_catch_main OBJECT catch_main.cpp)
target_link_libraries(firebot_catch_main PUBLIC Catch2::Catch2)
target_compile_options(firebot_catch_main PRIVATE ${FIREBOT_TEST_CODE_OPTIONS})

# Helpers shared by the tests (temp dirs, textured images, warps, scores),
# compiled once.
# Tests sit on top of every library layer ("tests/..." headers are their own).
add_library(firebot_test_support STATIC tests_support.cpp feature_fixtures.cpp)
firebot_layer(firebot_test_support tests tests)
target_link_libraries(firebot_test_support PUBLIC firebot_view PRIVATE firebot_warnings)
target_compile_options(firebot_test_support PRIVATE ${FIREBOT_TEST_CODE_OPTIONS})

# One executable per tests/test_*.cpp: a module's tests build (and fail) on
# their own, and `ctest -R calibration` runs one module.
# A test whose reference data is missing prints "SKIPPED: reference data
# missing at PATH" (tests/reference_data.h; under CI it fails instead): ctest
# then lists it as skipped, not passed.
file(GLOB FIREBOT_TEST_SOURCES CONFIGURE_DEPENDS test_*.cpp)
# The headers every test parses (Catch2, OpenCV, nlohmann-json: about 4 s of
# each test's compile) are precompiled once, by the first test, and the others
# reuse that header (they share every compile flag).
set(test_pch_owner "")
foreach(test_source ${FIREBOT_TEST_SOURCES})
  get_filename_component(test_name ${test_source} NAME_WE)
  add_executable(${test_name} ${test_source})
  target_link_libraries(${test_name} PRIVATE firebot_plugins firebot_test_support firebot_catch_main firebot_warnings)
  target_compile_definitions(${test_name} PRIVATE FIREBOT_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  target_compile_options(${test_name} PRIVATE ${FIREBOT_TEST_CODE_OPTIONS})
  # A test that includes Ceres first and then undefines glog's CHECK for
  # Catch's (test_imu_factors.cpp) cannot take Catch from the precompiled header.
  file(READ ${test_source} test_text)
  string(FIND "${test_text}" "#undef CHECK" undefines_check)
  if(NOT undefines_check EQUAL -1)
    # no precompiled header
  elseif(test_pch_owner STREQUAL "")
    target_precompile_headers(${test_name} PRIVATE <catch2/catch.hpp> <opencv2/core.hpp> <nlohmann/json.hpp>)
    set(test_pch_owner ${test_name})
  else()
    target_precompile_headers(${test_name} REUSE_FROM ${test_pch_owner})
  endif()
  # A test name with ";" is cut in two by the discovery (a CMake list), and
# Catch exits 0 when a name matches nothing: FAIL_REGULAR_EXPRESSION makes
# such a test fail instead of passing without running.
# Whole-SLAM runs with loop closing render and run drives of 10-80 s; under
  # the sanitizers they take a few minutes: label "long" (below).
  set(test_timeout 300)
  set(test_labels unit)
  set(test_cost 0)
  if(test_name STREQUAL "test_slam_loop_closing")
    set(test_timeout 900)
    set(test_labels long)
  endif()
  # Executables holding cases of 25-50 s under the sanitizers: started first (COST, below).
  if(test_name MATCHES "^test_(calib_stereo|calib_cam_imu|slam_system|slam_loop_closing)$")
    set(test_cost 20)
  endif()
  catch_discover_tests(${test_name} TEST_PREFIX "${test_name}: "
                       PROPERTIES TIMEOUT ${test_timeout} LABELS ${test_labels} COST ${test_cost}
                                  SKIP_REGULAR_EXPRESSION "SKIPPED: reference data missing at "
                                  FAIL_REGULAR_EXPRESSION "No test cases matched")
endforeach()

# COST: about the seconds each script takes in CI's configuration, so that a
# first run (a fresh clone has no CTestCostData.txt) starts the long ones
# first instead of ending on one of them with the other core idle.

# End-to-end tests of the firebot executable itself (exit codes, messages).
add_test(NAME "cli: end to end" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:firebot>)
set_tests_properties("cli: end to end" PROPERTIES COST 70 LABELS long TIMEOUT 300)

# `firebot calib stereo|imu|cam-imu` end to end on simulated calibration recordings.
add_test(NAME "calib: calibration commands end to end" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/calib_cli_test.sh $<TARGET_FILE:firebot>)
set_tests_properties("calib: calibration commands end to end" PROPERTIES COST 20 LABELS long TIMEOUT 900)

# `firebot import` end to end on bags written by tests/tools/make_test_bags.
add_executable(make_test_bags tools/make_test_bags.cpp)
target_link_libraries(make_test_bags PRIVATE firebot_datasets firebot_warnings)
target_compile_options(make_test_bags PRIVATE ${FIREBOT_TEST_CODE_OPTIONS})
add_test(NAME "import: bags and folders end to end"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/import_cli_test.sh $<TARGET_FILE:firebot> $<TARGET_FILE:make_test_bags>)
set_tests_properties("import: bags and folders end to end" PROPERTIES COST 15 LABELS end_to_end TIMEOUT 300)

# Faults injected into `bench` and `slam` (FIREBOT_FAULTS, core/fault_injection.h).
add_test(NAME "faults: injected into bench and slam" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/fault_injection_test.sh $<TARGET_FILE:firebot>)
set_tests_properties("faults: injected into bench and slam" PROPERTIES COST 30 LABELS long TIMEOUT 600)

# Sweeps on one machine and through a real single-node Slurm (issue 21):
# sharded bench and SLAM runs, merge, resume, the spread over seeds.
add_test(NAME "sweep: shards, merge, resume on one machine" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep_test.sh $<TARGET_FILE:firebot>)
set_tests_properties("sweep: shards, merge, resume on one machine" PROPERTIES COST 20 LABELS long TIMEOUT 600)
# A throw-away single-node Slurm on localhost (tests/slurm/local_slurm.sh;
# scripts/test.sh installs slurm-wlm and munge). Exit 77: Slurm missing or
# unable to start here, which ctest reports as skipped, with the reason.
add_test(NAME "slurm: local cluster runs arrays and dependencies" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/local_slurm_test.sh)
add_test(NAME "slurm: 4-shard sweep merged equals a local run"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm_sweep_test.sh $<TARGET_FILE:firebot>)
set_tests_properties("slurm: local cluster runs arrays and dependencies" "slurm: 4-shard sweep merged equals a local run"
                     PROPERTIES LABELS long TIMEOUT 600 SKIP_RETURN_CODE 77 RESOURCE_LOCK slurm)

# The operator view in headless Chromium (issue 20): the offline page, a
# million-point map, the live page beside a running SLAM; alone (RUN_SERIAL),
# as its load time and update rate are measured. Exit 77: chromium,
# node or puppeteer-core missing (scripts/test.sh installs them).
add_test(NAME "view: operator view in headless chromium"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/web/view_browser_test.sh $<TARGET_FILE:firebot> ${PROJECT_SOURCE_DIR})
set_tests_properties("view: operator view in headless chromium" PROPERTIES COST 20 LABELS long TIMEOUT 600 RUN_SERIAL TRUE
                     SKIP_RETURN_CODE 77 ENVIRONMENT "VIEW_MAX_LOAD_MS=10000;VIEW_MAX_LATENCY_MS=1000")

# The page's parsers and point-cloud bookkeeping under node's test runner
# (no browser); skipped without node or web/node_modules.
add_test(NAME "view: page modules (node --test)"
         COMMAND bash -c "command -v node >/dev/null && test -d web/node_modules/three || { echo 'SKIP: node or web/node_modules missing'; exit 77; }; node --test tests/web/unit_test.mjs"
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties("view: page modules (node --test)" PROPERTIES LABELS end_to_end TIMEOUT 120 SKIP_RETURN_CODE 77)

# The bad-input catalogue (tests/bad_inputs/README.md): one row per thing a
# user gets wrong, its exit code and message; under 60 s in Release.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME "bad inputs: catalogue"
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/bad_inputs/bad_inputs.py $<TARGET_FILE:firebot>
                 $<TARGET_FILE:make_test_bags>)
set_tests_properties("bad inputs: catalogue" PROPERTIES COST 45 LABELS end_to_end TIMEOUT 300)

# Fuzz harnesses: the corpus replayed in every build; live fuzzing with
# FIREBOT_FUZZ=ON (tests/fuzz/CMakeLists.txt).
add_subdirectory(fuzz)

# The CNN descriptor's train -> export -> C++ load path (Debian's python3-torch):
# one tiny training epoch, then the new ONNX model in test_cnn and `firebot bench`.
add_test(NAME "cnn: train export load" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cnn_train_test.sh
         $<TARGET_FILE:firebot> $<TARGET_FILE:test_cnn>)
set_tests_properties("cnn: train export load" PROPERTIES COST 10 LABELS end_to_end TIMEOUT 300)

# The benchmark on the tiny sequence against the stored baseline (issue 5).
set(FIREBOT_BENCH_SANITIZED 0)
if(FIREBOT_SANITIZE)
  set(FIREBOT_BENCH_SANITIZED 1)
endif()
add_test(NAME "bench: thesis config on tiny vs baseline"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bench_baseline_test.sh $<TARGET_FILE:firebot> ${PROJECT_SOURCE_DIR}
                 ${FIREBOT_BENCH_SANITIZED})
set_tests_properties("bench: thesis config on tiny vs baseline" PROPERTIES COST 25 LABELS long TIMEOUT 900)

# The SLAM on 150 simulated garage pairs against the stored baseline.
add_test(NAME "slam: garage-hot 150 pairs vs baseline"
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slam_baseline_test.sh $<TARGET_FILE:firebot> ${PROJECT_SOURCE_DIR})
set_tests_properties("slam: garage-hot 150 pairs vs baseline" PROPERTIES COST 15 LABELS long TIMEOUT 900)

# The layers are enforced by the build: an upward include does not compile.
# Include paths do not depend on the sanitizers, so one configuration checks it.
if(NOT FIREBOT_SANITIZE)
  add_test(NAME "layers: an upward include does not compile"
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/layers_test.sh ${CMAKE_BINARY_DIR})
  set_tests_properties("layers: an upward include does not compile" PROPERTIES COST 15 LABELS long TIMEOUT 300)
endif()

# What the tests labelled "long" need (the firebot executable, the
# loop-closing drives): scripts/test.sh builds only this in Release and runs
# every other test in the sanitizer build.
add_custom_target(long_tests)
add_dependencies(long_tests firebot test_slam_loop_closing)
