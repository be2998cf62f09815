# The engine: hand model and formats, configuration space, global pose (ICP,
# factorization), articulation filter, tracker, pipeline, synthesis, evaluation.
file(GLOB_RECURSE HANDCAP_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)

# Shipped data compiled in (provenance: engine/data/PROVENANCE.md).
set(_embedded ${CMAKE_CURRENT_BINARY_DIR}/embedded)
handcap_embed_file(${_embedded}/hand_default.cpp hand_default_json ${CMAKE_CURRENT_SOURCE_DIR}/data/hand_default.json)
handcap_embed_file(${_embedded}/space.cpp space_json ${CMAKE_CURRENT_SOURCE_DIR}/data/space.json)

add_library(handcap_engine STATIC ${HANDCAP_ENGINE_SOURCES} ${_embedded}/hand_default.cpp ${_embedded}/space.cpp)
target_include_directories(handcap_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handcap_engine
  PUBLIC handcap_kernels handcap_platform Eigen3::Eigen opencv_core opencv_imgproc TBB::tbb nlohmann_json::nlohmann_json fmt::fmt
  PRIVATE handcap_options spdlog::spdlog)
