//! The recorded-traffic corpus (`validation/recorded/`: NGSIM scenes as CommonRoad files from
//! public repositories) and `eval --experiment real-traffic` on it, run through the binary.

use crate::common::{self, csv_rows, stderr, stdout, Workdir};
use sha2::{Digest, Sha256};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/recorded")
}

fn manifest() -> Vec<HashMap<String, String>> {
    csv_rows(&std::fs::read_to_string(corpus().join("manifest.csv")).unwrap())
}

#[test]
fn the_recorded_corpus_matches_its_checksums_manifest_and_split() {
    let dir = corpus();
    let sums = std::fs::read_to_string(dir.join("SHA256SUMS")).unwrap();
    let mut listed = HashSet::new();
    for line in sums.lines().filter(|l| !l.trim().is_empty()) {
        let (hash, name) = line.split_once("  ").expect("sha256sum format");
        let bytes = std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let got = format!("{:x}", Sha256::digest(&bytes));
        assert_eq!(got, hash, "{name} differs from SHA256SUMS");
        listed.insert(name.to_string());
    }
    let rows = manifest();
    assert!(rows.len() >= 20, "{} scenes", rows.len());
    let mut part_of_group: HashMap<String, String> = HashMap::new();
    for r in &rows {
        let part = &r["part"];
        assert!(part == "validation" || part == "reported", "{r:?}");
        assert!(r["dataset"].starts_with("ngsim-"), "only NGSIM here: {r:?}");
        let rel = format!("{part}/{}", r["file"]);
        assert!(listed.contains(&rel), "{rel} has no checksum");
        // A recording window's group never straddles the two parts.
        let prev = part_of_group.insert(r["group"].clone(), part.clone());
        assert!(
            prev.is_none_or(|p| &p == part),
            "group {} in both parts",
            r["group"]
        );
    }
    // Every scene file is in the manifest.
    for part in ["validation", "reported"] {
        for e in std::fs::read_dir(dir.join(part)).unwrap() {
            let name = e.unwrap().file_name().into_string().unwrap();
            assert!(
                rows.iter().any(|r| r["part"] == part && r["file"] == name),
                "{part}/{name} is not in manifest.csv"
            );
        }
    }
}

/// Two validation scenes of each NGSIM location and a truncated scene, as a corpus of their own.
fn small_corpus(w: &Workdir) -> PathBuf {
    let dir = w.path("recorded");
    std::fs::create_dir_all(dir.join("validation")).unwrap();
    let rows = manifest();
    let mut text = String::from("file,part,dataset,road_type,group\n");
    let mut taken: HashMap<String, usize> = HashMap::new();
    for r in rows.iter().filter(|r| r["part"] == "validation") {
        let n = taken.entry(r["dataset"].clone()).or_insert(0);
        if *n >= 2 {
            continue;
        }
        *n += 1;
        std::fs::copy(
            corpus().join("validation").join(&r["file"]),
            dir.join("validation").join(&r["file"]),
        )
        .unwrap();
        text.push_str(&format!(
            "{},validation,{},{},{}\n",
            r["file"], r["dataset"], r["road_type"], r["group"]
        ));
    }
    let first = &rows.iter().find(|r| r["part"] == "validation").unwrap()["file"];
    let bytes = std::fs::read(corpus().join("validation").join(first)).unwrap();
    std::fs::write(dir.join("validation/cut.xml"), &bytes[..bytes.len() / 2]).unwrap();
    text.push_str("cut.xml,validation,ngsim-us101,freeway,cut\n");
    std::fs::write(dir.join("manifest.csv"), text).unwrap();
    dir
}

#[test]
fn eval_real_traffic_judges_every_alert_and_lists_the_bad_scene() {
    let w = Workdir::new();
    let dir = small_corpus(&w);
    let out = w.path("eval");
    let o = w.run(&[
        "-q",
        "eval",
        "--experiment",
        "real-traffic",
        "--recorded",
        s(&dir),
        "--part",
        "validation",
        "--no-sweep",
        "--out",
        s(&out),
    ]);
    // The truncated scene is an input error (exit 4); the others are scored.
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    let md = std::fs::read_to_string(out.join("real_traffic.md")).unwrap();
    assert!(
        md.contains("cut.xml") && md.contains("not well-formed XML"),
        "{md}"
    );
    assert_eq!(md, stdout(&o));
    let rates = csv_rows(&std::fs::read_to_string(out.join("real_traffic.csv")).unwrap());
    let all = rates.iter().find(|r| r["group"] == "all").unwrap();
    let vh: f64 = all["vehicle_hours"].parse().unwrap();
    assert!(vh > 0.01, "{all:?}");
    for d in [
        "ngsim-us101",
        "ngsim-lankershim",
        "road: arterial",
        "road: freeway",
    ] {
        assert!(rates.iter().any(|r| r["group"] == d), "{d}: {rates:?}");
    }
    let alerts = csv_rows(&std::fs::read_to_string(out.join("real_traffic_alerts.csv")).unwrap());
    let n: usize = all["alerts"].parse().unwrap();
    assert_eq!(alerts.len(), n);
    let mut n_false = 0;
    for a in &alerts {
        let (gap, ttc): (f64, f64) = (
            a["min_gap_m"].parse().unwrap(),
            a["min_ttc_s"].parse().unwrap(),
        );
        let serious = ttc < 1.5 || gap < 0.5;
        assert_eq!(
            a["verdict"],
            if serious { "serious" } else { "false" },
            "{a:?}"
        );
        assert!(
            ["model", "ttc", "both"].contains(&a["source"].as_str()),
            "{a:?}"
        );
        n_false += usize::from(!serious);
    }
    assert_eq!(all["false_alerts"], n_false.to_string());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("real_traffic.json")).unwrap())
            .unwrap();
    let scenes = json["scenes"].as_array().unwrap();
    let copied = std::fs::read_dir(dir.join("validation")).unwrap().count();
    assert_eq!(scenes.len(), copied, "every listed scene has a result");
}

#[test]
fn eval_real_traffic_names_a_missing_manifest() {
    let w = Workdir::new();
    let o = w.run(&[
        "-q",
        "eval",
        "--experiment",
        "real-traffic",
        "--recorded",
        s(&w.path("nowhere")),
        "--no-sweep",
        "--out",
        s(&w.path("eval")),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("manifest.csv"), "{}", stderr(&o));
}

/// The recorded corpus holds no known crash: a scan of every scene (each vehicle as the ego)
/// reports no collision where the recorded boxes never touch, and the boxes that overlap from
/// their first samples are track artefacts. (Two recorded overlaps are still collisions on the
/// validation part, docs/validation.md says which and why: each must show recorded boxes that
/// really overlap.)
#[test]
fn scanning_the_recorded_corpus_reports_no_crash_and_labels_the_overlaps() {
    let w = Workdir::new();
    let out = w.path("scan");
    let o = w.run(&["-q", "scan", s(&corpus()), "--out", s(&out)]);
    assert!(
        o.status.code() == Some(0) || o.status.code() == Some(3),
        "{}",
        stderr(&o)
    );
    let logs: Vec<_> = csv_rows(&std::fs::read_to_string(out.join("logs.csv")).unwrap())
        .into_iter()
        .filter(|r| r["log"].ends_with(".xml"))
        .collect();
    assert_eq!(logs.len(), manifest().len(), "every scene is a log");
    assert!(logs.iter().all(|r| r["status"] == "ok"), "{logs:?}");
    // The evidence column is JSON with commas: the lines are read as they are.
    let text = std::fs::read_to_string(out.join("events.csv")).unwrap();
    let collisions: Vec<&str> = text
        .lines()
        .filter(|l| common::kind_is(l, "collision"))
        .collect();
    assert!(collisions.len() <= 2, "{collisions:#?}");
    for c in &collisions {
        let raw: f64 = c
            .split("\"\"raw_depth_m\"\":")
            .nth(1)
            .and_then(|r| r.split([',', '}']).next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no recorded depth: {c}"));
        assert!(raw > 0.0, "a collision the recorded boxes never show: {c}");
    }
    let artefacts = text.lines().filter(|l| l.contains(",artefact,")).count();
    assert!(
        artefacts >= 3,
        "the corpus has boxes that overlap from their first sample"
    );
}
