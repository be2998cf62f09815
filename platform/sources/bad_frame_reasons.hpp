// The catalogue of FrameMeta::reason strings for kBadFrame (docs/sources.md
// lists them). Static storage: read() hands out these pointers, never a
// formatted string, so reporting a bad frame allocates nothing.
#pragma once

namespace handcap::platform::reason {

// Files
inline constexpr const char* kMissingFile = "missing file";
inline constexpr const char* kNotRegularFile = "not a regular file (a directory or device)";
inline constexpr const char* kUnreadable = "cannot read file";
inline constexpr const char* kEmptyFile = "empty file (0 bytes)";
inline constexpr const char* kFileTooLarge = "file too large for the frame size";
// Headers (checked before decoding)
inline constexpr const char* kNotAnImage = "not an image (unknown signature; PNG, JPEG, PGM/PPM or BMP expected)";
inline constexpr const char* kTruncatedHeader = "truncated image header";
inline constexpr const char* kCorruptHeader = "corrupt image header";
inline constexpr const char* kAbsurdDimensions = "absurd image dimensions in header";
inline constexpr const char* kOtherSize = "image size differs from the stream's";
inline constexpr const char* kSixteenBit = "16-bit image (8-bit grey or colour only)";
inline constexpr const char* kUnsupportedLayout = "unsupported image layout";
// Containers
inline constexpr const char* kTruncatedPng = "truncated PNG (chunks end before IEND)";
inline constexpr const char* kPngWithoutData = "PNG without image data (no IDAT chunk)";
inline constexpr const char* kTruncatedJpeg = "truncated JPEG (no end-of-image marker)";
inline constexpr const char* kTruncatedPixels = "truncated image (pixel data shorter than the header says)";
// Decoding
inline constexpr const char* kCorruptData = "corrupt image data (decoder failed)";
inline constexpr const char* kDecoderSize = "decoder produced another size than the header";
// Video files
inline constexpr const char* kVideoOtherSize = "video frame size differs from the stream's";
inline constexpr const char* kVideoFormat = "video frame is not 8-bit grey or colour";
inline constexpr const char* kVideoDecode = "video decoder error";
// Cameras
inline constexpr const char* kShortBuffer = "short capture buffer (truncated frame)";
inline constexpr const char* kEmptyBuffer = "empty capture buffer (0 bytes)";
inline constexpr const char* kDriverError = "driver flagged the buffer as corrupt";
inline constexpr const char* kCameraFrameError = "camera reported a frame error";
inline constexpr const char* kUnknownBuffer = "driver returned an unknown buffer";
// Generic
inline constexpr const char* kPreloadedBad = "bad frame recorded in the preloaded stream";

}  // namespace handcap::platform::reason
