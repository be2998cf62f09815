"""The Python module `handcap` (python/handcap_module.cpp), run by ctest
(Python.Module): frames as NumPy arrays in, results as NumPy arrays out, the
same numbers as `handcap track` on the same sequence."""
import csv
import os
import subprocess
import threading

import numpy as np
import pytest

import handcap

BINARY = os.environ["HANDCAP_BINARY"]


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    root = tmp_path_factory.mktemp("seq")
    seq = str(root / "seq")
    subprocess.run([BINARY, "-q", "synth", seq, "--frames", "12", "--seed", "5", "--size", "320x240"], check=True)
    out = str(root / "track.csv")
    subprocess.run([BINARY, "-q", "track", seq, "--out", out], check=True)
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    return seq, rows


def track(seq, rgb=True, threads=2, frame_of=lambda f: f):
    source = handcap.Source(seq, rgb=rgb)
    settings = source.tracker_settings()
    settings.threads = threads
    tracker = handcap.Tracker(settings)
    return [tracker.process(frame_of(frame), index) for index, frame in source]


def test_tracks_like_the_program(sequence):
    seq, rows = sequence
    results = track(seq)
    assert len(results) == len(rows) == 12
    for r, row in zip(results, rows):
        assert r.frame == int(row["frame"])
        assert r.status == row["status"]
        for value, field in zip(r.pose, handcap.POSE_FIELDS):
            assert value == pytest.approx(float(row[field]), abs=1e-4), field
        for value, name in zip(r.joints, handcap.JOINT_NAMES):
            assert value == pytest.approx(float(row[name]), abs=1e-4), name
        assert r.keypoints.shape == (21, 2)
        assert r.keypoints[:, 0] == pytest.approx([float(row[f"k{k}_u"]) for k in range(21)], abs=1e-3)
    assert sum(r.status == "ok" for r in results) >= 10


def test_grey_rgb_strided_and_threads_agree(sequence):
    seq, _ = sequence
    base = track(seq)
    variants = [
        track(seq, rgb=False),
        track(seq, threads=1),
        # A view into a wider array: rows further apart than the width.
        track(seq, frame_of=lambda f: np.pad(f, ((0, 0), (0, 40), (0, 0)))[:, :320]),
    ]
    for other in variants:
        for a, b in zip(base, other):
            assert a.status == b.status
            assert np.array_equal(a.pose, b.pose)
            assert np.array_equal(a.joints, b.joints)


def test_trackers_in_two_threads_give_what_each_gives_alone(sequence):
    seq, _ = sequence
    alone = track(seq)
    results = [None, None]

    def run(i):
        results[i] = track(seq)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for res in results:
        assert [r.status for r in res] == [r.status for r in alone]
        assert all(np.array_equal(a.joints, b.joints) for a, b in zip(res, alone))


def test_bad_frames_and_bad_settings():
    settings = handcap.TrackerSettings()
    settings.width, settings.height = 64, 48
    settings.keypoints = "off"
    tracker = handcap.Tracker(settings)
    grey = np.zeros((48, 64), np.uint8)
    assert tracker.process(grey, 0).status != "bad_frame"
    assert tracker.process(np.zeros((40, 64), np.uint8), 1).status == "bad_frame"
    with pytest.raises(TypeError):
        tracker.process(grey.astype(np.float32), 2)
    with pytest.raises(ValueError):
        tracker.process(np.zeros((48, 64, 4), np.uint8), 3)
    with pytest.raises(ValueError):
        tracker.process(np.zeros((48, 128), np.uint8)[:, ::2], 4)
    with pytest.raises(ValueError):
        settings.keypoints = "sometimes"
    settings.width = 8
    with pytest.raises(handcap.Error) as e:
        handcap.Tracker(settings)
    assert e.value.exit_code == 3
    with pytest.raises(handcap.Error) as e:
        handcap.Source("/nonexistent/seq")
    assert e.value.exit_code == 3
    assert handcap.__version__.count(".") == 2
