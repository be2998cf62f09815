"""Tracks a hand in a video with handcap's Python module and writes the video
with the 21 keypoints drawn.  PYTHONPATH=build/release/python python3
examples/python/track_video.py clip.mp4 out.mp4  (needs python3-opencv)."""
import sys

import cv2
import handcap

video = cv2.VideoCapture(sys.argv[1])
w, h = int(video.get(cv2.CAP_PROP_FRAME_WIDTH)), int(video.get(cv2.CAP_PROP_FRAME_HEIGHT))
settings = handcap.TrackerSettings()
settings.width, settings.height = w, h          # keypoints 'on': the hand networks start it
tracker = handcap.Tracker(settings)
out = cv2.VideoWriter(sys.argv[2], cv2.VideoWriter_fourcc(*"mp4v"), video.get(cv2.CAP_PROP_FPS) or 30, (w, h))
index = 0
while (ok_bgr := video.read())[0]:
    bgr = ok_bgr[1]
    result = tracker.process(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), index)
    if result.status in ("ok", "lost"):
        for u, v in result.keypoints:
            cv2.circle(bgr, (int(u), int(v)), 3, (0, 255, 0), -1)
    out.write(bgr)
    print(index, result.status, file=sys.stderr)
    index += 1
