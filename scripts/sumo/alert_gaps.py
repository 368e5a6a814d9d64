#!/usr/bin/env python3
"""How close did the alerted vehicles in ordinary SUMO traffic really come?

An alert of `mlcp-audit scan` on an ordinary log counts as a false alert: ordinary logs hold no
collision. But SUMO's ordinary traffic has its own close encounters (its sublane model lets cars
drift towards each other; `truth.csv`'s `min_gap_m` is below 1 m in about 8 % of ordinary logs),
and the corpus calls a miss by less than 1 m a near miss. This script reads `scan`'s
`events.csv` and, for every alert, the log it names (ROS 2 MCAP, decoded with the pinned
`mcap-ros2-support`), and measures with the corpus's own box check (`boxes.py`, not mlcp-audit's
code) the smallest gap between the ego and the alerted vehicle from the alert's start to
`--after` seconds past its end. It prints one CSV row per alert and a summary: how many alerts
came within `--near` m of the vehicle they named (unscripted near misses) and how many did not.
It changes nothing and chooses nothing; the false-alert target is still counted over all alerts.

    mlcp-audit scan validation/sumo-holdouts/ordinary-fresh5/reported --out /tmp/ord
    python3 scripts/sumo/alert_gaps.py /tmp/ord/events.csv [--after 2.5] [--near 1.0]

Needs the corpus's venv (`pip install -r scripts/sumo/requirements.txt`) for `mcap_ros2`. Run it
from the folder the scan ran in (`events.csv` names the logs by the paths `scan` was given).
It reads the corpus's own bags: times are log times from the first message (the corpus writes
each header stamp equal to its log time), the ego's id and size come from the
`mlcp_audit.ego` metadata record, and no object shares the ego's id. The gaps are the true
distances between the boxes at the 10 Hz samples; `scan`'s `min_gap_m` is the same distance
on its conditioned tracks every 0.05 s.
"""

import argparse
import csv
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import boxes  # noqa: E402


def _yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def read_log(path):
    """(ego_id, {actor_id: {t: (x, y, yaw, length, width)}}), t in s since the first message."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    by = {}
    ego_size = None
    ego_id = 0
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for m in reader.iter_metadata():
            if m.name == "mlcp_audit.ego":
                ego_id = int(m.metadata.get("actor_id", 0))
                ego_size = (float(m.metadata["length"]), float(m.metadata["width"]))
        t0 = None
        for schema, _channel, message, msg in reader.iter_decoded_messages(log_time_order=True):
            if t0 is None:
                t0 = message.log_time
            t = round((message.log_time - t0) / 1e9, 3)
            if schema.name == "nav_msgs/msg/Odometry":
                p = msg.pose.pose
                by.setdefault(ego_id, {})[t] = (p.position.x, p.position.y, _yaw(p.orientation))
            elif schema.name == "derived_object_msgs/msg/ObjectArray":
                for o in msg.objects:
                    if int(o.id) == ego_id:
                        raise SystemExit(f"{path}: an object has the ego's id {ego_id}")
                    d = o.shape.dimensions
                    by.setdefault(int(o.id), {})[t] = (
                        o.pose.position.x, o.pose.position.y, _yaw(o.pose.orientation), d[0], d[1]
                    )
    if ego_size is None:
        raise SystemExit(f"{path}: no mlcp_audit.ego metadata record (the ego's size)")
    by[ego_id] = {t: s + ego_size for t, s in by.get(ego_id, {}).items()}
    return ego_id, by


def smallest_gap(ego, other, t_lo, t_hi):
    common = sorted(t for t in set(ego) & set(other) if t_lo - 1e-6 <= t <= t_hi + 1e-6)
    if not common:
        return None
    return min(boxes.gap(boxes.corners(*ego[t]), boxes.corners(*other[t])) for t in common)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("events", help="events.csv of an mlcp-audit scan")
    ap.add_argument("--after", type=float, default=2.5,
                    help="seconds past each alert's end to look for the closest approach")
    ap.add_argument("--near", type=float, default=1.0, help="a near miss: smallest gap below this (m)")
    args = ap.parse_args()
    with open(args.events, newline="") as f:
        alerts = [r for r in csv.DictReader(f) if r["kind"] == "alert"]
    cache = {}
    near = far = 0
    print("log,other_id,start_t,end_t,source,gap_m,scan_min_gap_m,near_miss")
    for r in alerts:
        log = r["log"]
        if log not in cache:
            cache = {log: read_log(log)}  # one log at a time: events.csv is grouped by log
        ego_id, by = cache[log]
        if int(r["ego_id"]) != ego_id:
            raise SystemExit(f"{log}: the alert's ego {r['ego_id']} is not the log's ego {ego_id}")
        other = by.get(int(r["other_id"]))
        if other is None:
            raise SystemExit(f"{log}: no actor {r['other_id']} in the log")
        start, end = float(r["start_t"]), float(r["end_t"])
        g = smallest_gap(by[ego_id], other, start, end + args.after)
        if g is None:
            raise SystemExit(
                f"{log}: actor {r['other_id']} has no sample in {start}..{end + args.after}"
            )
        is_near = g < args.near
        near += is_near
        far += not is_near
        print(f"{log},{r['other_id']},{start:.2f},{end:.2f},{r['source']},{g:.3f},"
              f"{float(r['min_gap_m']):.3f},{'yes' if is_near else 'no'}")
    print(f"# {len(alerts)} alerts: {near} came within {args.near} m of the vehicle they named "
          f"(from the alert's start to {args.after} s past its end), {far} did not")


if __name__ == "__main__":
    main()
