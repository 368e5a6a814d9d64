"""CommonRoad-CriMe's time-to-collision, time headway and headway for a few ego/other/time-step
triples of CriMe's own example scenarios, written to tests/data/external/commonroad/crime_expected.csv.

Run once (CI does not need Python; the Rust test tests/it/commonroad_crime.rs reads the CSV):

    python3 -m venv /work/venv-crime
    /work/venv-crime/bin/pip install -r scripts/crime/requirements.txt
    /work/venv-crime/bin/python scripts/crime/crime_expected.py

Measures (commonroad_crime.measure): TTC (constant-acceleration TTC along the ego's lanelet,
Jansson 2005 eq. 5.26), THW (time until the ego's front, following its own recorded trajectory,
passes the other's rear as it is at the time step; along the ego's reference path) and HW
(distance along the reference path from the ego's front to the other's rear).
"""

import csv
import logging
import math
import sys
import warnings
from importlib.metadata import version
from pathlib import Path

from commonroad.common.file_reader import CommonRoadFileReader
from commonroad_crime.data_structure.configuration import CriMeConfiguration
from commonroad_crime.measure import HW, THW, TTC

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "external" / "commonroad"

# (scenario, ego, others, time steps). The OSC cut-in's ego is the one CriMe's own
# config_files/OSC_CutIn-1_2_T-1.yaml names; the US-101 egos are followers in a lane of traffic.
CASES = [
    ("OSC_CutIn-1_2_T-1", 3, [4], range(30, 81, 10)),
    ("USA_US101-5_1_T-1", 527, [523, 507], range(0, 41, 10)),
    ("USA_US101-5_1_T-1", 477, [472, 456, 450], range(0, 41, 10)),
    ("USA_US101-5_1_T-1", 554, [472, 527], range(0, 41, 10)),
]


def fmt(v: float) -> str:
    return "inf" if math.isinf(v) else ("nan" if math.isnan(v) else repr(float(v)))


def main() -> int:
    warnings.filterwarnings("ignore")
    logging.disable(logging.CRITICAL)
    crime = version("commonroad-crime")
    rows = []
    for name, ego, others, steps in CASES:
        scenario, _ = CommonRoadFileReader(str(DATA / f"{name}.xml")).open(
            lanelet_assignment=True
        )
        config = CriMeConfiguration()
        config.update(ego_id=ego, sce=scenario)
        ttc, thw, hw = TTC(config), THW(config), HW(config)
        for other in others:
            for step in steps:
                rows.append(
                    [
                        name,
                        ego,
                        other,
                        step,
                        fmt(ttc.compute(other, step, verbose=False)),
                        fmt(thw.compute(other, step, verbose=False)),
                        fmt(hw.compute(other, step, verbose=False)),
                        crime,
                    ]
                )
    out = DATA / "crime_expected.csv"
    with out.open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(
            ["scenario", "ego_id", "other_id", "time_step", "ttc_s", "thw_s", "hw_m", "crime_version"]
        )
        w.writerows(rows)
    print(f"{len(rows)} rows -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
