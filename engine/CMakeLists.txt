# The engine: hand model and formats, configuration space, global pose (ICP,
# factorization), articulation filter, tracker, pipeline, synthesis, evaluation.
file(GLOB_RECURSE HANDCAP_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
# engine/api is the public API's implementation: the shared library below.
list(FILTER HANDCAP_ENGINE_SOURCES EXCLUDE REGEX ".*/engine/api/.*")

# The staged pipeline engine (rings, frame pool, stage threads, latency
# histogram) is its own library over the platform's clocks and threads alone,
# so that it can be built and tested (ThreadSanitizer, .ci/run) without the rest.
file(GLOB HANDCAP_PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/*.cpp)
list(REMOVE_ITEM HANDCAP_ENGINE_SOURCES ${HANDCAP_PIPELINE_SOURCES})
add_library(handcap_pipeline STATIC ${HANDCAP_PIPELINE_SOURCES})
target_include_directories(handcap_pipeline PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handcap_pipeline PUBLIC handcap_platform_core TBB::tbb fmt::fmt PRIVATE handcap_options spdlog::spdlog)

# Shipped data compiled in (provenance: engine/data/PROVENANCE.md).
set(_embedded ${CMAKE_CURRENT_BINARY_DIR}/embedded)
handcap_embed_file(${_embedded}/hand_default.cpp hand_default_json ${CMAKE_CURRENT_SOURCE_DIR}/data/hand_default.json)
handcap_embed_file(${_embedded}/space.cpp space_json ${CMAKE_CURRENT_SOURCE_DIR}/data/space.json)

# The hand networks (engine/data/models/PROVENANCE.md), assembled into the
# library as they are (.incbin), so the binary reads no model file at run time.
handcap_embed_binary(${_embedded}/models.S
  hand_landmark_full ${CMAKE_CURRENT_SOURCE_DIR}/data/models/hand_landmark_full.tflite
  hand_landmark_lite ${CMAKE_CURRENT_SOURCE_DIR}/data/models/hand_landmark_lite.tflite
  palm_detection_full ${CMAKE_CURRENT_SOURCE_DIR}/data/models/palm_detection_full.tflite
  palm_detection_lite ${CMAKE_CURRENT_SOURCE_DIR}/data/models/palm_detection_lite.tflite)

# The TensorFlow Lite reader's FlatBuffers code, generated from the subset
# schema by the build machine's flatc (also in cross builds).
find_program(HANDCAP_FLATC flatc REQUIRED)
set(_generated ${CMAKE_CURRENT_BINARY_DIR}/generated)
add_custom_command(
  OUTPUT ${_generated}/engine/nn/tflite_subset_generated.h
  COMMAND ${HANDCAP_FLATC} --cpp --scoped-enums -o ${_generated}/engine/nn ${CMAKE_CURRENT_SOURCE_DIR}/nn/tflite_subset.fbs
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/nn/tflite_subset.fbs
  COMMENT "flatc: engine/nn/tflite_subset.fbs")
find_path(HANDCAP_XNNPACK_INCLUDE xnnpack.h REQUIRED)
find_library(HANDCAP_XNNPACK_LIBRARY XNNPACK REQUIRED)
find_path(HANDCAP_FLATBUFFERS_INCLUDE flatbuffers/flatbuffers.h REQUIRED)

add_library(handcap_engine STATIC ${HANDCAP_ENGINE_SOURCES} ${_embedded}/hand_default.cpp ${_embedded}/space.cpp
  ${_embedded}/models.S ${_generated}/engine/nn/tflite_subset_generated.h)
target_include_directories(handcap_engine PUBLIC ${PROJECT_SOURCE_DIR} PRIVATE ${_generated} ${HANDCAP_XNNPACK_INCLUDE} ${HANDCAP_FLATBUFFERS_INCLUDE})
target_link_libraries(handcap_engine
  PUBLIC handcap_pipeline handcap_kernels handcap_platform Eigen3::Eigen opencv_core opencv_imgproc TBB::tbb nlohmann_json::nlohmann_json fmt::fmt
  PRIVATE handcap_options spdlog::spdlog ${HANDCAP_XNNPACK_LIBRARY})

# libhandcap.so, the installed library (include/handcap/handcap.hpp): the
# public API over everything above, linked in privately. Only the API's
# symbols are exported (hidden visibility, the static archives' symbols kept
# local), so a program linking it needs none of the dependencies' headers or
# flags. handcap::handcap in the build tree as in an installed package.
add_library(handcap_lib SHARED ${CMAKE_CURRENT_SOURCE_DIR}/api/handcap_api.cpp)
add_library(handcap::handcap ALIAS handcap_lib)
target_include_directories(handcap_lib PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(handcap_lib PRIVATE handcap_engine handcap_platform handcap_options)
target_link_options(handcap_lib PRIVATE -Wl,--exclude-libs,ALL)
# Every symbol resolved at link time (a sanitizer's runtime comes with the program).
if(NOT HANDCAP_SANITIZE)
  target_link_options(handcap_lib PRIVATE -Wl,--no-undefined)
endif()
set_target_properties(handcap_lib PROPERTIES
  OUTPUT_NAME handcap EXPORT_NAME handcap
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
