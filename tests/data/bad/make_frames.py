#!/usr/bin/env python3
"""Writes the frame cases of the bad-input corpus (tests/data/bad/frames/),
each a file an image sequence of 32x24 8-bit frames can meet; cases.tsv lists
the reason the frame source must report for each. Run with /usr/bin/python3
(python3-opencv): /usr/bin/python3 tests/data/bad/make_frames.py
"""
import os
import struct
import zlib

import cv2
import numpy as np

W, H = 32, 24
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "frames")
y, x = np.mgrid[0:H, 0:W]
grey = ((x * 5 + y * 3 + 7 * 17) % 256).astype(np.uint8)


def write(name, data):
    with open(os.path.join(OUT, name), "wb") as f:
        f.write(data)


def enc(ext, img, params=()):
    ok, buf = cv2.imencode(ext, img, list(params))
    assert ok
    return buf.tobytes()


def chunks(png):
    pos, out = 8, []
    while pos + 8 <= len(png):
        n = struct.unpack(">I", png[pos:pos + 4])[0]
        out.append((png[pos + 4:pos + 8], png[pos + 8:pos + 8 + n]))
        pos += 12 + n
    return out


def build(parts):
    out = b"\x89PNG\r\n\x1a\n"
    for kind, body in parts:
        out += struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)
    return out


png = enc(".png", grey)
parts = chunks(png)
ihdr = parts[0][1]

write("truncated.png", png[: len(png) // 2])
write("zero_bytes.png", b"")
write("not_an_image.png", b"frame 12: the camera was off\n")
write("other_size.png", enc(".png", np.zeros((24, 48), np.uint8)))
write("absurd_ihdr.png", build([(b"IHDR", struct.pack(">II", 100000, 100000) + ihdr[8:])] + parts[1:]))
write("zero_width_ihdr.png", build([(b"IHDR", struct.pack(">II", 0, H) + ihdr[8:])] + parts[1:]))
write("sixteen_bit.png", enc(".png", grey.astype(np.uint16) * 256))
idat = bytearray(parts[1][1])
for i in range(2, len(idat)):
    idat[i] = 0xA5 ^ (i & 0xFF)
write("corrupt_zlib.png", build([parts[0], (b"IDAT", bytes(idat))] + parts[2:]))
write("png_without_idat.png", build([parts[0], (b"IEND", b"")]))
write("cut_signature.png", png[:5])

jpeg = bytearray(enc(".jpg", grey))
write("truncated.jpg", bytes(jpeg[: len(jpeg) * 2 // 3]))
sof = jpeg.find(b"\xff\xc0")
huge = bytearray(jpeg)
huge[sof + 5:sof + 9] = struct.pack(">HH", 60000, 60000)
write("absurd_sof.jpg", bytes(huge))

write("absurd_header.pgm", b"P5\n999999999 999999999\n255\n" + bytes(64))
write("truncated_pixels.pgm", b"P5\n32 24\n255\n" + bytes([16]) * 100)
write("sixteen_bit.pgm", b"P5\n32 24\n65535\n" + bytes([16]) * (W * H * 2))
write("ascii.pgm", b"P2\n32 24\n255\n" + b" ".join(str(v).encode() for v in grey.reshape(-1)) + b"\n")

bmp = bytearray(enc(".bmp", grey))
write("truncated.bmp", bytes(bmp[:200]))
absurd_bmp = bytearray(bmp)
absurd_bmp[18:26] = struct.pack("<ii", 1 << 30, 1 << 30)
write("absurd_header.bmp", bytes(absurd_bmp))
rle = bytearray(bmp)
rle[30:34] = struct.pack("<I", 1)  # BI_RLE8 with the same bytes
write("rle8.bmp", bytes(rle))
