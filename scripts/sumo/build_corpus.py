"""Builds mlcp-audit's independent validation corpus with Eclipse SUMO (TraCI, sublane model):
forced unsafe cut-ins, cut-in then brake, pushed cut-ins, inattentive egos that rear-end, near
misses that miss by less than 1 m (found by bisection on the ego's reaction time), close parallel passes, and ordinary
SUMO traffic, at several speeds, densities, lane widths and vehicle sizes. Writes every log as a
canonical CSV and a ROS 2 MCAP bag at 10 Hz, and truth.csv from this script's own box check.

    python scripts/sumo/build_corpus.py --out validation/sumo [--seed 13]

The split column of truth.csv says which logs are `validation` (may be used to choose
thresholds) and which are `reported` (final numbers only). Never train on either."""

import argparse
import csv
import os
import random
import shutil
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import scenarios  # noqa: E402
import sim  # noqa: E402
import writers  # noqa: E402

LANE_WIDTHS = (3.2, 3.5, 3.75)
COLLISIONS = {"cut_in": 16, "cut_in_brake": 12, "pushed_cut_in": 12, "ego_rear_end": 16}
NEAR_MISSES = {"cut_in": 6, "cut_in_brake": 6, "pushed_cut_in": 6, "ego_rear_end": 6}
CLOSE_PASSES = 8
ORDINARY = 16
SCRIPTED_S = 20.0
ORDINARY_S = 60.0
IDS = {"ego": 0, "adv": 1, "lead": 2}
FIELDS = ["log", "mcap", "split", "family", "kind", "ego_id", "collision_t", "collision_ids",
          "lane_changer_id", "lc_start_t", "min_gap_m", "max_lat_speed_mps", "ego_speed_mps",
          "adversary_class", "adversary_length_m", "lane_width_m", "density", "duration_s", "seed"]


def actor_id(name):
    return IDS[name] if name in IDS else 3 + int(name[2:])


def draw(family, seed):
    rng = random.Random(seed)
    lane_width = rng.choice(LANE_WIDTHS)
    ego, scripted, meta, trigger, _ = scenarios.FAMILIES[family](rng, lane_width)
    density = rng.choice(["low", "medium", "high"])
    bg = scenarios.background(rng, ego, [ego] + scripted, density)
    meta.update(density=density, seed=seed)
    scn = {"actors": [ego] + scripted + bg, "lane_width": lane_width, "seed": seed, "meta": meta,
           "trigger": trigger, "scripted": scripted, "rng": rng}
    return scn


def reaction(scn, delay, decel):
    floor = min(min((b[2] for b in a.brakes), default=a.speed) for a in scn["scripted"])
    return (scn["trigger"] + delay, decel, max(0.0, floor - 1.0))


def _clean(truth):
    return not truth["missing"] and not truth["other_contact"]


def collision_run(family, seed, workdir):
    scn = draw(family, seed)
    rng = scn["rng"]
    react = None if rng.random() < 0.5 else reaction(scn, rng.uniform(1.2, 3.0), rng.uniform(4.0, 8.0))
    tracks, truth = sim.run(scn, SCRIPTED_S, react, workdir)
    if not _clean(truth) or truth["contact_t"] is None:
        return None
    if truth["contact_with"] not in ("adv", "lead"):
        return None
    lc = truth["lc_t"].get("adv")
    ref = lc if (lc is not None and family != "cut_in_brake") else scn["trigger"]
    if family == "cut_in_brake":
        ref = scn["trigger"]
    dt = truth["contact_t"] - (ref - 0.05 if ref is not None else 0.0)
    if truth["contact_t"] < 6.0 or (family != "ego_rear_end" and not 0.3 <= dt <= 4.5):
        return None
    return scn, tracks, truth


def near_miss_run(family, seed, workdir):
    """Bisection on the ego's reaction delay between a miss (react at once) and a contact."""
    scn = draw(family, seed)
    decel = scn["rng"].uniform(5.0, 8.0)
    lo, hi = 0.0, 3.0
    tracks, truth = sim.run(scn, SCRIPTED_S, reaction(scn, lo, decel), workdir)
    if not _clean(truth) or truth["contact_t"] is not None:
        return None
    best = (tracks, truth) if truth["min_gap"] < 1.0 else None
    t_hi, h = sim.run(scn, SCRIPTED_S, reaction(scn, hi, decel), workdir)
    if not _clean(h) or h["contact_t"] is None:
        return None
    for _ in range(9):
        mid = 0.5 * (lo + hi)
        tracks, truth = sim.run(scn, SCRIPTED_S, reaction(scn, mid, decel), workdir)
        if not _clean(truth):
            return None
        if truth["contact_t"] is None:
            lo = mid
            if 0.1 <= truth["min_gap"] < 1.0:
                best = (tracks, truth)
        else:
            hi = mid
        if best and best[1]["min_gap"] < 0.6:
            break
    if best is None or not 0.1 <= best[1]["min_gap"] < 1.0 or best[1]["min_gap_with"] not in ("adv", "lead"):
        return None
    return (scn,) + best


def close_pass_run(seed, workdir):
    """A parallel pass with < 1 m side clearance and no contact; the ego does not react."""
    scn = draw("close_pass", seed)
    tracks, truth = sim.run(scn, SCRIPTED_S, None, workdir)
    if not _clean(truth) or truth["contact_t"] is not None or truth["min_gap_with"] != "adv":
        return None
    if not 0.1 <= truth["min_gap"] < 1.0:
        return None
    return scn, tracks, truth


def ordinary_run(seed, workdir):
    rng = random.Random(seed)
    lane_width = rng.choice(LANE_WIDTHS)
    ego, meta = scenarios.ordinary(rng, lane_width)
    bg = scenarios.background(rng, ego, [ego], meta["density"])
    meta["seed"] = seed
    scn = {"actors": [ego] + bg, "lane_width": lane_width, "seed": seed, "meta": meta,
           "scripted": [], "trigger": None}
    tracks, truth = sim.run(scn, ORDINARY_S, None, workdir)
    if not _clean(truth) or truth["contact_t"] is not None:
        return None
    return scn, tracks, truth


def near_ego(tracks, reach_m=80.0):
    """Drops the vehicles that never come within reach_m of the ego (keeps the corpus small)."""
    ego = tracks["ego"]
    at = {round(t, 2): (x, y) for t, x, y in zip(ego["t"], ego["x"], ego["y"])}

    def close(tr):
        for t, x, y in zip(tr["t"], tr["x"], tr["y"]):
            e = at.get(round(t, 2))
            if e and abs(x - e[0]) < reach_m and abs(y - e[1]) < reach_m:
                return True
        return False

    return {k: tr for k, tr in tracks.items() if k == "ego" or close(tr)}


def save(out, name, split, kind, scn, tracks, truth, formats=("csv", "mcap")):
    named = {}
    for vname, tr in near_ego(tracks).items():
        tr["role"] = "ego" if vname == "ego" else "other"
        named[actor_id(vname)] = tr
    rel_mcap = f"{split}/mcap/{name}.mcap"
    # Without CSV copies the `log` column names the MCAP too (either --corpus-format reads it).
    rel_csv = f"{split}/csv/{name}.csv" if "csv" in formats else rel_mcap
    for rel in (rel_csv, rel_mcap):
        os.makedirs(os.path.dirname(os.path.join(out, rel)), exist_ok=True)
    if "csv" in formats:
        writers.write_csv(os.path.join(out, rel_csv), named)
    writers.write_mcap(os.path.join(out, rel_mcap), named, 0)
    meta = scn["meta"]
    adv = next((a for a in scn["actors"] if a.name == "adv"), None)
    other = truth["contact_with"] or truth["min_gap_with"]
    lc = truth["lc_t"].get("adv")
    duration = max(tr["t"][-1] for tr in tracks.values())
    return {
        "log": rel_csv, "mcap": rel_mcap, "split": split, "family": meta["family"], "kind": kind,
        "ego_id": 0,
        "collision_t": f"{truth['contact_t']:.3f}" if truth["contact_t"] is not None else "",
        "collision_ids": f"0-{actor_id(truth['contact_with'])}" if truth["contact_t"] is not None else "",
        "lane_changer_id": actor_id("adv") if lc is not None else "",
        "lc_start_t": f"{lc:.2f}" if lc is not None else "",
        "min_gap_m": ("0.000" if truth["contact_t"] is not None
                      else f"{truth['min_gap']:.3f}" if truth["min_gap"] < 1e9 else ""),
        "max_lat_speed_mps": f"{truth['max_lat_speed']:.2f}",
        "ego_speed_mps": meta["ego_speed"],
        "adversary_class": adv.dims["cls"] if adv else "",
        "adversary_length_m": adv.dims["length"] if adv else "",
        "lane_width_m": scn["lane_width"], "density": meta["density"],
        "duration_s": f"{duration:.1f}", "seed": meta["seed"],
        "_other": other,
    }


def produce(label, count, make, seed0, out, kind, log, only=None, formats=("csv", "mcap"),
            every=4):
    """Makes `count` logs; every `every`-th one (k % every == every - 1) goes to the validation
    split, the rest to the reported one, unless `only` names a split for all."""
    rows, seed, k = [], seed0, 0
    while k < count:
        seed += 1
        got = make(seed)
        if got is None:
            continue
        split = only or ("validation" if k % every == every - 1 else "reported")
        rows.append(save(out, f"{label}_{k:02d}", split, kind, *got, formats=formats))
        log(f"{label}_{k:02d} seed {seed}: {kind} {rows[-1]['collision_t'] or rows[-1]['min_gap_m']}")
        k += 1
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="validation/sumo")
    ap.add_argument("--seed", type=int, default=13)
    ap.add_argument("--scale", type=float, default=1.0, help="multiply every count (quick trials)")
    ap.add_argument("--all-validation", action="store_true",
                    help="every log in the validation split (an extra corpus for choosing only)")
    ap.add_argument("--all-reported", action="store_true",
                    help="every log in the reported split (a fresh hold-out part, scored once)")
    ap.add_argument("--mcap-only", action="store_true",
                    help="write no CSV copies (the `log` column names the MCAP)")
    ap.add_argument("--ordinary-only", type=int, metavar="N",
                    help="only N ordinary-traffic logs, alternately validation and reported (a "
                         "corpus long enough to measure false alerts per hour)")
    a = ap.parse_args()
    if a.all_validation and a.all_reported:
        ap.error("--all-validation and --all-reported exclude each other")
    only = "validation" if a.all_validation else "reported" if a.all_reported else None
    formats = ("mcap",) if a.mcap_only else ("csv", "mcap")
    for sub in ("validation", "reported"):
        shutil.rmtree(os.path.join(a.out, sub), ignore_errors=True)
    os.makedirs(a.out, exist_ok=True)
    work = tempfile.mkdtemp(prefix="sumo_corpus_")
    n = lambda c: max(1, round(c * a.scale))  # noqa: E731
    log = lambda s: print(s, flush=True)  # noqa: E731
    rows = []
    if a.ordinary_only:
        rows += produce("ordinary", a.ordinary_only, lambda s: ordinary_run(s, work),
                        a.seed * 1_000_000 + 900_000, a.out, "ordinary", log, only, formats,
                        every=2)
    for i, fam in enumerate(COLLISIONS if not a.ordinary_only else ()):
        base = a.seed * 1_000_000 + i * 100_000
        rows += produce(f"{fam}_collision", n(COLLISIONS[fam]),
                        lambda s, f=fam: collision_run(f, s, work), base, a.out, "collision", log,
                        only, formats)
        rows += produce(f"{fam}_near_miss", n(NEAR_MISSES[fam]),
                        lambda s, f=fam: near_miss_run(f, s, work), base + 50_000, a.out, "near_miss", log,
                        only, formats)
    if not a.ordinary_only:
        rows += produce("close_pass_near_miss", n(CLOSE_PASSES), lambda s: close_pass_run(s, work),
                        a.seed * 1_000_000 + 800_000, a.out, "near_miss", log, only, formats)
        rows += produce("ordinary", n(ORDINARY), lambda s: ordinary_run(s, work),
                        a.seed * 1_000_000 + 900_000, a.out, "ordinary", log, only, formats)
    with open(os.path.join(a.out, "truth.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, FIELDS, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    sim.shutdown()
    shutil.rmtree(work, ignore_errors=True)
    print(f"{len(rows)} logs in {a.out}")


if __name__ == "__main__":
    main()
