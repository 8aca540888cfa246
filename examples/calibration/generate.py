#!/usr/bin/env python3
"""Write the synthetic bench calibration of examples/calibrated.stm.

gamma22.csv: a projector's response as a lab would measure it (docs/bench.md):
    light = 0.005 + 0.995 (gray / 255)^2.2, in arbitrary camera units (x 1500),
    a gamma-2.2 curve above a dark floor of 0.5 % of white.
flat.png: a 16-bit gray flat field, 160 x 100 px (any size works: stmc resamples
    it to the frame), 1 - 0.25 (r / r_corner)^2 from the image centre, so the
    light falls by 25 % in the corners.

Python 3 standard library only; the outputs are committed, so building the
example needs only stmc. Run from anywhere: python3 examples/calibration/generate.py
"""

import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))


def response_csv():
    rows = ["gray,light"]
    for g in range(256):
        light = 1500.0 * (0.005 + 0.995 * (g / 255.0) ** 2.2)
        rows.append("%d,%.6f" % (g, light))
    return "\n".join(rows) + "\n"


def png_gray16(width, height, values):
    """A 16-bit grayscale PNG of `values` (row-major from the top, 0..65535)."""

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    raw = bytearray()
    for j in range(height):
        raw.append(0)  # filter: none
        for i in range(width):
            raw += struct.pack(">H", values[j * width + i])
    header = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(bytes(raw), 9))
        + chunk(b"IEND", b"")
    )


def flat_png(width=160, height=100):
    cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
    r_corner2 = cx * cx + cy * cy
    values = []
    for j in range(height):
        for i in range(width):
            r2 = (i - cx) ** 2 + (j - cy) ** 2
            values.append(round(65535 * (1.0 - 0.25 * r2 / r_corner2)))
    return png_gray16(width, height, values)


if __name__ == "__main__":
    with open(os.path.join(HERE, "gamma22.csv"), "w", newline="\n") as f:
        f.write(response_csv())
    with open(os.path.join(HERE, "flat.png"), "wb") as f:
        f.write(flat_png())
