# Unit tests: one GoogleTest binary per area (tests/unit/test_<area>*.cpp are
# grouped by the part before the first '_' after "test_"); every TEST is its
# own CTest test so failures name the case.
find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB HANDCAP_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.cpp)
# The pipeline engine's tests (rings, pools, stage threads) are their own
# binary over handcap_pipeline alone: the ThreadSanitizer job builds just them.
file(GLOB HANDCAP_PIPELINE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_pipeline_*.cpp)
list(REMOVE_ITEM HANDCAP_TEST_SOURCES ${HANDCAP_PIPELINE_TEST_SOURCES})
add_library(handcap_test_support STATIC ${CMAKE_CURRENT_SOURCE_DIR}/support/test_support.cpp)
target_include_directories(handcap_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handcap_test_support PUBLIC handcap_engine GTest::gtest PRIVATE handcap_options)
# Cross builds (toolchains/aarch64-linux-gnu.cmake): tests start the program from
# a shell, which cannot exec a foreign binary, so they get a wrapper running it
# through CMAKE_CROSSCOMPILING_EMULATOR (qemu-aarch64).
set(HANDCAP_TEST_BINARY "$<TARGET_FILE:handcap>")
if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
  list(JOIN CMAKE_CROSSCOMPILING_EMULATOR "' '" _handcap_emulator)
  set(HANDCAP_TEST_BINARY ${CMAKE_CURRENT_BINARY_DIR}/handcap-emulated)
  file(GENERATE OUTPUT ${HANDCAP_TEST_BINARY}
    CONTENT "#!/bin/sh\nexec '${_handcap_emulator}' '$<TARGET_FILE:handcap>' \"$@\"\n"
    FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
endif()
target_compile_definitions(handcap_test_support PUBLIC
  HANDCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}" HANDCAP_BINARY="${HANDCAP_TEST_BINARY}")

add_executable(handcap_tests ${HANDCAP_TEST_SOURCES})
# PNG::PNG, JPEG::JPEG: test_platform_image.cpp writes the PNG layouts and the
# CMYK JPEGs the product does not.
# handcap::handcap: test_api.cpp uses the public API through libhandcap.so.
target_link_libraries(handcap_tests PRIVATE handcap_test_support handcap_sinks handcap_engine handcap_platform handcap::handcap
  GTest::gtest_main PNG::PNG JPEG::JPEG handcap_options)
add_dependencies(handcap_tests handcap)
# The test binary loads the video plug-in from the build folder
# (tests/support/test_support.cpp points platform/video at it).
target_compile_definitions(handcap_test_support PRIVATE HANDCAP_VIDEO_PLUGIN_PATH="$<TARGET_FILE:handcap_video>")
# Under user-mode QEMU (cross builds) every test runs 3-15 times slower; the
# heaviest (Calibration.RecoversSegmentLengthsOfRandomHands) takes minutes.
set(_handcap_test_timeout 300)
if(CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR)
  set(_handcap_test_timeout 1200)
endif()
gtest_discover_tests(handcap_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120
  PROPERTIES TIMEOUT ${_handcap_test_timeout})

add_executable(handcap_pipeline_tests ${HANDCAP_PIPELINE_TEST_SOURCES})
target_link_libraries(handcap_pipeline_tests PRIVATE handcap_pipeline GTest::gtest_main handcap_options)
gtest_discover_tests(handcap_pipeline_tests DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 120
  PROPERTIES TIMEOUT ${_handcap_test_timeout})

if(HANDCAP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB HANDCAP_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
  if(HANDCAP_BENCH_SOURCES)
    add_executable(handcap_microbench ${HANDCAP_BENCH_SOURCES})
    target_link_libraries(handcap_microbench PRIVATE handcap_engine benchmark::benchmark benchmark::benchmark_main handcap_options)
  endif()
endif()

# Heap allocations counted from outside the process (issue 7): an LD_PRELOAD
# shim counts every malloc/calloc/realloc/aligned_alloc/posix_memalign/memalign
# and operator new of `handcap bench` from main on, for 300 and 900 replayed
# frames with the same pre-render; the difference must stay a small constant
# (the JSON report's number formatting moves it by one or two). What libraries
# allocate while they load is left out: libhwy calibrates its timer then, and
# the count varies by hundreds with the machine's load. Not under the
# sanitizers (they interpose the allocator themselves) nor under an emulator
# (LD_PRELOAD would reach qemu, not the program).
if(NOT HANDCAP_SANITIZE AND NOT (CMAKE_CROSSCOMPILING AND CMAKE_CROSSCOMPILING_EMULATOR))
  add_library(handcap_alloc_count MODULE ${CMAKE_CURRENT_SOURCE_DIR}/tools/alloc_count/alloc_count.cpp)
  target_link_libraries(handcap_alloc_count PRIVATE handcap_options ${CMAKE_DL_LIBS})
  set_target_properties(handcap_alloc_count PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  add_test(NAME AllocCount.BenchAllocationsDoNotGrowWithTheFrameCount
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tools/alloc_count/check_alloc_growth.sh
            $<TARGET_FILE:handcap> $<TARGET_FILE:handcap_alloc_count> 300 900 20)
  # About 12 s on 2 cores (both runs): not labelled slow.
  set_tests_properties(AllocCount.BenchAllocationsDoNotGrowWithTheFrameCount PROPERTIES TIMEOUT 900)
  # The same with the threads pinned, as a paced run is by default (the
  # workers are pinned before the first frame: nothing per frame).
  add_test(NAME AllocCount.PinnedBenchAllocationsDoNotGrowWithTheFrameCount
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tools/alloc_count/check_alloc_growth.sh
            $<TARGET_FILE:handcap> $<TARGET_FILE:handcap_alloc_count> 300 900 20 --pin on)
  set_tests_properties(AllocCount.PinnedBenchAllocationsDoNotGrowWithTheFrameCount PROPERTIES TIMEOUT 900)
  # The colour path (bench --source: RGB frames in memory, the hand networks'
  # crop and letterbox, the real-scene edge stage), on frames handcap synth writes.
  add_test(NAME AllocCount.ColourPathAllocationsDoNotGrowWithTheFrameCount
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tools/alloc_count/check_alloc_colour_path.sh
            $<TARGET_FILE:handcap> $<TARGET_FILE:handcap_alloc_count>)
  set_tests_properties(AllocCount.ColourPathAllocationsDoNotGrowWithTheFrameCount PROPERTIES TIMEOUT 900)
  add_dependencies(handcap_tests handcap_alloc_count)

  # A GStreamer plug-in scanner that dies while handcap writes to it (CI's
  # aarch64 job once died so, exit 141): an LD_PRELOAD shim delays writes to
  # pipes so the scanner has always gone first. Same conditions as above.
  add_library(handcap_slow_pipe_write MODULE ${CMAKE_CURRENT_SOURCE_DIR}/tools/slow_pipe_write/slow_pipe_write.cpp)
  target_link_libraries(handcap_slow_pipe_write PRIVATE handcap_options ${CMAKE_DL_LIBS})
  set_target_properties(handcap_slow_pipe_write PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  add_test(NAME PlatformVideoPlugin.ADyingGStreamerScannerIsARefusedFileNotASignal
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/tools/slow_pipe_write/check_scanner_death.sh
            $<TARGET_FILE:handcap> $<TARGET_FILE:handcap_slow_pipe_write>)
  set_tests_properties(PlatformVideoPlugin.ADyingGStreamerScannerIsARefusedFileNotASignal PROPERTIES TIMEOUT 120)
  add_dependencies(handcap_tests handcap_slow_pipe_write)
endif()

# The installed package built against from outside (tests/install): not under
# the sanitizers (the example is built without them) nor in cross builds.
if(NOT HANDCAP_SANITIZE AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME Install.ExampleBuiltAgainstTheInstalledPackageTracksLikeTheProgram
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install/check_install.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(Install.ExampleBuiltAgainstTheInstalledPackageTracksLikeTheProgram PROPERTIES TIMEOUT 600)
  if(HANDCAP_PYTHON_BUILT)
    set_tests_properties(Install.ExampleBuiltAgainstTheInstalledPackageTracksLikeTheProgram PROPERTIES
      ENVIRONMENT "HANDCAP_PYTHON=${HANDCAP_PYTHON_EXECUTABLE}")
  endif()
endif()

# --mqtt against a real broker on loopback (tests/mqtt): Debian's mosquitto
# and mosquitto-clients (.ci/packages.txt). Native builds only (the broker is
# a build-machine program; an emulated handcap would time the outage wrong).
if(NOT HANDCAP_SANITIZE AND NOT CMAKE_CROSSCOMPILING)
  find_program(HANDCAP_MOSQUITTO mosquitto PATHS /usr/sbin /usr/local/sbin)
  find_program(HANDCAP_MOSQUITTO_SUB mosquitto_sub)
  find_program(HANDCAP_MOSQUITTO_PUB mosquitto_pub)
  if(HANDCAP_MOSQUITTO AND HANDCAP_MOSQUITTO_SUB AND HANDCAP_MOSQUITTO_PUB)
    add_test(NAME Mqtt.TrackPublishesEveryFrameAndOutlivesABrokerRestart
      COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/mqtt/check_mqtt.sh $<TARGET_FILE:handcap>
              ${HANDCAP_MOSQUITTO} ${HANDCAP_MOSQUITTO_SUB} ${HANDCAP_MOSQUITTO_PUB})
    set_tests_properties(Mqtt.TrackPublishesEveryFrameAndOutlivesABrokerRestart PROPERTIES TIMEOUT 180)
  else()
    message(WARNING "handcap: mosquitto or mosquitto-clients not found: the MQTT broker test is not run")
  endif()
endif()

# The Python module's tests (tests/python, pytest from Debian's python3-pytest).
if(HANDCAP_PYTHON_BUILT)
  execute_process(COMMAND ${HANDCAP_PYTHON_EXECUTABLE} -c "import pytest" RESULT_VARIABLE _pytest_rc OUTPUT_QUIET ERROR_QUIET)
  if(NOT _pytest_rc EQUAL 0)
    message(WARNING "handcap: ${HANDCAP_PYTHON_EXECUTABLE} cannot import pytest (python3-pytest): Python.Module fails")
  endif()
  add_test(NAME Python.Module COMMAND ${HANDCAP_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(Python.Module PROPERTIES TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;HANDCAP_BINARY=$<TARGET_FILE:handcap>;PYTHONDONTWRITEBYTECODE=1")
  add_dependencies(handcap_tests handcap_python)
endif()
