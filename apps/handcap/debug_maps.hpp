// handcap track --debug-maps DIR: pictures of what the tracker sees, for a
// person to judge. Every `every`-th frame becomes DIR/frame_NNNNNN.png, four
// panels side by side: the frame (the region of interest boxed), the hand
// probability of the colour model (real scenes; black on the clean-background
// path), the silhouette, and the edges (white) over the smoothed frame.
#pragma once

#include <string>

#include "engine/tracker/track_loop.hpp"

namespace handcap::app {

// The TrackOptions::inspect_maps hook writing those pictures. Write failures
// are reported once on the log (a warning) and stop further pictures; they
// never end the run. Creates DIR (throws OutputError when it cannot).
decltype(TrackOptions::inspect_maps) debug_maps_writer(const std::string& dir, int every);

}  // namespace handcap::app
