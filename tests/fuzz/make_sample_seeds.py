#!/usr/bin/env python3
"""Writes the seed programs of fuzz_vehicle_samples (corpus/fuzz_vehicle_samples/*.bin).

The target reads one op byte, then the op's fields little-endian (see fuzz_vehicle_samples.cpp).
Seeds: a platoon of cars over many frames (steps close, windows come out), the same with a lane
geometry, unregisters and clock advances, and a sample full of NaNs and huge values."""
import os
import struct

HERE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "fuzz_vehicle_samples")


def frame_sample(vid, frame, x, lane):  # op 3
    return struct.pack("<BBHbBbB", 3, vid - 1, frame, x, 20 + 8 * (lane - 2), 0, lane - 2)


def wire_sample(vid, t_ns, frame, seg, x, y, vx, lane, direction, value=None):  # op 0
    d = [x, y, vx, 0.0, 0.0, 0.0, 4.5, 1.8] if value is None else [value] * 8
    return (struct.pack("<BiqqB", 0, vid, t_ns, frame, seg) + struct.pack("<8d", *d) +
            struct.pack("<bB", lane, direction) + bytes(8))


def advance(us):  # op 6
    return struct.pack("<BI", 6, us)


def geometry(seg, upper, lower):  # op 4
    up = list(upper) + [0.0] * (8 - len(upper))
    lo = list(lower) + [0.0] * (8 - len(lower))
    return struct.pack("<BB", 4, seg) + struct.pack("<8d", *up) + struct.pack("<8d", *lo) + \
        struct.pack("<BB", len(upper), len(lower))


def platoon(frames, with_geometry=False, leave=False):
    out = b""
    if with_geometry:
        out += geometry(0, [8.0, 12.0, 16.0, 20.0], [22.0, 26.0, 30.0, 34.0])
    for f in range(frames):
        for vid in range(1, 7):
            out += frame_sample(vid, f, (vid * 5 + f) % 120 - 60, 2 + vid % 3)
        out += advance(40_000)
        if leave and f == frames // 2:
            out += struct.pack("<Bi", 5, 3)
    return out


def main():
    os.makedirs(HERE, exist_ok=True)
    seeds = {
        "platoon.bin": platoon(12),
        "platoon_geometry.bin": platoon(12, with_geometry=True),
        "platoon_leaving.bin": platoon(12, leave=True),
        "wire_samples.bin": b"".join(
            wire_sample(v, 40_000_000 * f, f, 1, 10.0 * v + f, 14.0, 30.0, 3, 2)
            for f in range(8) for v in range(1, 5)) + advance(1_000_000),
        "non_finite.bin": wire_sample(5, 0, 0, 0, 0, 0, 0, 2, 2, value=float("nan")) +
        wire_sample(6, 0, 0, 0, 0, 0, 0, 2, 2, value=1e308) + advance(5_000_000),
    }
    for name, data in seeds.items():
        with open(os.path.join(HERE, name), "wb") as f:
            f.write(data)


if __name__ == "__main__":
    main()
