cmake_minimum_required(VERSION 3.20)
project(firebot VERSION 0.1.0 LANGUAGES CXX)

# ---- options ---------------------------------------------------------------
option(FIREBOT_BUILD_TESTS "Build the Catch2 test suite" ON)
option(FIREBOT_BUILD_BENCHMARKS "Build the Google Benchmark micro-benchmarks" OFF)
option(FIREBOT_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(FIREBOT_WERROR "Treat compiler warnings as errors" OFF)
option(FIREBOT_UNITY "Compile the libraries' sources in batches (CMake unity build): the scripts' builds; OFF recompiles only the edited file" OFF)
option(FIREBOT_FUZZ "Build the libFuzzer targets of tests/fuzz (clang++-14, libfuzzer-14-dev; see scripts/fuzz.sh)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Warnings are applied to our own targets only (not to third-party headers).
add_library(firebot_warnings INTERFACE)
target_compile_options(firebot_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
if(FIREBOT_WERROR)
  target_compile_options(firebot_warnings INTERFACE -Werror)
endif()

# UBSan's null and alignment checks instrument every pointer access and
# doubled the instrumented compile time (apps/cmd_bench.cpp: 13 -> 24 s).
# They are kept where bytes from files are reinterpreted (core, datasets: the
# readers and parsers, and the fuzz replays of tests/fuzz); elsewhere ASan
# still reports a null dereference, and misaligned access comes from casting
# raw buffers, which is the readers' job. scripts/fuzz.sh keeps every check.
set(FIREBOT_PARSER_SANITIZE_OPTIONS)
if(FIREBOT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=null,alignment -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  set(FIREBOT_PARSER_SANITIZE_OPTIONS -fsanitize=null,alignment)
endif()

# GNU gold links the instrumented test executables (60 MB each) in 55 % of
# the default linker's time (test_report: 1.6 s against 2.9 s); it ships
# with binutils, and a toolchain without it keeps its default linker.
include(CheckLinkerFlag)
check_linker_flag(CXX -fuse-ld=gold FIREBOT_HAS_GOLD_LINKER)
if(FIREBOT_HAS_GOLD_LINKER AND NOT FIREBOT_FUZZ)
  add_link_options(-fuse-ld=gold)
endif()

# The fuzz build instruments every library for libFuzzer's coverage and the
# sanitizers; only tests/fuzz's targets link libFuzzer itself.
if(FIREBOT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FIREBOT_FUZZ needs clang (-DCMAKE_CXX_COMPILER=clang++-14; apt-get install libfuzzer-14-dev)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -g)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- dependencies (all Debian packages, see scripts/setup.sh) --------------
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d dnn)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(Ceres REQUIRED)   # slam/: pose and bundle-adjustment optimisation (libceres-dev)
find_package(ZLIB REQUIRED)  # datasets/png_writer.cpp (zlib1g-dev, pulled in by libopencv-dev)
find_package(SQLite3 REQUIRED)  # datasets/import/ros2_bag.cpp (libsqlite3-dev)

# Most of a translation unit's compile time here is the same headers
# (OpenCV, Eigen, Ceres, nlohmann-json, CLI11), parsed and their inline code
# generated again for each source file; a unity build does that once per
# batch of 8 sources (measured in the README, "Development"). Names private
# to a source file must then be unique within its library: a clash is a
# compile error naming both files.
if(FIREBOT_UNITY)
  set(CMAKE_UNITY_BUILD ON)
  # 0 puts a whole library into one batch: it finds every name clash at once.
  set(FIREBOT_UNITY_BATCH 8 CACHE STRING "Sources per unity batch (0: a whole library)")
  set(CMAKE_UNITY_BUILD_BATCH_SIZE ${FIREBOT_UNITY_BATCH})
endif()

# ---- layers ------------------------------------------------------------------
# One library per layer, each linking only the layers below it (DESIGN.md):
#
#   core < datasets < features < bench, places < slam < calib < reports < view < apps
#
# The build enforces it: a layer's headers are reachable only through a folder
# of links made for that layer (build/layers/<layer>/<folder> -> <folder>), and
# a library's include path holds its own layer's folder plus, through its PUBLIC
# links, those of the layers below. The source root is on no include path, so
# an upward include (say "bench/..." from core/) names a file the compiler
# cannot find. Sources are globbed per folder, so adding a file (a plugin, a
# module) needs no edit here; CONFIGURE_DEPENDS re-globs on every build.
function(firebot_layer target layer)
  set(dir ${CMAKE_BINARY_DIR}/layers/${layer})
  file(MAKE_DIRECTORY ${dir})
  foreach(folder ${ARGN})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${folder} ${dir}/${folder} SYMBOLIC)
  endforeach()
  target_include_directories(${target} PUBLIC ${dir})
endfunction()

# core: types, errors, declared parameters, registry, AGC, hot mask, frozen
# frames, calibration and rectification, progress, CPU features.
file(GLOB FIREBOT_CORE_SOURCES CONFIGURE_DEPENDS core/*.cpp)
add_library(firebot_core STATIC ${FIREBOT_CORE_SOURCES})
target_compile_options(firebot_core PRIVATE ${FIREBOT_PARSER_SANITIZE_OPTIONS})
firebot_layer(firebot_core core core)
target_link_libraries(firebot_core
  PUBLIC ${OpenCV_LIBS} Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE firebot_warnings)
target_compile_definitions(firebot_core PUBLIC FIREBOT_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
# What the build is, for `firebot --version` and the run files' environment
# block (core/run_environment.cpp), and where `cmake --install` puts the data
# (core/data_paths.cpp). Per source file, so changing the build type or the
# prefix recompiles two files, not the whole tree.
set(FIREBOT_DATA_SUBDIR share/firebot)
set_source_files_properties(core/run_environment.cpp PROPERTIES COMPILE_DEFINITIONS
  "FIREBOT_VERSION=\"${PROJECT_VERSION}\";FIREBOT_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\";FIREBOT_CERES_VERSION=\"${Ceres_VERSION}\"")
set_source_files_properties(core/data_paths.cpp PROPERTIES COMPILE_DEFINITIONS
  "FIREBOT_INSTALL_DATADIR=\"${CMAKE_INSTALL_PREFIX}/${FIREBOT_DATA_SUBDIR}\"")

# datasets: ASL/EuRoC I/O, the PNG writer, the tiny sequence, the simulator,
# the importers of recordings (datasets/import/).
file(GLOB FIREBOT_DATASETS_SOURCES CONFIGURE_DEPENDS datasets/*.cpp datasets/sim/*.cpp datasets/import/*.cpp)
list(REMOVE_ITEM FIREBOT_DATASETS_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/datasets/import/ros1_bag.cpp)
add_library(firebot_datasets STATIC ${FIREBOT_DATASETS_SOURCES})
target_compile_options(firebot_datasets PRIVATE ${FIREBOT_PARSER_SANITIZE_OPTIONS})
firebot_layer(firebot_datasets datasets datasets)
target_link_libraries(firebot_datasets PUBLIC firebot_core PRIVATE ZLIB::ZLIB SQLite::SQLite3 firebot_warnings)
# Its writer's Impl holds a type of the file's anonymous namespace, which GCC
# rejects (-Wsubobject-linkage) once the file is included into a batch.
set_source_files_properties(datasets/import/ros2_bag.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)

# ROS 1 bags (datasets/import/ros1_bag.cpp) through Debian's rosbag_storage.
# Its generated message headers use std::allocator<void>::rebind, which C++20
# removed, so that one file is compiled as C++17 on its own; its objects join
# firebot_datasets. ROS's own headers are system headers (no -Werror on them).
# Without the libraries the file builds without ROS 1 support: its functions
# throw a ConfigError that names the packages to install (setup.sh installs them).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ROS1 IMPORTED_TARGET roscpp_serialization rostime console_bridge)
find_library(ROSBAG_STORAGE_LIBRARY rosbag_storage)
find_library(ROSLZ4_LIBRARY roslz4)
find_path(ROS1_TF2_MSGS_INCLUDE tf2_msgs/TFMessage.h)
find_path(ROS1_SENSOR_MSGS_INCLUDE sensor_msgs/Image.h)
add_library(firebot_ros1_objects OBJECT datasets/import/ros1_bag.cpp)
set_target_properties(firebot_ros1_objects PROPERTIES CXX_STANDARD 17)
target_compile_options(firebot_ros1_objects PRIVATE ${FIREBOT_PARSER_SANITIZE_OPTIONS})
target_include_directories(firebot_ros1_objects PRIVATE ${CMAKE_BINARY_DIR}/layers/datasets)
target_link_libraries(firebot_ros1_objects PRIVATE firebot_core firebot_warnings)
if(ROS1_FOUND AND ROSBAG_STORAGE_LIBRARY AND ROS1_TF2_MSGS_INCLUDE AND ROS1_SENSOR_MSGS_INCLUDE)
  message(STATUS "ROS 1 bags: supported (${ROSBAG_STORAGE_LIBRARY})")
  # rosbag/bag.h reaches pluginlib, which Debian installs ROS 2 style in
  # folders of its own.
  target_include_directories(firebot_ros1_objects SYSTEM PRIVATE
    /usr/include/pluginlib /usr/include/class_loader /usr/include/rcpputils /usr/include/rcutils
    /usr/include/ament_index_cpp)
  target_compile_definitions(firebot_ros1_objects PRIVATE FIREBOT_HAVE_ROS1)
  target_link_libraries(firebot_ros1_objects PRIVATE PkgConfig::ROS1)
  target_link_libraries(firebot_datasets PRIVATE ${ROSBAG_STORAGE_LIBRARY} ${ROSLZ4_LIBRARY} PkgConfig::ROS1)
  set(FIREBOT_HAVE_ROS1 ON)
else()
  message(STATUS "ROS 1 bags: not supported (install librosbag-storage-dev libsensor-msgs-dev libtf2-msgs-dev)")
endif()
target_sources(firebot_datasets PRIVATE $<TARGET_OBJECTS:firebot_ros1_objects>)
# The simulator's 8-lane ray packets pass AVX vectors only between always-
# inlined functions: GCC's note on the AVX calling convention never applies.
set_source_files_properties(datasets/sim/sim_scene_packets.cpp PROPERTIES COMPILE_OPTIONS -Wno-psabi)

# features: the plugin interfaces, the pipeline, frame preparation (features/),
# and the plugins themselves (features/plugins/). The plugins are an OBJECT library:
# every plugin's object file is linked into each executable, so the static
# registrars inside them always run (a static archive would let the linker
# drop them because nothing references them by name). Layers above link
# firebot_features and create plugins by name through the registry; only
# executables link firebot_plugins.
file(GLOB FIREBOT_FEATURES_SOURCES CONFIGURE_DEPENDS features/*.cpp)
add_library(firebot_features STATIC ${FIREBOT_FEATURES_SOURCES})
firebot_layer(firebot_features features features)
target_link_libraries(firebot_features PUBLIC firebot_datasets PRIVATE firebot_warnings)

file(GLOB FIREBOT_PLUGIN_SOURCES CONFIGURE_DEPENDS
  features/plugins/extractors/*.cpp features/plugins/descriptors/*.cpp features/plugins/matchers/*.cpp features/plugins/common/*.cpp)
add_library(firebot_plugins OBJECT ${FIREBOT_PLUGIN_SOURCES})
target_link_libraries(firebot_plugins PUBLIC firebot_features PRIVATE firebot_warnings)

# bench: the benchmark runner, metrics, ground truth, baselines, keypoint
# survey, image statistics, CNN training-patch export.
file(GLOB FIREBOT_BENCH_SOURCES CONFIGURE_DEPENDS bench/*.cpp)
add_library(firebot_bench STATIC ${FIREBOT_BENCH_SOURCES})
firebot_layer(firebot_bench bench bench)
target_link_libraries(firebot_bench PUBLIC firebot_features PRIVATE firebot_warnings)

# places: place recognition for any descriptor of the factory: the
# vocabulary tree, bag-of-words vectors, the inverted-file database and the
# loop-candidate benchmark (`firebot vocab`, `firebot loops`). Below slam,
# which closes loops with it.
file(GLOB FIREBOT_PLACES_SOURCES CONFIGURE_DEPENDS places/*.cpp)
add_library(firebot_places STATIC ${FIREBOT_PLACES_SOURCES})
firebot_layer(firebot_places places places)
target_link_libraries(firebot_places PUBLIC firebot_features PRIVATE firebot_warnings)

# slam: stereo(-inertial) SLAM on the feature layer's pipeline and frame
# preparation: frontend, tracking, local mapping, atlas, optimisation, the
# trajectory/map outputs and their evaluation. Beside bench, never above it.
file(GLOB FIREBOT_SLAM_SOURCES CONFIGURE_DEPENDS slam/*.cpp)
add_library(firebot_slam STATIC ${FIREBOT_SLAM_SOURCES})
firebot_layer(firebot_slam slam slam)
target_link_libraries(firebot_slam PUBLIC firebot_places Ceres::ceres PRIVATE firebot_warnings)

# calib: calibrating a rig from its recordings (`firebot calib stereo|imu|
# cam-imu`): circle-grid detection and stereo calibration with the thesis's
# quality numbers, Allan variance and six-position IMU calibration, the
# camera-IMU rotation and time offset. Above slam, whose IMU and tracking
# pieces it reuses.
file(GLOB FIREBOT_CALIB_SOURCES CONFIGURE_DEPENDS calib/*.cpp)
add_library(firebot_calib STATIC ${FIREBOT_CALIB_SOURCES})
firebot_layer(firebot_calib calib calib)
target_link_libraries(firebot_calib PUBLIC firebot_slam PRIVATE firebot_warnings)

# reports: report generation from run files (may read bench's and slam's outputs),
# the realism comparison with the thesis's tables.
file(GLOB FIREBOT_REPORTS_SOURCES CONFIGURE_DEPENDS reports/*.cpp)
add_library(firebot_reports STATIC ${FIREBOT_REPORTS_SOURCES})
firebot_layer(firebot_reports reports reports)
target_link_libraries(firebot_reports PUBLIC firebot_bench firebot_calib PRIVATE firebot_warnings)

# view: the operator view (`firebot slam --serve`, `firebot view`): the web
# server (cpp-httplib), the live broadcast of a running SLAM's feed, the run
# folder's files, and the page (web/) compiled in as byte arrays, so the
# robot serves it with no network and no data folder. three.js comes from
# web/node_modules (`npm ci` in web/, scripts/setup.sh); without it the page
# is built without its 3D map and `firebot view` says so.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)  # libcpp-httplib-dev
file(GLOB FIREBOT_WEB_SOURCES CONFIGURE_DEPENDS web/src/*.js web/src/*.css)
set(FIREBOT_WEB_ASSETS "/index.html=${PROJECT_SOURCE_DIR}/web/index.html")
set(FIREBOT_WEB_DEPENDS ${PROJECT_SOURCE_DIR}/web/index.html ${FIREBOT_WEB_SOURCES})
foreach(f ${FIREBOT_WEB_SOURCES})
  get_filename_component(name ${f} NAME)
  list(APPEND FIREBOT_WEB_ASSETS "/app/${name}=${f}")
endforeach()
set(FIREBOT_THREE ${PROJECT_SOURCE_DIR}/web/node_modules/three)
set(FIREBOT_THREE_FILES build/three.module.js build/three.core.js examples/jsm/controls/OrbitControls.js)
set(FIREBOT_HAVE_THREE ON)
foreach(f ${FIREBOT_THREE_FILES})
  if(NOT EXISTS ${FIREBOT_THREE}/${f})
    set(FIREBOT_HAVE_THREE OFF)
  endif()
endforeach()
if(FIREBOT_HAVE_THREE)
  foreach(f ${FIREBOT_THREE_FILES})
    get_filename_component(name ${f} NAME)
    list(APPEND FIREBOT_WEB_ASSETS "/vendor/${name}=${FIREBOT_THREE}/${f}")
    list(APPEND FIREBOT_WEB_DEPENDS ${FIREBOT_THREE}/${f})
  endforeach()
  message(STATUS "Operator view: three.js from ${FIREBOT_THREE}")
else()
  message(WARNING "Operator view: web/node_modules/three is missing (run `npm ci` in web/): the page is built without its 3D map")
endif()
set(FIREBOT_WEB_CPP ${CMAKE_BINARY_DIR}/generated/web_assets_data.cpp)
add_custom_command(OUTPUT ${FIREBOT_WEB_CPP}
  COMMAND ${CMAKE_COMMAND} -DOUT=${FIREBOT_WEB_CPP} "-DASSETS=${FIREBOT_WEB_ASSETS}"
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  DEPENDS ${FIREBOT_WEB_DEPENDS} ${PROJECT_SOURCE_DIR}/cmake/embed_files.cmake
  COMMENT "Embedding the operator view's page"
  VERBATIM)
file(GLOB FIREBOT_VIEW_SOURCES CONFIGURE_DEPENDS view/*.cpp)
add_library(firebot_view STATIC ${FIREBOT_VIEW_SOURCES} ${FIREBOT_WEB_CPP})
set_source_files_properties(${FIREBOT_WEB_CPP} PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
firebot_layer(firebot_view view view)
target_link_libraries(firebot_view PUBLIC firebot_reports PRIVATE PkgConfig::HTTPLIB firebot_warnings)

# apps: the subcommands (apps/cmd_<name>.cpp) and the jobs only the CLI runs,
# as a library that tests can call; main.cpp alone is the executable.
file(GLOB FIREBOT_APP_SOURCES CONFIGURE_DEPENDS apps/*.cpp)
list(REMOVE_ITEM FIREBOT_APP_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/apps/main.cpp)
add_library(firebot_apps OBJECT ${FIREBOT_APP_SOURCES})
firebot_layer(firebot_apps apps apps)
target_link_libraries(firebot_apps PUBLIC firebot_view CLI11::CLI11 PRIVATE firebot_warnings)

add_executable(firebot apps/main.cpp)
target_link_libraries(firebot PRIVATE firebot_apps firebot_plugins firebot_warnings)

# ---- install -----------------------------------------------------------------
# bin/firebot and the data it reads at run time under share/firebot, in the
# same relative layout as the source tree, so core/data_paths.cpp finds them
# beside the binary (<exe_dir>/../share/firebot) wherever the prefix is moved.
install(TARGETS firebot RUNTIME DESTINATION bin)
install(FILES features/plugins/data/brief_pattern_v1.txt features/plugins/data/freak_pairs_v1.txt
        DESTINATION ${FIREBOT_DATA_SUBDIR}/features/plugins/data)
install(DIRECTORY cnn/models/ DESTINATION ${FIREBOT_DATA_SUBDIR}/cnn/models FILES_MATCHING PATTERN "*.onnx" PATTERN "*.json")
install(DIRECTORY configs/ DESTINATION ${FIREBOT_DATA_SUBDIR}/configs)
install(FILES reports/thesis_tables.json DESTINATION ${FIREBOT_DATA_SUBDIR}/reports)
install(FILES data_manifest.txt DESTINATION ${FIREBOT_DATA_SUBDIR})

# ---- tests -----------------------------------------------------------------
if(FIREBOT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(FIREBOT_BUILD_BENCHMARKS)
  add_subdirectory(bench/micro)
endif()
