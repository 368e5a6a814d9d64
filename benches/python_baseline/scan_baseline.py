#!/usr/bin/env python3
"""The same MCAP scan in Python (rosbags + polars + numpy + scikit-learn): the baseline that
`mlcp-audit scan`'s one-machine speed is compared with (issue 15, README "Performance").

    python -m venv V && V/bin/pip install -r benches/python_baseline/requirements.txt
    V/bin/python benches/python_baseline/scan_baseline.py HOUR.mcap [--repeat 3]

What it does, as `scan` does it for a log with an ego:
1. read every message with rosbags (the ego's nav_msgs/Odometry, the others'
   derived_object_msgs/ObjectArray, with the schemas stored in the file) into one polars frame,
   one row per actor per sample, SI units, world frame (the ego's body-frame twist rotated by yaw);
2. per ego–other pair, resample both tracks every R = 0.2 s (numpy.interp, as `ActorTrack::at`
   interpolates), keep the steps where the other is within 100 m, and build every window of
   Y = 2 s (11 steps) ending at each step, with the 15 per-step features of
   `crates/features/src/step.rs` computed in the ego's frame (vectorised numpy over all windows);
3. score them with a scikit-learn random forest of 100 trees, and merge runs above the threshold
   into alert events.

What it leaves out, so the comparison flatters Python: track conditioning (the Kalman smoother and
held headings `scan` runs first), the road frame (it uses the ego's heading, which is the same on
the bench's straight road), contact and collision detection, fault attribution, severity and
traces. The forest cannot be the bundled one (scikit-learn cannot load it): it is one of the same
size, 100 trees and 21,100 nodes against the bundled model's 21,206 (see `forest_like_bundled`),
whose training is not timed. The forest predicts on one core (`n_jobs=1`),
as the read, which takes most of the time, does in any case.

Prints one JSON line: the seconds of each phase (best of --repeat) and the windows scored.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import polars as pl
from rosbags.highlevel import AnyReader
from sklearn.ensemble import RandomForestClassifier

STEP_S = 0.2
STEPS = 11
RANGE_M = 100.0
TTC_CAP = 10.0


def yaw_of(q) -> float:
    return float(np.arctan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)))


def read_frame(path: Path) -> pl.DataFrame:
    """Every actor sample in the bag as one frame (actor, t, x, y, yaw, vx, vy, ax, ay, l, w)."""
    cols: dict[str, list] = {k: [] for k in
                             ("actor", "t", "x", "y", "yaw", "vx", "vy", "ax", "ay", "l", "w")}

    def push(actor, t, x, y, yaw, vx, vy, ax, ay, ln, wd):
        for k, v in zip(cols, (actor, t, x, y, yaw, vx, vy, ax, ay, ln, wd)):
            cols[k].append(v)

    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages(connections=reader.connections):
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = msg.header.stamp
            t = stamp.sec + stamp.nanosec * 1e-9
            if conn.msgtype == "nav_msgs/msg/Odometry":
                p, tw = msg.pose.pose, msg.twist.twist
                yaw = yaw_of(p.orientation)
                c, s = np.cos(yaw), np.sin(yaw)
                vx, vy = tw.linear.x, tw.linear.y
                push(0, t, p.position.x, p.position.y, yaw, c * vx - s * vy, s * vx + c * vy,
                     0.0, 0.0, 4.6, 1.9)
            elif conn.msgtype == "derived_object_msgs/msg/ObjectArray":
                for o in msg.objects:
                    d = o.shape.dimensions
                    push(int(o.id), t, o.pose.position.x, o.pose.position.y,
                         yaw_of(o.pose.orientation), o.twist.linear.x, o.twist.linear.y,
                         o.accel.linear.x, o.accel.linear.y,
                         float(d[0]) if len(d) > 0 else 4.6, float(d[1]) if len(d) > 1 else 1.9)
    return pl.DataFrame(cols).sort(["actor", "t"])


def resample(track: pl.DataFrame, grid: np.ndarray) -> dict[str, np.ndarray]:
    t = track["t"].to_numpy()
    out = {k: np.interp(grid, t, track[k].to_numpy()) for k in ("x", "y", "vx", "vy", "ax", "ay")}
    out["yaw"] = np.interp(grid, t, np.unwrap(track["yaw"].to_numpy()))
    out["l"] = np.full(grid.shape, track["l"][0])
    out["w"] = np.full(grid.shape, track["w"][0])
    return out


def step_features(e: dict, o: dict) -> np.ndarray:
    """The 15 per-step features of crates/features/src/step.rs, in the ego's frame, for every step."""
    c, s = np.cos(e["yaw"]), np.sin(e["yaw"])
    dx, dy = o["x"] - e["x"], o["y"] - e["y"]
    rel_x, rel_y = c * dx + s * dy, -s * dx + c * dy
    dvx, dvy = o["vx"] - e["vx"], o["vy"] - e["vy"]
    rel_vx, rel_vy = c * dvx + s * dvy, -s * dvx + c * dvy
    dax, day = o["ax"] - e["ax"], o["ay"] - e["ay"]
    rel_ax, rel_ay = c * dax + s * day, -s * dax + c * day
    ego_speed = np.hypot(e["vx"], e["vy"])
    ego_accel = c * e["ax"] + s * e["ay"]
    rel_yaw = (o["yaw"] - e["yaw"] + np.pi) % (2 * np.pi) - np.pi
    gap_long = np.abs(rel_x) - (e["l"] + o["l"]) / 2
    gap_lat = np.abs(rel_y) - (e["w"] + o["w"]) / 2
    dist = np.maximum(np.hypot(rel_x, rel_y), 1e-9)
    closing = -(rel_x * rel_vx + rel_y * rel_vy) / dist
    lat_toward = -np.sign(rel_y) * rel_vy
    with np.errstate(divide="ignore", invalid="ignore"):
        t_long = np.where(gap_long <= 0, 0.0,
                          np.where(-np.sign(rel_x) * rel_vx > 0, gap_long / np.abs(rel_vx), np.inf))
        t_lat = np.where(gap_lat <= 0, 0.0,
                         np.where(lat_toward > 0, gap_lat / np.abs(rel_vy), np.inf))
    ttc = np.minimum(np.maximum(t_long, t_lat), TTC_CAP)
    return np.stack([rel_x, rel_y, rel_vx, rel_vy, rel_ax, rel_ay, ego_speed, ego_accel, rel_yaw,
                     gap_long, gap_lat, closing, rel_y, lat_toward, ttc], axis=1)


def windows(frame: pl.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every window of every ego–other pair: (features, pair index, end time)."""
    ego = frame.filter(pl.col("actor") == 0)
    t0, t1 = ego["t"][0], ego["t"][-1]
    feats, pairs, ends = [], [], []
    for i, other in enumerate(frame.filter(pl.col("actor") != 0).partition_by("actor")):
        lo, hi = max(t0, other["t"][0]), min(t1, other["t"][-1])
        if hi - lo < (STEPS - 1) * STEP_S:
            continue
        grid = np.arange(lo, hi + 1e-9, STEP_S)
        f = step_features(resample(ego, grid), resample(other, grid))
        near = np.hypot(f[:, 0], f[:, 1]) <= RANGE_M
        view = np.lib.stride_tricks.sliding_window_view(f, (STEPS, f.shape[1]))[:, 0]
        keep = near[STEPS - 1:]
        feats.append(view[keep].reshape(int(keep.sum()), -1))
        pairs.append(np.full(int(keep.sum()), i))
        ends.append(grid[STEPS - 1:][keep])
    return np.concatenate(feats), np.concatenate(pairs), np.concatenate(ends)


def events(scores: np.ndarray, pairs: np.ndarray, ends: np.ndarray, threshold: float) -> list:
    """Runs of windows above the threshold, per pair: (pair, start, end, peak)."""
    out = []
    above = scores >= threshold
    start = None
    for k in range(len(scores)):
        new_pair = k > 0 and pairs[k] != pairs[k - 1]
        if start is not None and (not above[k] or new_pair):
            out.append((int(pairs[start]), ends[start], ends[k - 1], scores[start:k].max()))
            start = None
        if above[k] and start is None:
            start = k
    if start is not None:
        out.append((int(pairs[start]), ends[start], ends[-1], scores[start:].max()))
    return out


def forest_like_bundled(n_features: int, seed: int = 0) -> RandomForestClassifier:
    """100 trees of 106 leaves (211 nodes each, 21,100 in all: the bundled model has 21,206),
    fitted to 40,000 standard-normal windows with random labels, so every tree reaches its leaf
    cap. Its scores mean nothing; only the cost of computing them is compared."""
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((40_000, n_features))
    y = rng.integers(0, 2, 40_000)
    rf = RandomForestClassifier(n_estimators=100, max_leaf_nodes=106, n_jobs=1, random_state=seed)
    rf.fit(x, y)
    return rf


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("mcap", type=Path)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--threshold", type=float, default=0.56)
    args = p.parse_args(argv)
    best: dict[str, float] = {}
    rf = None
    for _ in range(args.repeat):
        t = [time.perf_counter()]
        frame = read_frame(args.mcap)
        t.append(time.perf_counter())
        x, pairs, ends = windows(frame)
        t.append(time.perf_counter())
        if rf is None:
            rf = forest_like_bundled(x.shape[1])
            t = [t[0], t[1], t[2]]
            t_fit = time.perf_counter()
        else:
            t_fit = t[2]
        scores = rf.predict_proba(x)[:, 1]
        t_pred = time.perf_counter()
        found = events(scores, pairs, ends, args.threshold)
        t_end = time.perf_counter()
        phases = {"read_s": t[1] - t[0], "features_s": t[2] - t[1],
                  "score_s": t_pred - t_fit, "events_s": t_end - t_pred}
        phases["total_s"] = sum(phases.values())
        for k, v in phases.items():
            best[k] = min(best.get(k, v), v)
    nodes = sum(e.tree_.node_count for e in rf.estimators_)
    print(json.dumps({"file": str(args.mcap), "rows": frame.height, "windows": int(len(x)),
                      "forest_nodes": int(nodes), "events": len(found),
                      **{k: round(v, 3) for k, v in best.items()}}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
