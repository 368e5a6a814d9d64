//! `mlcp-audit scan` end to end: the real binary on CSV logs written in a fresh folder.

use crate::common;

use common::{stderr, stdout, Workdir};
use std::f64::consts::PI;

/// A canonical CSV of scripted vehicles: (id, role, x0, y0, v, lane change (t0, dur, dy)).
type Car = (u64, &'static str, f64, f64, f64, Option<(f64, f64, f64)>);

fn csv(cars: &[Car], dt: f64, t_end: f64) -> String {
    let mut s = String::from("t,actor_id,role,x,y,yaw,vx,vy,ax,ay,length,width\n");
    let n = (t_end / dt).round() as usize;
    for &(id, role, x0, y0, v, lc) in cars {
        for k in 0..=n {
            let t = k as f64 * dt;
            let (mut y, mut vy) = (y0, 0.0);
            if let Some((t0, dur, dy)) = lc {
                if t > t0 {
                    let u = ((t - t0) / dur).min(1.0);
                    y = y0 + dy * (1.0 - (PI * u).cos()) / 2.0;
                    if u < 1.0 {
                        vy = dy * PI / (2.0 * dur) * (PI * u).sin();
                    }
                }
            }
            let yaw = vy.atan2(v);
            s.push_str(&format!(
                "{t},{id},{role},{},{y},{yaw},{v},{vy},0,0,4.5,1.8\n",
                x0 + v * t
            ));
        }
    }
    s
}

fn cut_in_csv() -> String {
    csv(
        &[
            (0, "ego", 0.0, 0.0, 30.0, None),
            (1, "other", 20.0, 3.5, 27.0, Some((1.0, 3.0, -3.5))),
        ],
        0.05,
        8.0,
    )
}

fn safe_csv() -> String {
    csv(
        &[
            (0, "ego", 0.0, 0.0, 30.0, None),
            (1, "other", 25.0, 3.5, 30.0, None),
            (2, "other", -40.0, 0.0, 30.0, None),
        ],
        0.1,
        30.0,
    )
}

fn read(w: &Workdir, name: &str) -> String {
    std::fs::read_to_string(w.path(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn directory_with_a_corrupt_log_scans_the_rest_and_exits_4() {
    let w = Workdir::new();
    w.write("logs/a_cut_in.csv", cut_in_csv());
    w.write("logs/b_safe.csv", safe_csv());
    w.write(
        "logs/sub/c_corrupt.csv",
        "t,actor_id,role,x,y\n0,0,ego,abc,1\n",
    );
    w.write("logs/notes.txt", "not a log\n");
    let o = w.run(&["-q", "scan", "logs", "--ttc", "2.5", "--out", "out"]);
    assert_eq!(o.status.code(), Some(4), "{}{}", stdout(&o), stderr(&o));
    let logs = read(&w, "out/logs.csv");
    let line = |needle: &str| {
        logs.lines()
            .find(|l| l.contains(needle))
            .unwrap_or_else(|| panic!("{needle}: {logs}"))
            .to_string()
    };
    assert!(line("a_cut_in.csv").contains(",csv,ok,"), "{logs}");
    assert!(line("b_safe.csv").contains(",csv,ok,"), "{logs}");
    let bad = line("c_corrupt.csv");
    assert!(bad.contains(",error,") && bad.len() > 40, "{bad}");
    assert!(line("notes.txt").contains(",skipped,"), "{logs}");
    // Without -q the console names the log that was not scanned, and why.
    let o = w.run(&["scan", "logs", "--ttc", "2.5", "--out", "out2"]);
    assert_eq!(o.status.code(), Some(4));
    let err = stderr(&o);
    let said = err
        .lines()
        .find(|l| l.contains("c_corrupt.csv: not scanned: "))
        .unwrap_or_else(|| panic!("no line names the corrupt log: {err}"));
    assert!(said.len() > 60, "the reason is given: {said}");
    assert!(!err.contains("a_cut_in.csv: not scanned"), "{err}");
    let events = read(&w, "out/events.csv");
    let header = events.lines().next().unwrap();
    for col in [
        "log",
        "ego_id",
        "other_id",
        "kind",
        "start_t",
        "end_t",
        "peak_score",
        "collision_t",
        "lead_time_s",
        "at_fault",
        "at_fault_id",
        "rule",
        "evidence",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "{col} missing: {header}"
        );
    }
    let collision = events
        .lines()
        .find(|l| common::kind_is(l, "collision"))
        .expect("a collision row");
    assert!(
        collision.contains("a_cut_in.csv") && collision.contains(",other,1,cut_in,"),
        "{collision}"
    );
    assert!(!events.contains("b_safe.csv"), "{events}");
    let summary: serde_json::Value = serde_json::from_str(&read(&w, "out/summary.json")).unwrap();
    assert_eq!(summary["logs"]["error"], 1);
    assert_eq!(summary["logs"]["ok"], 2);
    assert_eq!(summary["events"]["collisions"], 1);
    assert_eq!(summary["events"]["collisions_alerted_1s_ahead"], 1);
    assert!(w.path("out/events.parquet").exists());
    assert!(stdout(&o).contains("collision"), "{}", stdout(&o));
}

#[test]
fn clean_logs_exit_0_and_findings_exit_3() {
    let w = Workdir::new();
    w.write("safe.csv", safe_csv());
    let o = w.run(&["-q", "scan", "safe.csv", "--ttc", "2.5", "--out", "o1"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(read(&w, "o1/events.csv").lines().count(), 1);
    w.write("cut.csv", cut_in_csv());
    let o = w.run(&[
        "-q", "scan", "cut.csv", "safe.csv", "--ttc", "2.5", "--out", "o2", "--jobs", "1",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
}

#[test]
fn unknown_ego_is_an_error_row() {
    let w = Workdir::new();
    w.write("cut.csv", cut_in_csv());
    let o = w.run(&[
        "-q", "scan", "cut.csv", "--ttc", "2.5", "--ego", "42", "--out", "o",
    ]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    let logs = read(&w, "o/logs.csv");
    assert!(logs.contains(",error,") && logs.contains("42"), "{logs}");
}

#[test]
fn bad_options_fail_with_a_message_naming_them() {
    let w = Workdir::new();
    w.write("cut.csv", cut_in_csv());
    w.write("fault.toml", "a_min_brake = 0\n");
    let o = w.run(&[
        "scan",
        "cut.csv",
        "--ttc",
        "2.5",
        "--fault-config",
        "fault.toml",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("a_min_brake"), "{}", stderr(&o));
    let o = w.run(&["scan", "cut.csv", "--ttc", "2.5", "--threshold", "1.5"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("threshold"), "{}", stderr(&o));
    // The TTC rule alone has no threshold: a valid one is refused too, not ignored.
    let o = w.run(&["scan", "cut.csv", "--ttc", "2.5", "--threshold", "0.5"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("--threshold 0.5 with --ttc 2.5"),
        "{}",
        stderr(&o)
    );
    for n in ["0", "11"] {
        let config = w.write("sub.toml", format!("[policy]\nstart_substeps = {n}\n"));
        let config = config.to_str().unwrap();
        let o = w.run(&["scan", "cut.csv", "--ttc", "2.5", "--scan-config", config]);
        assert_eq!(o.status.code(), Some(1));
        assert!(
            stderr(&o).contains(&format!("`start_substeps` = {n}")),
            "{}",
            stderr(&o)
        );
    }
    let o = w.run(&["scan", "cut.csv", "--ttc=-1"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--ttc"), "{}", stderr(&o));
    let o = w.run(&["scan"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn default_output_directory_is_reports_scan() {
    let w = Workdir::new();
    w.write("safe.csv", safe_csv());
    let o = w.run(&["-q", "scan", "safe.csv", "--ttc", "2.5"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(w.path("reports/scan/summary.json").exists());
    assert!(w.path("reports/scan/logs.csv").exists());
}
