#!/usr/bin/env python3
"""Writes the seed corpus of fuzz_grey_decoder (tests/fuzz/corpus/grey_decoder/):
one small image (16x12, a few hundred bytes) per layout the frame decoder reads.
PNG/JPEG/PGM/PPM/PBM/BMP come from OpenCV's encoders where it writes the layout,
the rest (palette, grey+alpha, interlaced and 1/2/4-bit PNG; BMP 1/4-bit, core
header, top-down, BI_BITFIELDS; PGM with comments and maxval 100) are written
here byte by byte. Run with /usr/bin/python3 (python3-opencv):
    /usr/bin/python3 tests/fuzz/corpus/make_grey_decoder_seeds.py
"""
import os
import struct
import zlib

import cv2
import numpy as np

W, H = 16, 12
OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "grey_decoder")

y, x = np.mgrid[0:H, 0:W]
grey = ((x * 13 + y * 7) % 256).astype(np.uint8)
bgr = np.dstack([(x * 15) % 256, (y * 20) % 256, ((x + y) * 9) % 256]).astype(np.uint8)
bgra = np.dstack([bgr, np.full((H, W), 200, np.uint8)])


def write(name, data):
    with open(os.path.join(OUT, name), "wb") as f:
        f.write(data)


def cv_encode(ext, img, params=()):
    ok, buf = cv2.imencode(ext, img, list(params))
    assert ok, ext
    return buf.tobytes()


# --- PNG -------------------------------------------------------------------
def png_chunk(kind, body):
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)


def png(width, height, depth, colour, rows, interlace=0, extra=()):
    """rows: the filtered scanlines (filter byte 0 + packed samples), already
    in interlaced order when interlace=1."""
    ihdr = struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, interlace)
    out = b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", ihdr)
    for kind, body in extra:
        out += png_chunk(kind, body)
    out += png_chunk(b"IDAT", zlib.compress(b"".join(rows), 9)) + png_chunk(b"IEND", b"")
    return out


def pack_bits(values, depth):
    out, acc, n = bytearray(), 0, 0
    for v in values:
        acc = (acc << depth) | int(v)
        n += depth
        if n == 8:
            out.append(acc)
            acc, n = 0, 0
    if n:
        out.append(acc << (8 - n))
    return bytes(out)


def adam7_rows(pixels, bytes_per_pixel):
    """Scanlines of the 7 Adam7 passes (filter 0) of an 8-bit image."""
    passes = [(0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2)]
    rows = []
    for x0, y0, dx, dy in passes:
        for yy in range(y0, pixels.shape[0], dy):
            line = pixels[yy, x0::dx]
            if line.shape[0]:
                rows.append(b"\0" + line.reshape(-1).tobytes())
    return rows


write("grey8.png", cv_encode(".png", grey))
write("bgr.png", cv_encode(".png", bgr))
write("bgra.png", cv_encode(".png", bgra))
write("bilevel.png", cv_encode(".png", np.where(grey > 100, 255, 0).astype(np.uint8), [cv2.IMWRITE_PNG_BILEVEL, 1]))
for depth in (2, 4):
    q = (grey >> (8 - depth)).astype(np.uint8)
    write(f"grey{depth}.png", png(W, H, depth, 0, [b"\0" + pack_bits(r, depth) for r in q]))
palette = bytes(c for i in range(16) for c in (i * 16, 255 - i * 16, (i * 40) % 256))
idx = (grey >> 4).astype(np.uint8)
write("palette4_trns.png", png(W, H, 4, 3, [b"\0" + pack_bits(r, 4) for r in idx],
                               extra=[(b"PLTE", palette), (b"tRNS", bytes([0, 128]))]))
write("palette8.png", png(W, H, 8, 3, [b"\0" + r.tobytes() for r in idx], extra=[(b"PLTE", palette)]))
ga = np.dstack([grey, 255 - grey])
write("grey_alpha.png", png(W, H, 8, 4, [b"\0" + r.reshape(-1).tobytes() for r in ga]))
write("grey_interlaced.png", png(W, H, 8, 0, adam7_rows(grey, 1), interlace=1))
rgb = bgr[:, :, ::-1]
write("rgb_interlaced.png", png(W, H, 8, 2, adam7_rows(rgb, 3), interlace=1,
                                extra=[(b"tEXt", b"Comment\0fuzz seed"), (b"gAMA", struct.pack(">I", 45455))]))

# --- JPEG ------------------------------------------------------------------
write("grey.jpg", cv_encode(".jpg", grey, [cv2.IMWRITE_JPEG_QUALITY, 80]))
write("colour.jpg", cv_encode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, 80]))
write("progressive.jpg", cv_encode(".jpg", bgr, [cv2.IMWRITE_JPEG_PROGRESSIVE, 1, cv2.IMWRITE_JPEG_QUALITY, 60]))
write("restart.jpg", cv_encode(".jpg", grey, [cv2.IMWRITE_JPEG_RST_INTERVAL, 1, cv2.IMWRITE_JPEG_OPTIMIZE, 1]))

# --- Netpbm ----------------------------------------------------------------
write("grey.pgm", cv_encode(".pgm", grey))
write("colour.ppm", cv_encode(".ppm", bgr))
write("bitmap.pbm", cv_encode(".pbm", np.where(grey > 100, 255, 0).astype(np.uint8)))
write("comment_maxval100.pgm", b"P5\n# a comment\n16 12\n# another\n100\n" + (grey // 3).tobytes())

# --- BMP -------------------------------------------------------------------
write("grey8.bmp", cv_encode(".bmp", grey))
write("bgr24.bmp", cv_encode(".bmp", bgr))


def bmp(width, height, bpp, rows_bottom_up, palette=b"", compression=0, dib=40, masks=b"", top_down=False):
    if dib == 12:
        info = struct.pack("<IHHHH", 12, width, height, 1, bpp)
    else:
        info = struct.pack("<IiiHHIIiiII", dib, width, -height if top_down else height, 1, bpp, compression,
                           0, 2835, 2835, len(palette) // 4 if palette else 0, 0)
        info += masks
        info += b"\0" * (dib - len(info))
    offset = 14 + len(info) + len(palette)
    data = b"".join(reversed(rows_bottom_up)) if top_down else b"".join(rows_bottom_up)
    return b"BM" + struct.pack("<IHHI", offset + len(data), 0, 0, offset) + info + palette + data


def padded(b):
    return b + b"\0" * ((-len(b)) % 4)


bottom_up = lambda img: [img[r] for r in range(img.shape[0] - 1, -1, -1)]
pal2 = bytes([0, 0, 0, 0, 255, 255, 255, 0])
pal16 = bytes(c for i in range(16) for c in (i * 17, i * 17, i * 17, 0))
write("bitmap1.bmp", bmp(W, H, 1, [padded(pack_bits(r, 1)) for r in bottom_up((grey > 100).astype(np.uint8))], pal2))
write("palette4.bmp", bmp(W, H, 4, [padded(pack_bits(r, 4)) for r in bottom_up(grey >> 4)], pal16))
write("bgrx32_topdown.bmp", bmp(W, H, 32, [r.tobytes() for r in bottom_up(bgra)], top_down=True))
write("bitfields32_v4.bmp", bmp(W, H, 32, [r.tobytes() for r in bottom_up(bgra)], compression=3, dib=108,
                                masks=struct.pack("<IIII", 0x00FF0000, 0x0000FF00, 0x000000FF, 0xFF000000)))
pal_core = bytes(c for i in range(16) for c in (i * 17, i * 17, i * 17))
write("core_header4.bmp", bmp(W, H, 4, [padded(pack_bits(r, 4)) for r in bottom_up(grey >> 4)], pal_core, dib=12))

for name in sorted(os.listdir(OUT)):
    print(f"{os.path.getsize(os.path.join(OUT, name)):6d}  {name}")
