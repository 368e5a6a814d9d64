#!/usr/bin/env python3
"""Pooled figures over every SUMO set on this machine, from `mlcp-audit scan` outputs.

Used to score candidates on the spent sets pooled as validation data (docs/validation.md,
"How a change is chosen and scored") and for "What the default misses, and why". Standard library only. Two steps:

    scripts/sumo/pooled.py scan NAME [scan flags ...]   # scans every set into target/pooled/NAME/
    scripts/sumo/pooled.py score NAME [NAME ...]        # recall >= 1 s, near misses, alerts
    scripts/sumo/pooled.py misses NAME                  # plain cut-ins by lane-change lead

e.g. `pooled.py scan def` (the card's policy), `pooled.py scan u0.45 --threshold 0.45`, then
`pooled.py score def u0.45`. A NAME `gate:MODEL:GATE:TTC` scores, from three earlier scans, the
model's alerts only where the GATE scan alerts too, or the TTC scan's. Counting follows `eval --experiment transfer`: a collision is alerted >= 1 s ahead when an
alert of its pair starts >= 1 s before the truth's contact; a near-miss log is alerted when any
alert is in it; ordinary traffic counts alert runs. Truth (contact time, pair, lane-change
start) is the corpus's own `truth.csv`.
"""

import csv
import os
import subprocess
import sys
from collections import Counter, defaultdict

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.path.join(ROOT, "target", "pooled")
BIN = os.path.join(ROOT, "target", "release", "mlcp-audit")
# (corpus, split, folder scanned): the collision sets, then the ordinary ones.
COLLISIONS = [
    ("sumo-holdouts/extra", "validation", "validation"),
    ("sumo", "reported", "reported/mcap"),
    ("sumo", "validation", "validation/mcap"),
    ("sumo-holdouts/fresh", "reported", "reported"),
    ("sumo-holdouts/fresh2", "reported", "reported"),
    ("sumo-holdouts/fresh3", "reported", "reported"),
    ("sumo-holdouts/fresh4", "reported", "reported"),
    ("sumo-holdouts/fresh5", "reported", "reported"),
]
ORDINARY = [
    ("sumo-ordinary", "validation", "validation"),
    ("sumo-ordinary", "reported", "reported"),
    ("sumo-holdouts/ordinary-fresh2", "reported", "reported"),
    ("sumo-holdouts/ordinary-fresh3", "reported", "reported"),
    ("sumo-holdouts/ordinary-fresh4", "reported", "reported"),
    ("sumo-holdouts/ordinary-fresh5", "reported", "reported"),
]


def tag(corpus, split):
    return f"{corpus}_{split}"


def present(sets):
    here = [s for s in sets if os.path.isdir(os.path.join(ROOT, "validation", s[0], s[2]))]
    absent = sorted({s[0] for s in sets} - {s[0] for s in here})
    if absent:
        print(f"not on this machine (rebuild with scripts/sumo/rebuild.sh): {', '.join(absent)}",
              file=sys.stderr)
    return here


def scan(name, flags):
    for corpus, split, folder in present(COLLISIONS) + present(ORDINARY):
        out = os.path.join(OUT, name, tag(corpus, split))
        cmd = [BIN, "-q", "scan", os.path.join(ROOT, "validation", corpus, folder), *flags,
               "--out", out]
        r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if r.returncode not in (0, 3):  # 3: something was found
            sys.exit(f"{' '.join(cmd)}: exit {r.returncode}\n{r.stderr}")


def alerts(name, t):
    runs = defaultdict(list)
    with open(os.path.join(OUT, name, t, "events.csv"), newline="") as f:
        for r in csv.DictReader(f):
            if r["kind"] == "alert":
                key = (os.path.basename(r["log"]), r["other_id"])
                runs[key].append((float(r["start_t"]), float(r["end_t"])))
    return runs


def merged(spans, gap=0.3):
    out = []
    for s, e in sorted(spans):
        if out and s <= out[-1][1] + gap:
            out[-1] = (out[-1][0], max(out[-1][1], e))
        else:
            out.append((s, e))
    return out


def policy(name, t):
    if not name.startswith("gate:"):
        return alerts(name, t)
    _, model, gate, ttc = name.split(":")
    m, g, tt = alerts(model, t), alerts(gate, t), alerts(ttc, t)
    both = lambda a, b: [(max(s1, s2), min(e1, e2)) for s1, e1 in a for s2, e2 in b  # noqa: E731
                         if max(s1, s2) <= min(e1, e2) + 1e-9]
    return {k: merged(both(m[k], g[k]) + tt[k]) for k in set(m) | set(tt)}


def truth(corpus, split):
    with open(os.path.join(ROOT, "validation", corpus, "truth.csv"), newline="") as f:
        return [r for r in csv.DictReader(f) if r["split"] == split]


def collision_leads(name):
    """(family, contact - lane-change start or None, lead or None) per collision."""
    out = []
    for corpus, split, _ in present(COLLISIONS):
        p = policy(name, tag(corpus, split))
        for r in truth(corpus, split):
            if r["kind"] != "collision":
                continue
            log = os.path.basename(r["mcap"] or r["log"])
            a, b = r["collision_ids"].split("-")
            other = b if a == r["ego_id"] else a
            tc = float(r["collision_t"])
            starts = [s for s, _ in p.get((log, other), []) if s < tc]
            lc = tc - float(r["lc_start_t"]) if r["lc_start_t"] else None
            out.append((r["family"], lc, tc - min(starts) if starts else None))
    return out


def score(name):
    leads = collision_leads(name)
    ok = [f for f, _, lead in leads if lead is not None and lead >= 1.0 - 1e-9]
    fam_n, fam_ok = Counter(f for f, _, _ in leads), Counter(ok)
    nm = nm_alerted = 0
    for corpus, split, _ in present(COLLISIONS):
        p = policy(name, tag(corpus, split))
        logs = {k[0] for k, v in p.items() if v}
        for r in truth(corpus, split):
            if r["kind"] == "near_miss":
                nm += 1
                nm_alerted += os.path.basename(r["mcap"] or r["log"]) in logs
    n_alerts = hours = 0.0
    for corpus, split, _ in present(ORDINARY):
        p = policy(name, tag(corpus, split))
        n_alerts += sum(len(v) for v in p.values())
        hours += sum(float(r["duration_s"]) for r in truth(corpus, split)) / 3600.0
    fams = ", ".join(f"{f} {fam_ok[f]}/{fam_n[f]}" for f in sorted(fam_n))
    print(f"{name}: recall >= 1 s {len(ok)}/{len(leads)}, near misses {nm_alerted}/{nm}, "
          f"ordinary alerts {int(n_alerts)} in {hours:.1f} h ({fams})")


def misses(name):
    bins = [(0.0, 1.0), (1.0, 1.1), (1.1, 1.2), (1.2, 1.3), (1.3, 1.5), (1.5, float("inf"))]
    leads = [(lc, lead) for f, lc, lead in collision_leads(name) if f == "cut_in"]
    for lo, hi in bins:
        sel = [lead for lc, lead in leads if lo <= lc < hi]
        hit = sum(1 for lead in sel if lead is not None and lead >= 1.0 - 1e-9)
        print(f"{name}: plain cut-ins whose lane change starts {lo}-{hi} s before contact: "
              f"{len(sel)}, alerted >= 1 s ahead {hit}")


def main():
    if len(sys.argv) < 3 or sys.argv[1] not in ("scan", "score", "misses"):
        sys.exit(__doc__)
    if sys.argv[1] == "scan":
        scan(sys.argv[2], sys.argv[3:])
    elif sys.argv[1] == "score":
        for n in sys.argv[2:]:
            score(n)
    else:
        misses(sys.argv[2])


if __name__ == "__main__":
    main()
