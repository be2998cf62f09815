#include "engine/data/embedded.hpp"

// Symbols of the assembled model files (handcap_embed_binary, engine/CMakeLists.txt).
extern "C" {
extern const uint8_t handcap_blob_hand_landmark_full[], handcap_blob_hand_landmark_full_end[];
extern const uint8_t handcap_blob_hand_landmark_lite[], handcap_blob_hand_landmark_lite_end[];
extern const uint8_t handcap_blob_palm_detection_full[], handcap_blob_palm_detection_full_end[];
extern const uint8_t handcap_blob_palm_detection_lite[], handcap_blob_palm_detection_lite_end[];
}

namespace handcap::embedded {

std::span<const uint8_t> network(Network which) noexcept {
  switch (which) {
    case Network::kPalmDetectionFull: return {handcap_blob_palm_detection_full, handcap_blob_palm_detection_full_end};
    case Network::kPalmDetectionLite: return {handcap_blob_palm_detection_lite, handcap_blob_palm_detection_lite_end};
    case Network::kHandLandmarkFull: return {handcap_blob_hand_landmark_full, handcap_blob_hand_landmark_full_end};
    case Network::kHandLandmarkLite: return {handcap_blob_hand_landmark_lite, handcap_blob_hand_landmark_lite_end};
  }
  return {};
}

}  // namespace handcap::embedded
