//! Our headway, time headway and time-to-collision on CommonRoad-CriMe's own example scenarios
//! against CriMe's values (`tests/data/external/commonroad/crime_expected.csv`, written once by
//! `scripts/crime/crime_expected.py` with CriMe 0.4.2; no Python here). The README's
//! "CommonRoad scenarios" section gives the definitions compared, where CriMe's differ from
//! ours, and the tolerances.

use mlcp_features::road::headway::{
    headway_m, path_time_headway_s, time_headway_s, ttc_const_accel_s,
};
use mlcp_features::road::RoadFrame;
use mlcp_frame::{ActorTrack, TrajectoryFrame};
use mlcp_ingest::{read_log, ReadOptions};
use std::collections::HashMap;
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("tests/data/external/commonroad")
        .join(name)
}

/// One row of CriMe's values.
struct Expected {
    scenario: String,
    ego: u64,
    other: u64,
    step: u32,
    ttc_s: f64,
    thw_s: f64,
    hw_m: f64,
}

fn expected() -> Vec<Expected> {
    let text = std::fs::read_to_string(data("crime_expected.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "scenario,ego_id,other_id,time_step,ttc_s,thw_s,hw_m,crime_version"
    );
    lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            assert_eq!(c[7], "0.4.2", "CriMe version of row `{l}`");
            Expected {
                scenario: c[0].into(),
                ego: c[1].parse().unwrap(),
                other: c[2].parse().unwrap(),
                step: c[3].parse().unwrap(),
                ttc_s: c[4].parse().unwrap(),
                thw_s: c[5].parse().unwrap(),
                hw_m: c[6].parse().unwrap(),
            }
        })
        .collect()
}

/// Our measures for one row, from the file's own states (not conditioned, as CriMe reads them).
#[derive(Debug)]
struct Ours {
    /// Bumper-to-bumper gap along our road frame.
    hw_m: f64,
    /// CriMe's HW points (below) projected on our road frame.
    hw_crime_points_m: f64,
    /// Gap over the ego's speed along the road.
    thw_s: f64,
    /// Along the ego's recorded path, as CriMe's THW.
    thw_path_s: f64,
    /// Constant-acceleration TTC along the road from our road-frame kinematics.
    ttc_s: f64,
    /// The same formula with the inputs built the way CriMe builds them (below).
    ttc_crime_inputs_s: f64,
    /// The same with CriMe's own HW as the gap (our kinematics only).
    ttc_crime_gap_s: f64,
}

/// np.gradient of the speeds, as CriMe derives every state's acceleration (the file's own
/// accelerations are not used): central differences inside, one-sided at the ends.
fn speed_gradient(tr: &ActorTrack, i: usize) -> f64 {
    let v = |j: usize| tr.vx[j].hypot(tr.vy[j]);
    let n = tr.len();
    let (a, b) = if i == 0 {
        (0, 1)
    } else if i == n - 1 {
        (n - 2, n - 1)
    } else {
        (i - 1, i + 1)
    };
    (v(b) - v(a)) / (tr.t[b] - tr.t[a])
}

fn index_at(tr: &ActorTrack, t: f64) -> usize {
    tr.t.iter().position(|&ti| (ti - t).abs() < 1e-6).unwrap()
}

fn ours(frame: &TrajectoryFrame, row: &Expected) -> Ours {
    let ego_tr = frame.track(row.ego).unwrap();
    let other_tr = frame.track(row.other).unwrap();
    let road = RoadFrame::from_track(&ego_tr, 3.5);
    let t = row.step as f64 * 0.1;
    let (ie, io) = (index_at(&ego_tr, t), index_at(&other_tr, t));
    let (e, o) = (ego_tr.sample(ie), other_tr.sample(io));
    let hint = road.seg_at_time(t);
    let (pe, po) = (road.pose(&e, hint), road.pose(&o, hint));
    let gap = headway_m(&pe, &po);
    // CriMe's HW takes `position ± length / 2` on 2-D positions: both coordinates of each
    // centre shift by half the length, which lies along the road only when it runs along x.
    let s = |x: f64, y: f64| road.project(x, y, hint);
    let (fo, fe) = (
        s(o.x - o.length / 2.0, o.y - o.length / 2.0),
        s(e.x + e.length / 2.0, e.y + e.length / 2.0),
    );
    let hw_crime_points_m = fo.s - fe.s;
    // CriMe's TTC inputs: speeds and accelerations times the cosine of the lanelet's absolute
    // orientation (tx, the road tangent's x component, here); the other's acceleration as a
    // magnitude (its sign is lost); accelerations from np.gradient of the speeds; and the speed
    // as CriMe's states hold it after its own conversion: (v cos θ, v sin θ) for the initial
    // state, but (v, v sin θ) for trajectory states, whose x component is not converted.
    let (fte, fto) = (s(e.x, e.y).tx, s(o.x, o.y).tx);
    let (ae, ao) = (speed_gradient(&ego_tr, ie), speed_gradient(&other_tr, io));
    let crime_v = |tr: &ActorTrack, i: usize| {
        let (v, (sin, cos)) = (tr.vx[i].hypot(tr.vy[i]), tr.yaw[i].sin_cos());
        let vx = if i == 0 { v * cos } else { v };
        (vx, vx.hypot(v * sin))
    };
    let ((vex, ve), (_, vo)) = (crime_v(&ego_tr, ie), crime_v(&other_tr, io));
    let v_e = vex.signum() * ve * fte;
    let v_o = vo * fto;
    let a_e = (ae * e.yaw.cos()).signum() * ae.abs() * fte;
    let a_o = ao.abs() * fto;
    let crime_d = if hw_crime_points_m < 0.0 {
        f64::INFINITY
    } else {
        hw_crime_points_m
    };
    Ours {
        hw_m: gap,
        hw_crime_points_m,
        thw_s: time_headway_s(&pe, &po),
        thw_path_s: path_time_headway_s(&road, &ego_tr, ie, po.s - po.half_s),
        ttc_s: ttc_const_accel_s(gap, po.v_s - pe.v_s, po.a_s - pe.a_s),
        ttc_crime_inputs_s: ttc_const_accel_s(crime_d, v_o - v_e, a_o - a_e),
        ttc_crime_gap_s: ttc_const_accel_s(row.hw_m, v_o - v_e, a_o - a_e),
    }
}

/// The rows with our values (each scenario read once, by the reader `scan` uses).
fn rows() -> Vec<(Expected, Ours)> {
    let mut frames: HashMap<String, TrajectoryFrame> = HashMap::new();
    expected()
        .into_iter()
        .map(|row| {
            let frame = frames.entry(row.scenario.clone()).or_insert_with(|| {
                let p = data(&format!("{}.xml", row.scenario));
                read_log(&p, &ReadOptions::default()).unwrap().frame
            });
            let o = ours(frame, &row);
            println!(
                "{} ego {} other {} step {}: HW {} | {:.2} ({:.2} ours) · THW {} | {:.2} ({:.2} \
                 gap/v) · TTC {} | {:.2} [{:.3} on CriMe's HW] ({:.2} ours)",
                row.scenario,
                row.ego,
                row.other,
                row.step,
                row.hw_m,
                o.hw_crime_points_m,
                o.hw_m,
                row.thw_s,
                o.thw_path_s,
                o.thw_s,
                row.ttc_s,
                o.ttc_crime_inputs_s,
                o.ttc_crime_gap_s,
                o.ttc_s
            );
            (row, o)
        })
        .collect()
}

/// Constant-acceleration TTCs beyond this are "no collision" (s).
const TTC_HORIZON_S: f64 = 60.0;

fn capped(ttc: f64) -> f64 {
    if ttc > TTC_HORIZON_S {
        f64::INFINITY
    } else {
        ttc
    }
}

#[test]
fn commonroad_crime_measures_are_reproduced() {
    let rows = rows();
    assert!(rows.len() >= 40);
    let (mut n_thw, mut n_ttc) = (0, 0);
    for (x, o) in &rows {
        let id = format!(
            "{} ego {} other {} step {}",
            x.scenario, x.ego, x.other, x.step
        );
        // HW: the same points on two reference lines (ours from the ego's path, CriMe's the
        // lanelets' centre line).
        let tol = 0.3 + 0.015 * x.hw_m;
        assert!(
            (o.hw_crime_points_m - x.hw_m).abs() <= tol,
            "{id}: HW {} vs CriMe {}",
            o.hw_crime_points_m,
            x.hw_m
        );
        // THW along the recorded path: both land on a sample; one step apart at most, plus the
        // reference lines' difference over the ego's speed.
        if x.thw_s.is_finite() {
            n_thw += 1;
            assert!(
                (o.thw_path_s - x.thw_s).abs() <= 0.1 + 1e-9,
                "{id}: THW {} vs CriMe {}",
                o.thw_path_s,
                x.thw_s
            );
        }
        // TTC: the same formula on inputs built like CriMe's; both "no collision" (infinite,
        // or beyond the horizon, where a near-zero discriminant flips with millimetres), or
        // both finite and within 5 %.
        let (theirs, mine) = (capped(x.ttc_s), capped(o.ttc_crime_inputs_s));
        if theirs.is_finite() {
            n_ttc += 1;
        }
        let same = (theirs.is_infinite() && mine.is_infinite())
            || (theirs.is_finite()
                && mine.is_finite()
                && (mine - theirs).abs() <= 0.05 * theirs + 0.01);
        assert!(
            same,
            "{id}: TTC {} vs CriMe {}",
            o.ttc_crime_inputs_s, x.ttc_s
        );
    }
    assert!(
        n_thw >= 25 && n_ttc >= 2,
        "{n_thw} THW and {n_ttc} TTC rows compared"
    );
}

#[test]
fn where_the_road_runs_along_x_our_own_headway_is_crimes() {
    // The OSC cut-in's road runs along x: there CriMe's HW points are the bumpers, and our
    // bumper-to-bumper headway is the same measurement.
    let rows = rows();
    let cut_in: Vec<_> = rows
        .iter()
        .filter(|(x, _)| x.scenario == "OSC_CutIn-1_2_T-1")
        .collect();
    assert_eq!(cut_in.len(), 6);
    for (x, o) in cut_in {
        assert!(
            (o.hw_m - x.hw_m).abs() <= 0.1,
            "step {}: {} vs CriMe {}",
            x.step,
            o.hw_m,
            x.hw_m
        );
    }
}
