# Platform layer: frame sources (sequence files, video, V4L2, libcamera),
# clocks, threads, terminal. The result sinks (platform/sinks) are their own
# library over the engine's results (platform/sinks/CMakeLists.txt).
file(GLOB_RECURSE HANDCAP_PLATFORM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# The video plug-in is its own module (below), not part of the static library.
list(FILTER HANDCAP_PLATFORM_SOURCES EXCLUDE REGEX ".*/video/plugin/.*")
list(FILTER HANDCAP_PLATFORM_SOURCES EXCLUDE REGEX ".*/platform/sinks/.*")
# Clocks and threads are their own small library: the pipeline engine
# (engine/pipeline) needs them and nothing else of the platform.
file(GLOB HANDCAP_PLATFORM_CORE_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/clock/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/thread/*.cpp)
list(REMOVE_ITEM HANDCAP_PLATFORM_SOURCES ${HANDCAP_PLATFORM_CORE_SOURCES})
add_library(handcap_platform_core STATIC ${HANDCAP_PLATFORM_CORE_SOURCES})
target_include_directories(handcap_platform_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handcap_platform_core PUBLIC Threads::Threads PRIVATE handcap_options)
if(NOT HANDCAP_WITH_LIBCAMERA)
  list(FILTER HANDCAP_PLATFORM_SOURCES EXCLUDE REGEX ".*/libcamera/libcamera_backend\\.cpp$")
endif()
add_library(handcap_platform STATIC ${HANDCAP_PLATFORM_SOURCES})
target_include_directories(handcap_platform PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handcap_platform
  PUBLIC handcap_platform_core handcap_kernels opencv_core opencv_imgproc fmt::fmt spdlog::spdlog Threads::Threads
  PRIVATE handcap_options PNG::PNG JPEG::JPEG ${CMAKE_DL_LIBS})
# Where an installed handcap looks for its video plug-in (platform/video/video_io.hpp).
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/video/video_io.cpp PROPERTIES COMPILE_DEFINITIONS
  HANDCAP_VIDEO_PLUGIN_INSTALL_DIR="${CMAKE_INSTALL_FULL_LIBDIR}/handcap")
if(HANDCAP_WITH_LIBCAMERA)
  target_link_libraries(handcap_platform PRIVATE PkgConfig::LIBCAMERA)
  target_compile_definitions(handcap_platform PUBLIC HANDCAP_WITH_LIBCAMERA=1)
endif()

# libhandcap_video.so: video files through OpenCV videoio (FFMPEG, GStreamer),
# dlopen()ed by platform/video/video_io.cpp on first use so that nothing else
# pays for loading ffmpeg and GStreamer. Output next to the handcap executable
# (both in ${PROJECT_BINARY_DIR}), where the loader looks first.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc videoio)
add_library(handcap_video MODULE ${CMAKE_CURRENT_SOURCE_DIR}/video/plugin/opencv_video_plugin.cpp)
target_include_directories(handcap_video PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(handcap_video PRIVATE opencv_videoio opencv_imgproc opencv_core handcap_options)
set_target_properties(handcap_video PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
install(TARGETS handcap_video LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/handcap)
