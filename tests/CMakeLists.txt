# Unit tests: one GoogleTest binary per area (tests/unit/test_<area>*.cpp are
# grouped by the part before the first '_' after "test_"); every TEST is its
# own CTest test so failures name the case.
find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB HANDCAP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.cpp)
add_library(handcap_test_support STATIC ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
target_include_directories(handcap_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handcap_test_support PUBLIC handcap_engine GTest::gtest PRIVATE handcap_options)
target_compile_definitions(handcap_test_support PUBLIC
  HANDCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}" HANDCAP_BINARY="$<TARGET_FILE:handcap>")

add_executable(handcap_tests ${HANDCAP_TEST_SOURCES})
target_link_libraries(handcap_tests PRIVATE handcap_test_support handcap_engine handcap_platform GTest::gtest_main handcap_options)
add_dependencies(handcap_tests handcap)
gtest_discover_tests(handcap_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120
  PROPERTIES TIMEOUT 300)

if(HANDCAP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB HANDCAP_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  if(HANDCAP_BENCH_SOURCES)
    add_executable(handcap_microbench ${HANDCAP_BENCH_SOURCES})
    target_link_libraries(handcap_microbench PRIVATE handcap_engine benchmark::benchmark benchmark::benchmark_main handcap_options)
  endif()
endif()
