// Data shipped in the repository and compiled into the engine (see
// engine/data/PROVENANCE.md), so the product needs no files at run time.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>

namespace handcap::embedded {

std::string_view hand_default_json();  // engine/data/hand_default.json (the spec's example)
std::string_view space_json();         // engine/data/space.json (learned configuration space)

// The MediaPipe Hands networks of engine/data/models (PROVENANCE.md there).
enum class Network : uint8_t { kPalmDetectionFull, kPalmDetectionLite, kHandLandmarkFull, kHandLandmarkLite };
std::span<const uint8_t> network(Network which) noexcept;

}  // namespace handcap::embedded
