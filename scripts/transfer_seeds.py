#!/usr/bin/env python3
"""Means over seeds of `eval --experiment transfer` runs on the two SUMO validation sets.

Usage: scripts/transfer_seeds.py LABEL=PATTERN [LABEL=PATTERN ...]

PATTERN names one model's runs with `{s}` for the seed (0-3), e.g.
reports/trial/sl3-s{s} (the outputs of your own runs): it reads PATTERN-val/ (the main corpus's validation
part) and PATTERN-extra/ (validation/sumo-holdouts/extra), each a `transfer.csv` + `transfer_curve.csv`,
and the model's card at DIR/cards/NAME.card.json. Prints one Markdown row per label: the
conformal thresholds' range, the in-simulation held-out F1 at the majority vote, the extra
corpus at the model's own threshold, the best recall >= 1 s of the threshold sweep with no false
alert, with at most 15 per hour, and with at most 28 of 32 near misses alerted (the TTC rule's
count there), and the main validation part at the own threshold. Standard library only; it
reads validation results and chooses nothing.
"""
import csv
import json
import os
import sys


def all_row(d):
    for r in csv.DictReader(open(os.path.join(d, "transfer.csv"))):
        if r["scorer"].startswith("mlcp") and r["family"] == "all":
            return r
    raise SystemExit(f"{d}/transfer.csv: no mlcp 'all' row")


def sweep(d):
    path = os.path.join(d, "transfer_curve.csv")
    return [r for r in csv.DictReader(open(path)) if r["scorer"] == "mlcp"]


def best(curve, ok):
    v = [float(r["recall_1s"]) for r in curve if ok(r)]
    return max(v) if v else 0.0


def mean(xs):
    return sum(xs) / len(xs)


def main(specs):
    print(
        "| variant | seeds | conformal thresholds | in-sim test F1 (majority) | extra corpus at own "
        "threshold: recall ≥ 1 s / ≥ 3 s, near misses (of 32), false alerts / h | best recall ≥ 1 s "
        "with no false alert | with ≤ 15 / h | at ≤ 28/32 near misses (the TTC rule's) | main "
        "validation part at own threshold: recall ≥ 1 s, false alerts / h |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for spec in specs:
        if "=" not in spec:
            raise SystemExit(f"expected LABEL=PATTERN, got {spec!r}")
        label, pattern = spec.split("=", 1)
        cols = {k: [] for k in "thr f1 r1 r3 nm fa b0 b15 bnm vr vfa".split()}
        for s in range(4):
            base = pattern.format(s=s)
            if not os.path.exists(base + "-extra/transfer_curve.csv"):
                continue
            card_path = os.path.join(
                os.path.dirname(base), "cards", os.path.basename(base) + ".card.json"
            )
            card = json.load(open(card_path))
            cols["thr"].append(card["threshold"]["value"])
            cols["f1"].append(card["metrics"]["test_majority"]["f1"])
            a = all_row(base + "-extra")
            cols["r1"].append(float(a["recall_1s"]))
            cols["r3"].append(float(a["recall_3s"]))
            cols["nm"].append(int(a["near_misses_alerted"]))
            cols["fa"].append(float(a["false_alerts_per_hour"]))
            v = all_row(base + "-val")
            cols["vr"].append(float(v["recall_1s"]))
            cols["vfa"].append(float(v["false_alerts_per_hour"]))
            c = sweep(base + "-extra")
            fa = lambda r: float(r["false_alerts_per_hour"])
            cols["b0"].append(best(c, lambda r: fa(r) == 0))
            cols["b15"].append(best(c, lambda r: fa(r) <= 15.1))
            cols["bnm"].append(best(c, lambda r: int(r["near_misses_alerted"]) <= 28))
        if not cols["thr"]:
            print(f"| {label} | 0 | – | – | – | – | – | – | – |")
            continue
        m = {k: mean(v) for k, v in cols.items()}
        print(
            f"| {label} | {len(cols['thr'])} | {min(cols['thr']):.3f}–{max(cols['thr']):.3f} | "
            f"{m['f1']:.3f} | {m['r1']:.3f} / {m['r3']:.3f}, {m['nm']:.1f}, {m['fa']:.1f} | "
            f"{m['b0']:.3f} | {m['b15']:.3f} | {m['bnm']:.3f} | {m['vr']:.3f}, {m['vfa']:.1f} |"
        )


if __name__ == "__main__":
    if len(sys.argv) < 2:
        raise SystemExit(__doc__)
    main(sys.argv[1:])
