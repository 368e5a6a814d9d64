//! The real binary on CommonRoad-CriMe's own example scenarios (`tests/data/external/commonroad/`,
//! see its SOURCES.md): `inspect`, `scan` (each vehicle in turn, and `--ego`), `convert`, and a
//! bad file in a directory scan.

use crate::common;

use common::{csv_rows, stderr, stdout, Workdir};
use serde_json::Value;
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/external/commonroad")
        .join(name)
}

fn s(p: &std::path::Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn inspect_describes_the_us101_scene_reads_a_2018_file_and_rejects_a_2017_one() {
    let w = Workdir::new();
    let us101 = data("USA_US101-5_1_T-1.xml");
    let o = w.run(&["inspect", "--json", s(&us101)]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    let r = &v[0];
    assert_eq!(r["meta"]["format"], "commonroad");
    assert_eq!(r["actors"].as_array().unwrap().len(), 25);
    assert!(r["actors"]
        .as_array()
        .unwrap()
        .iter()
        .all(|a| a["role"] == "other"));
    assert!((r["duration_s"].as_f64().unwrap() - 10.0).abs() < 1e-9);
    let a477 = r["actors"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["actor_id"] == 477)
        .unwrap();
    assert_eq!(a477["samples"], 101);
    assert!((a477["rate_hz"].as_f64().unwrap() - 10.0).abs() < 1e-6);

    // The 2018b format (`<obstacle>` with a `<role>`): its four dynamic obstacles.
    let o = w.run(&["inspect", "--json", s(&data("DEU_Gar-1_1_T-1.xml"))]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v[0]["actors"].as_array().unwrap().len(), 4, "{v}");
    // The 2017 format is refused, naming the file.
    let old = std::fs::read_to_string(data("DEU_Gar-1_1_T-1.xml"))
        .unwrap()
        .replace("commonRoadVersion=\"2018b\"", "commonRoadVersion=\"2017a\"");
    w.write("DEU_Gar-2017a.xml", old.as_bytes());
    let o = w.run(&["inspect", s(&w.path("DEU_Gar-2017a.xml"))]);
    assert_eq!(o.status.code(), Some(4));
    let text = stdout(&o) + &stderr(&o);
    assert!(
        text.contains("DEU_Gar-2017a.xml") && text.contains("2017a is not supported"),
        "{text}"
    );
}

#[test]
fn scanning_the_folder_finds_no_collision_in_recorded_traffic_and_lists_the_bad_file() {
    let w = Workdir::new();
    let out = w.path("scan");
    // A truncated copy of a real scenario beside the real ones: one error row, the rest go on.
    let cut = std::fs::read(data("OSC_CutIn-1_2_T-1.xml")).unwrap();
    let dir = w.path("logs");
    std::fs::create_dir_all(&dir).unwrap();
    for f in [
        "USA_US101-5_1_T-1.xml",
        "OSC_CutIn-1_2_T-1.xml",
        "DEU_Gar-1_1_T-1.xml",
    ] {
        std::fs::copy(data(f), dir.join(f)).unwrap();
    }
    w.write("logs/truncated.xml", &cut[..cut.len() / 3]);
    let o = w.run(&["-q", "scan", "logs", "--out", s(&out)]);
    assert_eq!(
        o.status.code(),
        Some(4),
        "bad inputs listed: {}",
        stderr(&o)
    );
    let logs = csv_rows(&std::fs::read_to_string(out.join("logs.csv")).unwrap());
    let row = |name: &str| logs.iter().find(|r| r["log"].ends_with(name)).unwrap();
    assert_eq!(row("truncated.xml")["status"], "error");
    assert!(row("truncated.xml")["error"].contains("not well-formed XML"));
    assert_eq!(row("DEU_Gar-1_1_T-1.xml")["status"], "ok");
    let us = row("USA_US101-5_1_T-1.xml");
    assert_eq!(
        (us["status"].as_str(), us["format"].as_str()),
        ("ok", "commonroad")
    );
    assert_eq!(us["n_actors"], "25");
    // NGSIM's nominal boxes touch in traffic that had no crash: a contact, not a collision.
    assert_eq!(us["n_collisions"], "0");
    assert!(us["n_contacts"].parse::<u32>().unwrap() >= 1, "{us:?}");
    assert_eq!(row("OSC_CutIn-1_2_T-1.xml")["n_collisions"], "0");
    let events = csv_rows(&std::fs::read_to_string(out.join("events.csv")).unwrap());
    let contact = events
        .iter()
        .find(|e| e["kind"] == "contact" && e["log"].ends_with("US101-5_1_T-1.xml"))
        .expect("the touch is listed as a contact");
    assert_eq!(
        (contact["ego_id"].as_str(), contact["other_id"].as_str()),
        ("438", "439")
    );
}

#[test]
fn scan_with_a_named_ego_scans_only_its_pairs() {
    let w = Workdir::new();
    let out = w.path("scan");
    let o = w.run(&[
        "-q",
        "scan",
        s(&data("USA_US101-5_1_T-1.xml")),
        "--ego",
        "527",
        "--out",
        s(&out),
    ]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", stderr(&o));
    let events = csv_rows(&std::fs::read_to_string(out.join("events.csv")).unwrap());
    assert!(events.iter().all(|e| e["ego_id"] == "527"), "{events:?}");
    let logs = csv_rows(&std::fs::read_to_string(out.join("logs.csv")).unwrap());
    assert_eq!(logs[0]["n_collisions"], "0");
    // An id that is not an obstacle of the scenario is an error naming it.
    let o = w.run(&[
        "-q",
        "scan",
        s(&data("USA_US101-5_1_T-1.xml")),
        "--ego",
        "9999",
        "--out",
        s(&out),
    ]);
    assert_eq!(o.status.code(), Some(4));
    let logs = std::fs::read_to_string(out.join("logs.csv")).unwrap();
    assert!(logs.contains("--ego 9999"), "{logs}");
}

#[test]
fn convert_writes_the_obstacles_as_canonical_rows() {
    let w = Workdir::new();
    let csv = w.path("cut.csv");
    let o = w.run(&[
        "-q",
        "convert",
        s(&data("OSC_CutIn-1_2_T-1.xml")),
        "--ego",
        "3",
        "-o",
        s(&csv),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let rows = csv_rows(&std::fs::read_to_string(&csv).unwrap());
    let text = std::fs::read_to_string(data("OSC_CutIn-1_2_T-1.xml")).unwrap();
    // Each obstacle's initial state and trajectory states (the planning problem's initial
    // state is not a sample).
    let n_states = text.matches("<state>").count() + text.matches("<dynamicObstacle ").count();
    assert_eq!(rows.len(), n_states);
    let first = rows
        .iter()
        .find(|r| r["actor_id"] == "3" && r["t"] == "0.0")
        .unwrap();
    assert_eq!(
        (first["role"].as_str(), first["class"].as_str()),
        ("ego", "car")
    );
    // The cut-in's ego starts at 20 m/s along x (its first state in the file).
    assert_eq!(first["vx"].parse::<f64>().unwrap(), 20.0);
    assert_eq!(first["x"], "51.3999");
    assert!(rows
        .iter()
        .filter(|r| r["actor_id"] == "4")
        .all(|r| r["role"] == "other"));
}
