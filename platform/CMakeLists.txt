# Platform layer: frame sources (sequence files, video, V4L2, libcamera),
# clocks, threads, terminal and network sinks.
file(GLOB_RECURSE HANDCAP_PLATFORM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT HANDCAP_WITH_LIBCAMERA)
  list(FILTER HANDCAP_PLATFORM_SOURCES EXCLUDE REGEX ".*/libcamera/libcamera_backend\\.cpp$")
endif()
add_library(handcap_platform STATIC ${HANDCAP_PLATFORM_SOURCES})
target_include_directories(handcap_platform PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handcap_platform
  PUBLIC handcap_kernels ${OpenCV_LIBS} fmt::fmt spdlog::spdlog Threads::Threads
  PRIVATE handcap_options)
if(HANDCAP_WITH_LIBCAMERA)
  target_link_libraries(handcap_platform PRIVATE PkgConfig::LIBCAMERA)
  target_compile_definitions(handcap_platform PUBLIC HANDCAP_WITH_LIBCAMERA=1)
endif()
