#!/usr/bin/env python3
"""stmc against the baseline users come from: scipy's solve_ivp (RK45) with a
Python bilinear lookup, on the same robots, the same 8-bit image and the same
tolerance. Prints both times and the ratio, and each one's accuracy against a
tight reference.

    pip install numpy scipy
    python3 bench/compare_scipy.py [--robots 1000] [--python-robots 100] [--rtol 1e-6]

It runs `cargo bench --bench robots` first (which writes target/bench/robots.json).
"""
import argparse
import json
import math
import subprocess
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--robots", type=int, default=1000, help="robots stmc simulates")
    ap.add_argument("--python-robots", type=int, default=100,
                    help="of those, how many scipy simulates (evenly spread); all of them with --python-robots 0")
    ap.add_argument("--rtol", type=float, default=1e-6, help="scipy's rtol = atol")
    ap.add_argument("--stmc-rtol", type=float, default=None,
                    help="stmc's rtol = atol (default: the same); tighten it to compare at equal accuracy")
    ap.add_argument("--no-build", action="store_true", help="reuse target/bench/robots.json")
    a = ap.parse_args()
    if not a.no_build:
        stmc_rtol = a.rtol if a.stmc_rtol is None else a.stmc_rtol
        subprocess.run(["cargo", "bench", "--bench", "robots", "--", str(a.robots), repr(stmc_rtol)], check=True)
    with open("target/bench/robots.json") as f:
        d = json.load(f)

    w, h, p = d["width_px"], d["height_px"], d["pixel_um"]
    x0, x1, y0, y1 = d["extent_um"]
    gray = np.fromfile(d["image_raw"], dtype=np.uint8).reshape(h, w).astype(float)
    white, gamma, floor = d["white"], d["gamma"], d["floor"]
    img = white * (floor + (1.0 - floor) * (gray / 255.0) ** gamma)   # intensity per pixel
    k, delta = d["k"], d["half_width_um"]

    def intensity(x, y):
        # Bilinear between pixel centres, clamped at the edges (as stmc does).
        fx = min(max((x - x0) / p - 0.5, 0.0), w - 1.0)
        fy = min(max((y1 - y) / p - 0.5, 0.0), h - 1.0)
        i = min(int(fx), w - 2)
        j = min(int(fy), h - 2)
        tx, ty = fx - i, fy - j
        return ((img[j, i] * (1 - tx) + img[j, i + 1] * tx) * (1 - ty)
                + (img[j + 1, i] * (1 - tx) + img[j + 1, i + 1] * tx) * ty)

    def rhs(t, s):
        x, y, th = s
        nx, ny = -math.sin(th), math.cos(th)            # left motor on the CCW side
        il = intensity(x + delta * nx, y + delta * ny)
        ir = intensity(x - delta * nx, y - delta * ny)
        v = k * (il + ir) / 2.0
        return [v * math.cos(th), v * math.sin(th), k * (ir - il) / (2.0 * delta)]

    def leave(t, s):
        return min(s[0] - x0, x1 - s[0], s[1] - y0, y1 - s[1])
    leave.terminal = True
    leave.direction = -1

    starts = d["starts"]
    n = len(starts)
    m = n if a.python_robots <= 0 else min(a.python_robots, n)
    pick = [round(i * (n - 1) / max(m - 1, 1)) for i in range(m)]
    max_step = 0.25 * 1500.0 / (k * white)
    t0 = time.perf_counter()
    ends = []
    for i in pick:
        sol = solve_ivp(rhs, (0.0, d["t_max"]), starts[i], method="RK45", rtol=a.rtol, atol=a.rtol,
                        events=leave, max_step=max_step)
        ends.append(sol.y[:, -1])
    t_py = time.perf_counter() - t0

    ref = d["reference_end"]
    stmc_end = d["stmc_image_end"]
    e_py = [math.hypot(e[0] - ref[i][0], e[1] - ref[i][1]) for e, i in zip(ends, pick)]
    e_stmc = [math.hypot(stmc_end[i][0] - ref[i][0], stmc_end[i][1] - ref[i][1]) for i in pick]
    err_py = f"median {np.median(e_py):.3g} um, worst {max(e_py):.3g} um"
    err_stmc = f"median {np.median(e_stmc):.3g} um, worst {max(e_stmc):.3g} um"
    per_py = t_py / m
    per_stmc = d["stmc_image_seconds"] / n
    threads = d["threads"]
    print()
    print(f"turn180, {n} robots, 8-bit image, finite-width model; scipy rtol = atol = {a.rtol:g}, stmc {d['rtol']:g}")
    print(f"  scipy solve_ivp RK45 + Python bilinear: {m} robots in {t_py:.2f} s = {1e3 * per_py:.2f} ms per robot"
          f" (1 thread); end-point error vs stmc at rtol 1e-11: {err_py}")
    print(f"  stmc (Dormand-Prince, Rust):            {n} robots in {d['stmc_image_seconds']:.3f} s = {1e3 * per_stmc:.3f} ms per robot"
          f" ({threads} threads); same robots: {err_stmc}")
    print(f"  ratio (scipy / stmc, per robot, wall clock): {per_py / per_stmc:.0f}x")
    print(f"  ratio per core (stmc's time x {threads} threads): {per_py / (per_stmc * threads):.0f}x")
    print(f"  stmc on the analytic field: {d['stmc_field_seconds']:.3f} s for {n} robots")
    return 0


if __name__ == "__main__":
    sys.exit(main())
