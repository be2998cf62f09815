# handcap: real-time hand motion capture (Lin, Wu & Huang) as a streaming engine.
# Top level: kernels (pure image/likelihood kernels), engine (model, pose, filter,
# tracker, pipeline), platform (sources, clocks, threads; sinks above the engine),
# apps (thin mains), tests.
cmake_minimum_required(VERSION 3.25)
project(handcap VERSION 0.1.0 DESCRIPTION "Hand motion capture engine" LANGUAGES C CXX ASM)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(HANDCAP_WERROR "Treat warnings as errors (CI)" OFF)
option(HANDCAP_BUILD_TESTS "Build unit tests" ON)
option(HANDCAP_BUILD_BENCHMARKS "Build Google Benchmark micro-benchmarks" ON)
option(HANDCAP_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(HANDCAP_WITH_PYTHON "Build the Python module (needs python3-dev and python3-pybind11; not in cross or sanitizer builds)" ON)
option(HANDCAP_WITH_LIBCAMERA "Build the libcamera source (needs libcamera 0.0.3)" ON)
set(HANDCAP_SANITIZE "" CACHE STRING "Sanitizers: empty, 'address;undefined' or 'thread'")

include(GNUInstallDirs)
include(cmake/HandcapOptions.cmake)

find_program(HANDCAP_CCACHE ccache)
if(HANDCAP_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${HANDCAP_CCACHE})
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# Only core and imgproc are linked into handcap and the tests: imgcodecs and
# videoio drag in ~200 shared libraries (GDAL, ffmpeg, GStreamer, ...) that
# cost every process start ~0.5 s in the dynamic loader. Images are decoded by
# platform/image (libpng, libjpeg); videoio lives in the plug-in
# libhandcap_video.so (platform/CMakeLists.txt), loaded on first use.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)
find_package(PNG 1.6 REQUIRED)
find_package(JPEG REQUIRED)
find_package(TBB REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(hwy REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
if(HANDCAP_WITH_LIBCAMERA)
  pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
endif()
# MQTT 3.1.1 client for the results sink (platform/sinks/mqtt_sink.hpp).
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto)

# The public API's version header (include/handcap/handcap.hpp includes it).
configure_file(cmake/version.hpp.in ${PROJECT_BINARY_DIR}/include/handcap/version.hpp @ONLY)

add_subdirectory(kernels)
add_subdirectory(engine)
add_subdirectory(platform)
add_subdirectory(platform/sinks)
add_subdirectory(apps)
include(cmake/HandcapInstall.cmake)
if(HANDCAP_WITH_PYTHON AND NOT CMAKE_CROSSCOMPILING AND NOT HANDCAP_SANITIZE)
  add_subdirectory(python)
endif()

if(HANDCAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# libFuzzer targets (tests/fuzz, the `fuzz` preset; .ci/fuzz.sh runs them).
# Independent of HANDCAP_BUILD_TESTS: the fuzz preset builds no unit tests.
if(HANDCAP_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
