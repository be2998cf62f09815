// Tracks a sequence folder, a video file or a camera with the installed
// handcap library and prints one pose CSV row per frame (formats.md section
// 3: frame, pose, the 20 joint angles, status) on stdout.
//
//   track_sequence INPUT        e.g. seq/ (handcap synth), file:clip.mp4, v4l2:/dev/video0
//
// Exit codes as handcap's: 0 done, 2 usage, 3 bad input, 4 device.
#include <cstdio>
#include <string>

#include <handcap/handcap.hpp>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s INPUT (a sequence folder or a source spec)\n", argv[0]);
    return 2;
  }
  try {
    handcap::Source source;
    source.open(argv[1], handcap::PixelFormat::kRgb8);
    handcap::Tracker tracker;
    tracker.configure(source.tracker_settings());

    std::printf("frame,tx,ty,s,qw,qx,qy,qz");
    for (int j = 0; j < handcap::kJointCount; ++j) std::printf(",%s", handcap::joint_name(j));
    std::printf(",status\n");
    handcap::Frame frame;
    handcap::HandResult r;
    for (;;) {
      const handcap::ReadStatus st = source.read(frame);
      if (st == handcap::ReadStatus::kEnd || st == handcap::ReadStatus::kDeviceLost) break;
      if (st == handcap::ReadStatus::kTimeout) continue;
      if (st == handcap::ReadStatus::kBadFrame)
        tracker.skip(frame.index, r);
      else
        tracker.process(frame, r);
      const handcap::HandPose& p = r.pose;
      std::printf("%llu,%.4f,%.4f,%.6f,%.8f,%.8f,%.8f,%.8f", static_cast<unsigned long long>(r.frame), p.tx, p.ty,
                  p.s, p.qw, p.qx, p.qy, p.qz);
      for (double a : r.joints_deg) std::printf(",%.4f", a);
      std::printf(",%s\n", handcap::to_string(r.status));
    }
    return std::fflush(stdout) == 0 ? 0 : 5;
  } catch (const handcap::Error& e) {
    std::fprintf(stderr, "track_sequence: %s\n", e.what());
    return e.exit_code();
  }
}
