#!/usr/bin/env python3
"""Extracts the MediaPipe Hands networks that handcap ships from the npm
package @mediapipe/hands@0.4.1675469240 (Apache-2.0), and checks them
against SHA256SUMS beside this script.

    python3 engine/data/models/extract_models.py [TARBALL]

Without TARBALL it runs `npm pack @mediapipe/hands@0.4.1675469240` in a
temporary folder. hand_landmark_{full,lite}.tflite are files of the package;
palm_detection_{full,lite}.tflite are stored inside
hands_solution_packed_assets.data at the offsets that
hands_solution_packed_assets_loader.js lists. Nothing is written unless every
file matches its checksum."""
import hashlib, json, os, re, subprocess, sys, tarfile, tempfile

PACKAGE = "@mediapipe/hands@0.4.1675469240"
HERE = os.path.dirname(os.path.abspath(__file__))
WANTED = ["hand_landmark_full.tflite", "hand_landmark_lite.tflite",
          "palm_detection_full.tflite", "palm_detection_lite.tflite"]


def main():
    sums = dict(reversed(line.split()) for line in open(os.path.join(HERE, "SHA256SUMS")) if line.strip())
    with tempfile.TemporaryDirectory() as tmp:
        tarball = sys.argv[1] if len(sys.argv) > 1 else None
        if tarball is None:
            name = subprocess.run(["npm", "pack", "--silent", PACKAGE], cwd=tmp, check=True,
                                  capture_output=True, text=True).stdout.strip().splitlines()[-1]
            tarball = os.path.join(tmp, name)
        with tarfile.open(tarball) as tar:
            member = lambda n: tar.extractfile("package/" + n).read()
            if json.loads(member("package.json"))["license"] != "Apache-2.0":
                sys.exit("unexpected licence in the package")
            files = {n: member(n) for n in WANTED if n.startswith("hand_landmark")}
            loader = member("hands_solution_packed_assets_loader.js").decode()
            packed = member("hands_solution_packed_assets.data")
        for m in re.finditer(r'"filename":\s*"([^"]+)",\s*"start":\s*(\d+),\s*"end":\s*(\d+)', loader):
            base = m.group(1).rsplit("/", 1)[-1]
            if base in WANTED:
                files[base] = packed[int(m.group(2)):int(m.group(3))]
        for n in WANTED:
            digest = hashlib.sha256(files[n]).hexdigest()
            if sums.get(n) != digest:
                sys.exit(f"{n}: sha256 {digest} does not match SHA256SUMS")
        for n in WANTED:
            path = os.path.join(HERE, n)
            with open(path + ".tmp", "wb") as f:
                f.write(files[n])
            os.replace(path + ".tmp", path)
            print("wrote", path, file=sys.stderr)


if __name__ == "__main__":
    main()
