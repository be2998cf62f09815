# libFuzzer targets (HANDCAP_BUILD_FUZZERS=ON; the `fuzz` preset, clang 14 with
# libstdc++): one executable per input format the product reads,
# tests/fuzz/fuzz_<name>.cpp, seeded from tests/fuzz/corpus/<name>/ (and
# tests/fuzz/dict/<name>.dict). .ci/fuzz.sh builds the `handcap_fuzzers`
# target and runs each executable for a short time.
#
# The code under test is compiled here a second time, instrumented (coverage
# feedback for libFuzzer, ASan and UBSan inside the parsers themselves), as
# one small library of the readers and the frame decoding path and what they
# call - not the whole engine, whose tracker and kernels would multiply the
# build time under ASan for no coverage. A new dependency of these files shows
# up as a link error of the fuzz targets (.ci/fuzz.sh): add its source below.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "HANDCAP_BUILD_FUZZERS needs clang (libFuzzer); use the `fuzz` preset (clang-14)")
endif()

set(HANDCAP_FUZZ_SANITIZE -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)

add_library(handcap_fuzz_subject STATIC
  # Readers: hand.json, sequence.json, pose CSV, 2-D keypoints.
  ${PROJECT_SOURCE_DIR}/engine/io/csv_text.cpp
  ${PROJECT_SOURCE_DIR}/engine/io/hand_json.cpp
  ${PROJECT_SOURCE_DIR}/engine/io/json_fields.cpp
  ${PROJECT_SOURCE_DIR}/engine/io/keypoint_csv.cpp
  ${PROJECT_SOURCE_DIR}/engine/io/pose_csv.cpp
  ${PROJECT_SOURCE_DIR}/engine/io/sequence_json.cpp
  ${PROJECT_SOURCE_DIR}/engine/io/text_file.cpp
  ${PROJECT_SOURCE_DIR}/engine/model/hand_model.cpp
  ${PROJECT_SOURCE_DIR}/engine/model/pose.cpp
  # What the pose CSV target draws its rows with: the model rasteriser and kernels.
  ${PROJECT_SOURCE_DIR}/engine/model/hand_raster.cpp
  ${PROJECT_SOURCE_DIR}/engine/model/kinematics.cpp
  ${PROJECT_SOURCE_DIR}/kernels/raster/depth_raster.cpp
  ${PROJECT_SOURCE_DIR}/kernels/raster/label_raster.cpp
  ${PROJECT_BINARY_DIR}/engine/embedded/hand_default.cpp
  # Frames: header checks, GreyFrameDecoder, GreyDecoder (PNG/JPEG/PNM/BMP),
  # and the frame sources' pattern code.
  ${PROJECT_SOURCE_DIR}/platform/image/grey_decoder.cpp
  ${PROJECT_SOURCE_DIR}/platform/image/jpeg_codec.cpp
  ${PROJECT_SOURCE_DIR}/platform/image/png_codec.cpp
  ${PROJECT_SOURCE_DIR}/platform/image/raw_codecs.cpp
  ${PROJECT_SOURCE_DIR}/platform/sources/image_decoder.cpp
  ${PROJECT_SOURCE_DIR}/platform/sources/image_header.cpp
  ${PROJECT_SOURCE_DIR}/platform/sources/image_list_source.cpp
  ${PROJECT_SOURCE_DIR}/platform/sources/frame_pattern.cpp
  ${PROJECT_SOURCE_DIR}/platform/sources/frame_budget.cpp
  # What image_list_source.cpp checks outputs against (same_file) and what
  # that registers its temporary files with.
  ${PROJECT_SOURCE_DIR}/platform/files/output_file.cpp
  ${PROJECT_SOURCE_DIR}/platform/terminal/signals.cpp
  ${PROJECT_SOURCE_DIR}/platform/clock/monotonic_clock.cpp)
target_include_directories(handcap_fuzz_subject PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_options(handcap_fuzz_subject PRIVATE -fsanitize=fuzzer-no-link ${HANDCAP_FUZZ_SANITIZE} -g)
target_link_libraries(handcap_fuzz_subject
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json fmt::fmt PNG::PNG JPEG::JPEG opencv_core opencv_imgproc
  PRIVATE handcap_options)

set(HANDCAP_FUZZ_TARGETS hand_json sequence_json pose_csv keypoint_csv grey_decoder)
add_custom_target(handcap_fuzzers)
foreach(name IN LISTS HANDCAP_FUZZ_TARGETS)
  add_executable(fuzz_${name} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
  target_compile_options(fuzz_${name} PRIVATE ${HANDCAP_FUZZ_SANITIZE} -g)
  target_link_libraries(fuzz_${name} PRIVATE handcap_fuzz_subject handcap_options)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer ${HANDCAP_FUZZ_SANITIZE})
  # Next to each other in the build folder: build/fuzz/tests/fuzz/fuzz_<name>.
  set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  add_dependencies(handcap_fuzzers fuzz_${name})
endforeach()
