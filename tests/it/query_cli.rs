//! `mlcp-audit query` end to end: the real binary on sample logs that `mlcp-audit samples` writes
//! into a fresh folder (known truth in `truth.csv`), for every way of choosing the moment, the
//! JSON and plot outputs, and every bad input.

use crate::common;

use common::{stderr, stdout, Workdir};

/// A fresh folder with the sample logs written by the real `samples` command.
struct Samples {
    w: Workdir,
}

impl Samples {
    fn new() -> Self {
        let w = Workdir::new();
        let o = w.run(&["-q", "samples", "--out", "s"]);
        assert!(o.status.success(), "samples: {}", stderr(&o));
        Samples { w }
    }

    fn log(&self, rel: &str) -> String {
        self.w.path("s").join(rel).display().to_string()
    }

    /// The truth row of a sample log (columns of `truth.csv`).
    fn truth(&self, rel: &str) -> Vec<String> {
        let text = std::fs::read_to_string(self.w.path("s/truth.csv")).unwrap();
        let line = text.lines().find(|l| l.starts_with(rel)).unwrap();
        line.split(',').map(str::to_string).collect()
    }

    fn query(&self, args: &[&str]) -> std::process::Output {
        let mut all = vec!["-q", "query"];
        all.extend_from_slice(args);
        self.w.run(&all)
    }

    fn json(&self, args: &[&str]) -> serde_json::Value {
        let mut a = args.to_vec();
        a.push("--json");
        let o = self.query(&a);
        assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
        serde_json::from_str(&stdout(&o)).unwrap_or_else(|e| panic!("{e}: {}", stdout(&o)))
    }
}

#[test]
fn collision_mode_answers_with_alert_fault_and_counterfactuals() {
    let rel = "csv/cut_in_collision_9.csv";
    let sm = Samples::new();
    let t = sm.truth(rel);
    let tc: f64 = t[5].parse().unwrap();
    let o = sm.query(&[&sm.log(rel), "--collision", "1"]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(3), "{out}{}", stderr(&o));
    assert!(out.contains("collision 1 of 1"), "{out}");
    assert!(
        out.contains("fault:     OTHER (actor 1), rule cut_in"),
        "{out}"
    );
    assert!(out.contains("s before contact"), "{out}");
    assert!(out.contains("kinematic estimate"), "{out}");
    assert!(
        out.contains("had the ego braked at the first alert"),
        "{out}"
    );
    let r = sm.json(&[&sm.log(rel), "--collision", "1"]);
    let t_got = r["moment"]["t"].as_f64().unwrap();
    assert!((t_got - tc).abs() < 0.06, "{t_got} vs {tc}");
    assert_eq!(r["moment"]["kind"], "collision");
    assert_eq!(r["fault"]["at_fault_id"], 1);
    assert_eq!(r["focus_id"], 1);
    let lead = r["alert"]["lead_time_s"].as_f64().unwrap();
    assert!(lead > 0.5 && lead < 3.0, "{lead}");
    // The timeline covers [moment − 5, moment + 1] at the model step, clipped to the log.
    let rows = r["actors"][0]["rows"].as_array().unwrap();
    assert!(rows.len() >= 24, "{}", rows.len());
    let fams = r["counterfactuals"]["perturbation"]["families"]
        .as_array()
        .unwrap();
    assert_eq!(fams.len(), 5);
    assert!(fams.iter().any(|f| !f["found"].is_null()), "{fams:?}");
}

#[test]
fn time_mode_on_mcap_and_highd_logs() {
    let sm = Samples::new();
    let rel = "mcap/near_miss_7.mcap";
    let at: f64 = sm.truth(rel)[10].parse::<f64>().unwrap() + 3.0;
    let r = sm.json(&[
        &sm.log(rel),
        "--at",
        &at.to_string(),
        "--before",
        "3",
        "--after",
        "2",
    ]);
    assert_eq!(r["moment"]["kind"], "time");
    assert!(r["collision"].is_null());
    let w = &r["window"];
    assert!((w["start_t"].as_f64().unwrap() - (at - 3.0)).abs() < 1e-9);
    assert!((w["end_t"].as_f64().unwrap() - (at + 2.0)).abs() < 1e-9);
    // Without a collision the rules judge the first dangerous stretch, or say why not.
    assert!(r["fault"]["source"].is_string(), "{}", r["fault"]);
    assert!(r["counterfactuals"]["braking_skipped"].is_string());
    // highD has no ego column: the ego must be named.
    let h = sm.log("highd/01_tracks.csv");
    let o = sm.query(&[&h, "--at", "8"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("the log has no ego vehicle: pass --ego ID (actors: 0, 1, 2)"),
        "{}",
        stderr(&o)
    );
    let r = sm.json(&[
        &h,
        "--at",
        "8",
        "--ego",
        "0",
        "--actor",
        "1",
        "--no-counterfactual",
    ]);
    assert_eq!(r["ego_id"], 0);
    assert_eq!(r["actors"].as_array().unwrap().len(), 1);
    assert!(r["counterfactuals"].is_null());
}

#[test]
fn event_mode_follows_the_scan_numbering() {
    let sm = Samples::new();
    let rel = "csv/ego_rear_end_9.csv";
    let w = Workdir::new();
    let o = w.run(&["-q", "scan", &sm.log(rel), "--out", "out"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let events = std::fs::read_to_string(w.path("out/events.csv")).unwrap();
    let header: Vec<&str> = events.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = events
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert!(!rows.is_empty());
    for (i, row) in rows.iter().enumerate() {
        let r = sm.json(&[
            &sm.log(rel),
            "--event",
            &(i + 1).to_string(),
            "--no-counterfactual",
        ]);
        let e = &r["moment"]["event"];
        assert_eq!(e["kind"], row[col("kind")], "event {}", i + 1);
        let start: f64 = row[col("start_t")].parse().unwrap();
        assert!(
            (e["start_t"].as_f64().unwrap() - start).abs() < 1e-3,
            "event {}",
            i + 1
        );
        assert_eq!(r["moment"]["of"], rows.len());
    }
    let o = sm.query(&[&sm.log(rel), "--event", &(rows.len() + 1).to_string()]);
    assert_eq!(o.status.code(), Some(1));
    let msg = stderr(&o);
    assert!(
        msg.contains(&format!("event(s), numbered 1..{}", rows.len())),
        "{msg}"
    );
}

/// A collision's query gives the impact, the 5-s pre-crash record of both vehicles (recorded and
/// conditioned) and the braking grid; `--plot` writes the record's figure beside the plot.
#[test]
fn a_collision_has_its_impact_pre_crash_record_and_braking_grid() {
    let sm = Samples::new();
    let rel = "csv/ego_rear_end_9.csv";
    let r = sm.json(&[&sm.log(rel), "--collision", "1"]);
    let c = &r["collision"];
    let (ego_v, closing) = (
        c["ego_speed_mps"].as_f64().unwrap(),
        c["closing_speed_mps"].as_f64().unwrap(),
    );
    assert!(
        ego_v > 5.0 && closing > 5.0 && closing <= ego_v + 0.5,
        "{c}"
    );
    let p = &r["pre_crash"];
    let vehicles = p["vehicles"].as_array().unwrap();
    assert_eq!(vehicles.len(), 2, "{p}");
    let tc = p["impact_t"].as_f64().unwrap();
    for v in vehicles {
        let rows = v["rows"].as_array().unwrap();
        // Every sample of the 5 s before the impact, at the log's rate.
        let dt = rows[1]["t"].as_f64().unwrap() - rows[0]["t"].as_f64().unwrap();
        let n = (5.0 / dt).round() as usize;
        assert!(
            rows.len() + 2 >= n && rows.len() <= n + 1,
            "{} rows at {dt} s",
            rows.len()
        );
        for row in rows {
            let dt = row["t_to_impact_s"].as_f64().unwrap();
            assert!((-5.0 - 1e-9..0.0).contains(&dt), "{row}");
            assert!(row["raw_speed_mps"].as_f64().is_some(), "{row}");
        }
        let last = rows.last().unwrap();
        assert!(
            (last["speed_mps"].as_f64().unwrap() - last["raw_speed_mps"].as_f64().unwrap()).abs()
                < 0.5,
            "{last}"
        );
    }
    // The ego brakes in the record (the sample log's inattentive ego brakes late).
    assert!(vehicles[0]["braking_onset_t"]
        .as_f64()
        .is_some_and(|t| t < tc));
    let grid = r["counterfactuals"]["braking_grid"].as_array().unwrap();
    assert_eq!(grid.len(), 9);
    let recorded = r["counterfactuals"]["braking"]["recorded_speed_at_collision_mps"]
        .as_f64()
        .unwrap();
    for g in grid {
        assert!(
            g["braking_speed_at_collision_mps"].as_f64().unwrap() <= recorded + 0.1,
            "{g}"
        );
    }
    let text = stdout(&sm.query(&[&sm.log(rel), "--collision", "1"]));
    assert!(
        text.contains("pre-crash record") && text.contains("braking grid"),
        "{text}"
    );
    let w = &sm.w;
    let o = w.run(&[
        "-q",
        "query",
        &sm.log(rel),
        "--collision",
        "1",
        "--plot",
        "crash.svg",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let svg = std::fs::read_to_string(w.path("crash.precrash.svg")).unwrap();
    assert!(
        svg.contains("time to impact") && svg.contains("yaw rate"),
        "{}",
        &svg[..200]
    );
}

#[test]
fn plots_are_written_as_png_and_svg() {
    let sm = Samples::new();
    let w = &sm.w;
    let l = sm.log("csv/cut_in_collision_9.csv");
    for name in ["q.png", "q.svg"] {
        let o = w.run(&[
            "-q",
            "query",
            &l,
            "--collision",
            "1",
            "--plot",
            name,
            "--no-counterfactual",
        ]);
        assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
        let bytes = std::fs::read(w.path(name)).unwrap();
        assert!(bytes.len() > 10_000, "{name}: {} bytes", bytes.len());
        if name.ends_with("png") {
            assert_eq!(&bytes[1..4], b"PNG");
        } else {
            let text = String::from_utf8(bytes).unwrap();
            assert!(text.contains("<svg") && text.contains("MLCP score"));
        }
    }
    let o = w.run(&["-q", "query", &l, "--collision", "1", "--plot", "q.txt"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("must end in .png or .svg"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn bad_inputs_say_what_is_available() {
    let sm = Samples::new();
    let cut = sm.log("csv/cut_in_collision_9.csv");
    let safe = sm.log("csv/safe_traffic_9.csv");
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![&cut, "--at", "999"],
            "--at 999: outside the log, which runs from 0.000 s to 12.750 s",
        ),
        (vec![&cut, "--at", "-1"], "outside the log, which runs from"),
        (
            vec![&safe, "--collision", "1"],
            "--collision 1: the log has no collision (0 detected)",
        ),
        (
            vec![&cut, "--collision", "2"],
            "--collision 2: the log has 1 collision(s): 1: t = 12.7",
        ),
        (
            vec![&cut, "--collision", "0"],
            "collisions are numbered from 1",
        ),
        (
            vec![&cut, "--at", "5", "--actor", "99"],
            "--actor 99: no such actor in the log (actors: 0, 1, 2)",
        ),
        (
            vec![&cut, "--at", "5", "--actor", "0"],
            "--actor 0 is the ego of this query",
        ),
        (
            vec![&cut, "--at", "5", "--ego", "42"],
            "--ego 42: no such actor in the log (actors: 0, 1, 2)",
        ),
        (
            vec![&safe, "--event", "1"],
            "--event 1: the log's scan has no events",
        ),
        (
            vec![&cut, "--at", "5", "--before", "-2"],
            "--before -2: must be zero or a positive",
        ),
        (
            vec![&cut, "--at", "5", "--brake-decel", "0"],
            "--brake-decel 0: must be a positive",
        ),
    ];
    for (args, want) in cases {
        let o = sm.query(&args);
        let msg = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {msg}");
        assert!(msg.contains(want), "{args:?}: {msg}");
        assert!(!msg.contains("panicked"), "{msg}");
    }
    // A log that fails to read: the ingest error, naming the file and the column.
    let w = &sm.w;
    let bad = w.write("bad.csv", "t,actor_id,role,x,y\n0,0,ego,abc,1\n");
    let o = w.run(&["-q", "query", bad.to_str().unwrap(), "--at", "0"]);
    let msg = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{msg}");
    assert!(
        msg.contains("reading the log") && msg.contains("bad.csv"),
        "{msg}"
    );
    // Choosing no moment, or two, is a usage error.
    assert_eq!(sm.query(&[cut.as_str()]).status.code(), Some(2));
    assert_eq!(
        sm.query(&[&cut, "--at", "1", "--collision", "1"])
            .status
            .code(),
        Some(2)
    );
}
