# Pure image and likelihood kernels: no model knowledge, no allocation after
# configure. SIMD kernels (Highway, run-time dispatch) sit beside scalar references.
file(GLOB_RECURSE HANDCAP_KERNELS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(handcap_kernels STATIC ${HANDCAP_KERNELS_SOURCES})
target_include_directories(handcap_kernels PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(handcap_kernels PUBLIC hwy::hwy PRIVATE handcap_options)
# Scalar references and SIMD kernels must round identically (see
# kernels/likelihood/edge_search.hpp): no contraction of a*b+c into FMA.
target_compile_options(handcap_kernels PRIVATE -ffp-contract=off)
