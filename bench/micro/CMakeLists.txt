# Google Benchmark micro-benchmarks: one executable, one file per topic
# (bench/micro/bench_<topic>.cpp). Build with -DFIREBOT_BUILD_BENCHMARKS=ON,
# run with scripts/bench_micro.sh.
find_package(benchmark REQUIRED)
file(GLOB FIREBOT_MICRO_SOURCES CONFIGURE_DEPENDS bench_*.cpp)
if(FIREBOT_MICRO_SOURCES)
  add_executable(firebot_micro ${FIREBOT_MICRO_SOURCES} ${CMAKE_SOURCE_DIR}/tests/feature_fixtures.cpp)
  # The benchmarks share the tests' fixtures (tests/feature_fixtures.h).
  firebot_layer(firebot_micro micro tests)
  # firebot_slam: the SLAM's stages (bench_slam.cpp).
  target_link_libraries(firebot_micro PRIVATE firebot_bench firebot_slam firebot_plugins benchmark::benchmark_main
                                              firebot_warnings)
endif()
