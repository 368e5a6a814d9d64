#!/usr/bin/env python3
"""When do the SUMO corpus's near misses start to differ from a collision?

The corpus's scripted near misses were found by bisection on the ego's reaction delay: up to
the moment the ego starts braking, a near miss and the collision with a slightly later reaction
are the same run. A detector that alerts a collision >= LEAD s before contact sees, at that
moment of the near-miss run (about LEAD s before its closest approach), only what comes before
the braking when the braking starts later than that. This script measures, per near miss, the
closest approach t_m (the corpus's own oriented-box gap, `boxes.py`, ego vs the adversary, actor 1),
the ego's braking onset t_b (first sample in the 6 s before t_m whose deceleration from the
10 Hz speed differences exceeds 2 m/s^2) and t_m - t_b. Standard library only; reads the
canonical CSV copies.

    python3 scripts/sumo/near_miss_braking.py [validation/sumo] [--lead 1.0]
"""

import argparse
import csv
import os
import sys
from collections import defaultdict

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import boxes  # noqa: E402


def tracks(path):
    by = defaultdict(dict)
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            by[int(r["actor_id"])][round(float(r["t"]), 3)] = r
    return by


def box_gap(e, o):
    box = lambda r: boxes.corners(*(float(r[k]) for k in ("x", "y", "yaw", "length", "width")))  # noqa: E731
    return boxes.gap(box(e), box(o))


def analyse(corpus, row, brake=2.0):
    by = tracks(os.path.join(corpus, row["log"]))
    ego, adv = by[int(row["ego_id"])], by.get(1, {})
    common = sorted(set(ego) & set(adv))
    if not common:
        return None
    gaps = {t: box_gap(ego[t], adv[t]) for t in common}
    t_m = min(common, key=gaps.get)
    ts = sorted(ego)
    t_b = None
    for a, b in zip(ts, ts[1:]):
        if b < t_m - 6.0 or b > t_m:
            continue
        acc = (float(ego[b]["vx"]) - float(ego[a]["vx"])) / (b - a)
        if acc < -brake:
            t_b = b
            break
    return t_m, t_b, gaps[t_m]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("corpus", nargs="?", default="validation/sumo")
    ap.add_argument("--lead", type=float, default=1.0)
    args = ap.parse_args()
    with open(os.path.join(args.corpus, "truth.csv"), newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["kind"] == "near_miss"]
    print("log,split,family,min_gap_m,t_closest_s,t_brake_s,brake_before_closest_s")
    late = counted = 0
    per_family = defaultdict(lambda: [0, 0])
    for r in rows:
        a = analyse(args.corpus, r)
        if a is None:
            continue
        t_m, t_b, gap = a
        lead = "" if t_b is None else f"{t_m - t_b:.2f}"
        print(
            f"{os.path.basename(r['log'])},{r['split']},{r['family']},{gap:.3f},{t_m:.2f},"
            f"{'' if t_b is None else f'{t_b:.2f}'},{lead}"
        )
        if r["family"] == "close_pass":
            continue
        counted += 1
        per_family[r["family"]][1] += 1
        if t_b is None or t_m - t_b < args.lead:
            late += 1
            per_family[r["family"]][0] += 1
    print(
        f"# scripted near misses whose ego brakes less than {args.lead} s before the closest "
        f"approach (or not at all): {late} of {counted}"
    )
    for fam, (n_late, n) in sorted(per_family.items()):
        print(f"#   {fam}: {n_late} of {n}")


if __name__ == "__main__":
    main()
