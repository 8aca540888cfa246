#!/usr/bin/env python3
"""stmc against the baseline users come from: scipy's solve_ivp (RK45) with a
Python bilinear lookup, on the same robots, the same 8-bit image and the same
tolerance. Prints both times and the ratio, and each one's accuracy against a
tight reference.

    pip install numpy scipy
    python3 bench/compare_scipy.py [--robots 1000] [--python-robots 100] [--rtol 1e-6]
    python3 bench/compare_scipy.py --maze [--robots 100] [--stmc-rtol 1e-9]

It runs `cargo bench --bench robots` first (which writes target/bench/robots.json).
With `--maze`: the maze as `stmc build` runs it (blurred image, 40 um sensors read as
exact box means of the bilinear image, wall, arrival, frame and stall events, the
same max step and rtol 1e-8), scipy on the 10 robots of the bench's accuracy subset;
both sides' end points against stmc at rtol 1e-11 (target/bench/maze.json).
"""
import argparse
import json
import math
import os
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
    ap.add_argument("--maze", action="store_true", help="the maze instead of turn180")
    a = ap.parse_args()
    if a.maze:
        return maze(a)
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


def maze(a):
    if not a.no_build:
        # `--stmc-rtol R`: stmc's image robots at R (scipy stays at the build's rtol),
        # for a comparison at equal or better worst-case error.
        env = dict(os.environ)
        if a.stmc_rtol is not None:
            env["MAZE_IMAGE_RTOL"] = repr(a.stmc_rtol)
        subprocess.run(["cargo", "bench", "--bench", "robots", "--", "2", "1e-6", str(a.robots), "--maze-only"],
                       check=True, env=env)
    with open("target/bench/maze.json") as f:
        d = json.load(f)
    w, h, p = d["width_px"], d["height_px"], d["pixel_um"]
    x0, x1, y0, y1 = d["extent_um"]
    v = np.fromfile(d["image_f64"], dtype="<f8").reshape(h, w)
    # Prefix tables of the bilinear interpolant (pixel units, centres on integers),
    # as stmc's ImageField: C along columns, R along rows, S the row prefix of C.
    C = np.zeros_like(v)
    C[1:, :] = np.cumsum(0.5 * (v[:-1, :] + v[1:, :]), axis=0)
    R = np.zeros_like(v)
    R[:, 1:] = np.cumsum(0.5 * (v[:, :-1] + v[:, 1:]), axis=1)
    S = np.zeros_like(v)
    S[:, 1:] = np.cumsum(0.5 * (C[:, :-1] + C[:, 1:]), axis=1)
    S, C, R, v = S.tolist(), C.tolist(), R.tolist(), v.tolist()

    def integral(x, y):
        xc = min(max(x, 0.0), w - 1.0)
        yc = min(max(y, 0.0), h - 1.0)
        i = min(int(xc), w - 2)
        j = min(int(yc), h - 2)
        tx, ty = xc - i, yc - j
        gx, hx, gy, hy = tx - 0.5 * tx * tx, 0.5 * tx * tx, ty - 0.5 * ty * ty, 0.5 * ty * ty
        va, vb, vc, vd = v[j][i], v[j][i + 1], v[j + 1][i], v[j + 1][i + 1]
        f = (S[j][i] + C[j][i] * gx + C[j][i + 1] * hx + R[j][i] * gy + R[j + 1][i] * hy
             + va * gx * gy + vb * hx * gy + vc * gx * hy + vd * hx * hy)
        ex, ey = x - xc, y - yc
        if ex == 0.0 and ey == 0.0:
            return f
        col = (1 - tx) * (C[j][i] + va * gy + vc * hy) + tx * (C[j][i + 1] + vb * gy + vd * hy)
        row = (1 - ty) * (R[j][i] + va * gx + vb * hx) + ty * (R[j + 1][i] + vc * gx + vd * hx)
        u = (va * (1 - tx) + vb * tx) * (1 - ty) + (vc * (1 - tx) + vd * tx) * ty
        return f + ex * col + ey * row + ex * ey * u

    half = d["sensor_half_um"] / p

    def box_mean(x, y):
        fx, fy = (x - x0) / p - 0.5, (y1 - y) / p - 0.5
        return (integral(fx + half, fy + half) - integral(fx - half, fy + half)
                - integral(fx + half, fy - half) + integral(fx - half, fy - half)) / (4 * half * half)

    k, delta = d["k"], d["half_width_um"]

    def motors(s):
        x, y, th = s[0], s[1], s[2]
        nx, ny = -math.sin(th), math.cos(th)
        return box_mean(x + delta * nx, y + delta * ny), box_mean(x - delta * nx, y - delta * ny)

    def rhs(t, s):
        il, ir = motors(s)
        sp = k * (il + ir) / 2.0
        th = s[2]
        return [sp * math.cos(th), sp * math.sin(th), k * (ir - il) / (2.0 * delta), sp]

    poly = np.array(d["polygon"])
    a_, b_ = poly, np.roll(poly, -1, axis=0)
    ab = b_ - a_
    ab2 = (ab ** 2).sum(axis=1)

    def clearance(x, y):
        q = np.array([x, y])
        t = np.clip(((q - a_) * ab).sum(axis=1) / ab2, 0.0, 1.0)
        dist = np.sqrt((((a_ + t[:, None] * ab) - q) ** 2).sum(axis=1)).min()
        # even-odd crossing test for the sign
        inside = False
        for (ax, ay), (bx, by) in zip(a_, b_):
            if (ay > y) != (by > y) and x < ax + (y - ay) * (bx - ax) / (by - ay):
                inside = not inside
        return dist if inside else -dist

    tx_, ty_ = d["target"]
    rad = d["target_radius_um"]
    stall = d["stall_speed"]

    def wall(t, s):
        return clearance(s[0], s[1]) - delta
    def arrive(t, s):
        return math.hypot(s[0] - tx_, s[1] - ty_) - rad
    def frame(t, s):
        return min(s[0] - x0, x1 - s[0], s[1] - y0, y1 - s[1])
    def stalled(t, s):
        il, ir = motors(s)
        return k * (il + ir) / 2.0 - stall
    events = [wall, arrive, frame, stalled]
    for e in events:
        e.terminal = True
        e.direction = -1

    starts = d["starts"]
    ref = d["reference_end"]
    t0, c0 = time.perf_counter(), time.process_time()
    ends, nfev = [], 0
    for s0 in starts:
        sol = solve_ivp(rhs, (0.0, d["t_max"]), [*s0, 0.0], method="RK45", rtol=d["rtol"], atol=d["rtol"],
                        events=events, max_step=d["max_step"])
        ends.append(sol.y[:, -1])
        nfev += sol.nfev
    t_py, c_py = time.perf_counter() - t0, time.process_time() - c0
    m = len(starts)
    e_py = [math.hypot(e[0] - r[0], e[1] - r[1]) for e, r in zip(ends, ref)]
    e_st = [math.hypot(e[0] - r[0], e[1] - r[1]) for e, r in zip(d["stmc_end"], ref)]
    per_py = t_py / m
    threads = d["threads"]
    print()
    print(f"maze, {m} robots (of the bench's spread), blurred 8-bit image, 40 um sensors, rtol = atol = {d['rtol']:g}"
          f" (stmc {d.get('stmc_rtol', d['rtol']):g})")
    # Per core: CPU time on both sides (scipy's wall clock on a loaded machine
    # includes time it waited for a core).
    cpu_py = c_py / m
    print(f"  scipy solve_ivp RK45 + Python box means: {1e3 * per_py:.1f} ms per robot (1 thread),"
          f" {1e3 * cpu_py:.1f} ms CPU, {nfev / m:.0f} evaluations;"
          f" end point vs stmc at rtol 1e-11: median {np.median(e_py):.3g} um, worst {max(e_py):.3g} um")
    print(f"  stmc: {1e3 * d['stmc_wall_per_robot']:.2f} ms per robot wall clock ({threads} threads),"
          f" {1e3 * d['stmc_cpu_per_robot']:.2f} ms CPU per robot; median {np.median(e_st):.3g} um, worst {max(e_st):.3g} um")
    print(f"  ratio per robot (wall clock): {per_py / d['stmc_wall_per_robot']:.0f}x;"
          f" per core (CPU time): {cpu_py / d['stmc_cpu_per_robot']:.0f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
