#!/usr/bin/env python3
"""Re-tabulates a study over each plate's own resonance: for every value of the series
parameter, r_half is the frequency ratio at which the phase lag between trailing and leading
edge crosses pi/2 (linear interpolation between the bracketing r samples), and U/U0 and the
economy are then read at phi = r / r_half (linear interpolation in r) for the phi that every
series covers. Reads STUDY/results.csv of a `coordinator study`; prints Markdown.

  scripts/own-frequency.py docs/studies/ch5_taper a
"""
import csv
import sys


def interp(xs, ys, x):
    for (x0, y0), (x1, y1) in zip(zip(xs, ys), zip(xs[1:], ys[1:])):
        if x0 <= x <= x1:
            return y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    return None


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: own-frequency.py STUDY_DIR SERIES_AXIS (e.g. docs/studies/ch5_taper a)")
    study, axis = sys.argv[1], sys.argv[2]
    try:
        rows = list(csv.DictReader(open(f"{study}/results.csv")))
    except OSError as e:
        sys.exit(f"{study}/results.csv: {e}")
    if not rows or axis not in rows[0] or "r" not in rows[0]:
        sys.exit(f"{study}/results.csv: needs columns `{axis}` and `r`")
    series = {}
    for row in rows:
        if row["status"] != "done":
            continue
        series.setdefault(row[axis], []).append(
            (float(row["r"]), float(row["phase_lag_over_pi"]),
             float(row["U_over_U0"]), float(row["economy"])))
    half = {}
    for key, pts in series.items():
        pts.sort()
        r = [p[0] for p in pts]
        lag = [p[1] for p in pts]
        half[key] = next(
            (r0 + (r1 - r0) * (0.5 - l0) / (l1 - l0)
             for r0, r1, l0, l1 in zip(r, r[1:], lag, lag[1:]) if l0 <= 0.5 <= l1),
            None)
    keys = sorted((k for k in series if half[k]), key=float)
    lo = max(series[k][0][0] / half[k] for k in keys)
    hi = min(series[k][-1][0] / half[k] for k in keys)
    phis = [round(lo + 0.05, 1) + 0.1 * i for i in range(20)]
    phis = [p for p in phis if lo <= p <= hi]
    print(f"| {axis} | r at phase lag π/2 |")
    print("| --- | --- |")
    for k in keys:
        print(f"| {k} | {half[k]:.3f} |")
    for name, col in [("U/U0", 2), ("economy", 3)]:
        print(f"\n{name} at φ = r / r(π/2):\n")
        print(f"| {axis} \\ φ | " + " | ".join(f"{p:.1f}" for p in phis) + " |")
        print("| --- |" + " --- |" * len(phis))
        for k in keys:
            r = [p[0] for p in series[k]]
            y = [p[col] for p in series[k]]
            cells = [interp(r, y, p * half[k]) for p in phis]
            print(f"| {k} | " + " | ".join(f"{c:.3f}" for c in cells) + " |")


main()
