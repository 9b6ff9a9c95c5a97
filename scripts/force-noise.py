#!/usr/bin/env python3
"""Force noise of a coupled run (issue 14's measure), from its timeseries.csv.

    scripts/force-noise.py CASE_DIR [CASE_DIR ...] [--periods 6 10]

For force_x, force_z and drive_force_z over periods [a, b] (t/T): the RMS of the residual
about a centred running mean over T/10 and over T/50, as a fraction of the amplitude of the
force (half its peak-to-peak over the periods, as issue 14 measured it). docs/method.md,
"Immersed boundary".
"""
import argparse
import csv
import math
import sys


def running_mean(t, v, width):
    """Centred running mean of v over a window of `width` in t (t sampled uniformly)."""
    dt = t[1] - t[0]
    half = max(1, int(round(width / dt / 2)))
    prefix = [0.0]
    for x in v:
        prefix.append(prefix[-1] + x)
    out = []
    for k in range(len(v)):
        lo, hi = max(0, k - half), min(len(v), k + half + 1)
        out.append((prefix[hi] - prefix[lo]) / (hi - lo))
    return out


def noise(t, v, a, b):
    rows = [k for k in range(len(t)) if a <= t[k] <= b]
    amp = (max(v[k] for k in rows) - min(v[k] for k in rows)) / 2
    out = []
    for width in (0.1, 0.02):
        m = running_mean(t, v, width)
        rms = math.sqrt(sum((v[k] - m[k]) ** 2 for k in rows) / len(rows))
        out.append(rms / amp if amp > 0 else float("nan"))
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("cases", nargs="+")
    p.add_argument("--periods", nargs=2, type=float, default=[6.0, 10.0])
    args = p.parse_args()
    cols = ["force_x", "force_z", "drive_force_z"]
    print("case | " + " | ".join(f"{c} T/10, T/50" for c in cols))
    for case in args.cases:
        path = f"{case}/timeseries.csv"
        try:
            rows = list(csv.DictReader(open(path)))
        except OSError as e:
            sys.exit(f"force-noise: {path}: {e.strerror}")
        t = [float(r["t_over_T"]) for r in rows]
        if not rows or t[-1] < args.periods[1] - 0.1:
            sys.exit(f"force-noise: {path}: ends at t/T = {t[-1] if t else 0:.2f}, before {args.periods[1]}")
        cells = []
        for c in cols:
            n10, n50 = noise(t, [float(r[c]) for r in rows], *args.periods)
            cells.append(f"{100 * n10:.2f} %, {100 * n50:.2f} %")
        print(f"{case} | " + " | ".join(cells))


if __name__ == "__main__":
    main()
