cmake_minimum_required(VERSION 3.20)
project(firebot VERSION 0.1.0 LANGUAGES CXX)

# ---- options ---------------------------------------------------------------
option(FIREBOT_BUILD_TESTS "Build the Catch2 test suite" ON)
option(FIREBOT_BUILD_BENCHMARKS "Build the Google Benchmark micro-benchmarks" OFF)
option(FIREBOT_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(FIREBOT_WERROR "Treat compiler warnings as errors" OFF)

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

if(FIREBOT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- dependencies (all Debian packages, see scripts/setup.sh) --------------
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d dnn)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)  # datasets/png_writer.cpp (zlib1g-dev, pulled in by libopencv-dev)

# ---- firebot_core: frames, AGC, masks, calibration, dataset I/O, registry ---
# Sources are globbed per folder so that adding a file (a plugin, a module)
# never needs an edit here; CONFIGURE_DEPENDS re-globs on every build.
file(GLOB FIREBOT_CORE_SOURCES CONFIGURE_DEPENDS core/*.cpp datasets/*.cpp datasets/sim/*.cpp bench/*.cpp reports/*.cpp)
add_library(firebot_core STATIC ${FIREBOT_CORE_SOURCES})
target_include_directories(firebot_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(firebot_core
  PUBLIC ${OpenCV_LIBS} Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE ZLIB::ZLIB firebot_warnings)
target_compile_definitions(firebot_core PUBLIC FIREBOT_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
# The simulator's 8-lane ray packets pass AVX vectors only between always-
# inlined functions: GCC's note on the AVX calling convention never applies.
set_source_files_properties(datasets/sim/sim_scene_packets.cpp PROPERTIES COMPILE_OPTIONS -Wno-psabi)

# ---- firebot_plugins: extractors, descriptors, matchers ---------------------
# plugins/common/ holds code that several plugins share (e.g. SURF's integral-
# image filters used by both its detector and its descriptor).
# An OBJECT library: every plugin's object file is linked into each consumer,
# so the static registrars inside them always run (a static archive would let
# the linker drop them because nothing references them by name).
file(GLOB FIREBOT_PLUGIN_SOURCES CONFIGURE_DEPENDS
  plugins/extractors/*.cpp plugins/descriptors/*.cpp plugins/matchers/*.cpp plugins/common/*.cpp)
add_library(firebot_plugins OBJECT ${FIREBOT_PLUGIN_SOURCES})
target_link_libraries(firebot_plugins PUBLIC firebot_core PRIVATE firebot_warnings)

# ---- the firebot executable ------------------------------------------------
file(GLOB FIREBOT_APP_SOURCES CONFIGURE_DEPENDS apps/*.cpp)
add_executable(firebot ${FIREBOT_APP_SOURCES})
target_link_libraries(firebot PRIVATE firebot_core firebot_plugins CLI11::CLI11 firebot_warnings)

# ---- tests -----------------------------------------------------------------
if(FIREBOT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(FIREBOT_BUILD_BENCHMARKS)
  add_subdirectory(bench/micro)
endif()
