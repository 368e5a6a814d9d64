//! The SUMO validation corpus (`validation/sumo/`, written by `scripts/sumo/build_corpus.py`
//! with its own oriented-box check) through the real binary: `scan` reads every log in both
//! formats, finds every truth collision at the truth's contact time (± 0.1 s) for the truth's
//! pair and no collision elsewhere, and the CSV and MCAP copies of a log give the same events.
//! The spent hold-out sets (`validation/sumo-holdouts/`: `extra`, `fresh` … `fresh6` and the
//! ordinary-traffic ones) keep only their truth and checksums in git, which is checked on every
//! run; once rebuilt (`scripts/sumo/rebuild.sh NAME`), the ignored tests here check their logs
//! the same way.
//! `eval --experiment transfer` runs on the validation part and writes its reports.

use crate::common;

use common::{csv_rows as rows, stderr, Workdir};
use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

type Row = HashMap<String, String>;

/// The corpus of the tests but the extra one's.
const MAIN: &str = "validation/sumo";
/// The long ordinary-traffic corpus (truth and checksums committed, logs rebuilt with SUMO).
const ORDINARY: &str = "validation/sumo-ordinary";
/// The spent collision hold-out sets in `validation/sumo-holdouts/`, with the split of their logs.
const COLLISION_HOLD_OUTS: [(&str, &str); 7] = [
    ("extra", "validation"),
    ("fresh", "reported"),
    ("fresh2", "reported"),
    ("fresh3", "reported"),
    ("fresh4", "reported"),
    ("fresh5", "reported"),
    ("fresh6", "reported"),
];

fn corpus_at(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(name)
}

fn corpus() -> PathBuf {
    corpus_at(MAIN)
}

fn truth_of(name: &str) -> Vec<Row> {
    rows(&std::fs::read_to_string(corpus_at(name).join("truth.csv")).unwrap())
}

fn truth() -> Vec<Row> {
    truth_of(MAIN)
}

/// Scans a whole corpus once with the TTC rule (collision detection does not depend on the
/// scorer); returns (logs.csv rows, events.csv rows).
fn scan_corpus_at(w: &Workdir, name: &str) -> (Vec<Row>, Vec<Row>) {
    let o = w.run(&[
        "-q",
        "scan",
        corpus_at(name).to_str().unwrap(),
        "--ttc",
        "2.5",
        "--out",
        "out",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let logs = rows(&std::fs::read_to_string(w.path("out/logs.csv")).unwrap());
    let events = rows(&std::fs::read_to_string(w.path("out/events.csv")).unwrap());
    (logs, events)
}

fn scan_corpus(w: &Workdir) -> (Vec<Row>, Vec<Row>) {
    scan_corpus_at(w, MAIN)
}

fn of_log<'a>(events: &'a [Row], rel: &str) -> Vec<&'a Row> {
    events.iter().filter(|e| e["log"].ends_with(rel)).collect()
}

fn num(r: &Row, k: &str) -> f64 {
    r[k].parse().unwrap_or_else(|_| panic!("{k} = {:?}", r[k]))
}

/// Every file of corpus `name` reads, and every truth collision is found for its pair at its
/// contact time (± 0.1 s), none elsewhere; returns the collisions checked.
fn collisions_match_truth(name: &str) -> usize {
    let truth = truth_of(name);
    let w = Workdir::new();
    let (logs, events) = scan_corpus_at(&w, name);
    let files: BTreeSet<&String> = truth.iter().flat_map(|t| [&t["log"], &t["mcap"]]).collect();
    let logs_ok = logs.iter().filter(|l| l["status"] == "ok").count();
    assert_eq!(
        logs_ok,
        files.len(),
        "every CSV and MCAP file reads: {logs:?}"
    );
    let mut checked = 0;
    for t in &truth {
        let rels: BTreeSet<&String> = [&t["log"], &t["mcap"]].into_iter().collect();
        for rel in rels {
            let coll: Vec<_> = of_log(&events, rel)
                .into_iter()
                .filter(|e| e["kind"] == "collision")
                .collect();
            if t["kind"] != "collision" {
                assert!(
                    coll.is_empty(),
                    "{rel}: no contact in truth, scan found {coll:?}"
                );
                continue;
            }
            let (a, b) = t["collision_ids"].split_once('-').unwrap();
            let want = num(t, "collision_t");
            let hit = coll.iter().find(|e| {
                let pair = (e["ego_id"].as_str(), e["other_id"].as_str());
                pair == (a, b) || pair == (b, a)
            });
            let hit = hit.unwrap_or_else(|| panic!("{rel}: no collision of {a}-{b}: {coll:?}"));
            let got = num(hit, "collision_t");
            assert!((got - want).abs() <= 0.1, "{rel}: scan {got}, truth {want}");
            checked += 1;
        }
    }
    checked
}

#[test]
fn scan_reads_the_corpus_and_finds_collisions_at_the_truth_contact_time() {
    assert!(truth().len() >= 60, "the corpus has {} logs", truth().len());
    let checked = collisions_match_truth(MAIN);
    assert!(checked >= 100, "{checked} collisions checked");
}

/// The spent collision hold-out sets (`validation/sumo-holdouts/NAME`, seeds in
/// `scripts/sumo/rebuild.sh`): each one's truth and checksums are committed, every log of the
/// truth is listed in its `SHA256SUMS`, and each set is in one split.
#[test]
fn the_collision_hold_outs_truth_and_checksums_are_committed() {
    for (name, split) in COLLISION_HOLD_OUTS {
        let dir = format!("validation/sumo-holdouts/{name}");
        let truth = truth_of(&dir);
        assert!(truth.len() >= 100, "{dir} has {} logs", truth.len());
        assert!(
            truth.iter().all(|t| t["split"] == *split),
            "{dir}: every log in {split}"
        );
        let collisions = truth.iter().filter(|t| t["kind"] == "collision").count();
        assert!(collisions >= 50, "{dir}: {collisions} collisions");
        let sums = std::fs::read_to_string(corpus_at(&dir).join("SHA256SUMS")).unwrap();
        let listed: BTreeSet<&str> = sums
            .lines()
            .filter_map(|l| l.split_whitespace().nth(1))
            .collect();
        assert_eq!(listed.len(), truth.len(), "{dir}");
        for t in &truth {
            assert!(
                listed.contains(t["mcap"].as_str()),
                "{dir}: {} has no checksum",
                t["mcap"]
            );
        }
    }
}

/// The rebuilt collision hold-outs (`scripts/sumo/rebuild.sh`, about 5 min a set with SUMO
/// installed) read and match their truth as the main corpus does: every collision for the
/// truth's pair within 0.1 s of its contact time, none elsewhere. Sets not rebuilt are named
/// in the failure.
#[test]
#[ignore = "needs the hold-out logs rebuilt with SUMO: scripts/sumo/rebuild.sh"]
fn the_rebuilt_collision_hold_outs_read_and_match_their_truth() {
    let missing: Vec<&str> = COLLISION_HOLD_OUTS
        .iter()
        .map(|(name, _)| *name)
        .filter(|name| {
            let dir = corpus_at(&format!("validation/sumo-holdouts/{name}"));
            !(dir.join("reported").is_dir() || dir.join("validation").is_dir())
        })
        .collect();
    assert!(missing.is_empty(), "not rebuilt: {missing:?}");
    for (name, _) in COLLISION_HOLD_OUTS {
        let checked = collisions_match_truth(&format!("validation/sumo-holdouts/{name}"));
        assert!(checked >= 50, "{name}: {checked} collisions checked");
    }
}

#[test]
fn csv_and_mcap_copies_give_the_same_events() {
    let truth = truth();
    let w = Workdir::new();
    let (_, events) = scan_corpus(&w);
    for t in &truth {
        let a = of_log(&events, &t["log"]);
        let b = of_log(&events, &t["mcap"]);
        assert_eq!(a.len(), b.len(), "{}: {a:?} vs {b:?}", t["log"]);
        for (x, y) in a.iter().zip(&b) {
            for k in ["kind", "ego_id", "other_id"] {
                assert_eq!(x[k], y[k], "{}: {k}", t["log"]);
            }
            for k in ["start_t", "end_t", "collision_t", "lead_time_s"] {
                match (x[k].parse::<f64>(), y[k].parse::<f64>()) {
                    (Ok(p), Ok(q)) => assert!((p - q).abs() < 0.01, "{}: {k} {p} vs {q}", t["log"]),
                    _ => assert_eq!(x[k], y[k], "{}: {k}", t["log"]),
                }
            }
        }
    }
}

#[test]
fn eval_transfer_writes_its_reports_on_the_validation_part() {
    let w = Workdir::new();
    let o = w.run(&[
        "-q",
        "eval",
        "--experiment",
        "transfer",
        "--corpus",
        corpus().to_str().unwrap(),
        "--part",
        "validation",
        "--out",
        "ev",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = std::fs::read_to_string(w.path("ev/transfer.md")).unwrap();
    let n_val = truth()
        .iter()
        .filter(|t| t["split"] == "validation")
        .count();
    assert!(
        md.contains(&format!("{n_val} logs of the `validation` part")),
        "{md}"
    );
    for fam in [
        "cut_in",
        "cut_in_brake",
        "pushed_cut_in",
        "ego_rear_end",
        "all",
    ] {
        assert!(md.contains(&format!("| {fam} |")), "{fam} missing: {md}");
    }
    let fams = rows(&std::fs::read_to_string(w.path("ev/transfer.csv")).unwrap());
    let ttc_all = fams
        .iter()
        .find(|r| r["scorer"].starts_with("ttc") && r["family"] == "all")
        .expect("TTC rule, all families");
    let n_coll = truth()
        .iter()
        .filter(|t| t["split"] == "validation" && t["kind"] == "collision")
        .count();
    assert_eq!(ttc_all["collisions"], n_coll.to_string());
    assert_eq!(
        ttc_all["detected"],
        n_coll.to_string(),
        "every collision found"
    );
    // The bundled union beside its parts alone: the model at the union's threshold, and the
    // union's own TTC rule; each part alerts no more collisions ≥ 1 s ahead than the union.
    let all = |name: &str| {
        fams.iter()
            .find(|r| r["scorer"] == name && r["family"] == "all")
            .unwrap_or_else(|| panic!("{name}: {fams:?}"))
            .clone()
    };
    let union = all("mlcp:default@0.55|ttc<2.0s,lat1.5s,accel");
    let (model, ttc_part) = (all("mlcp:default"), all("ttc<2.0s,lat1.5s,accel"));
    assert_eq!(model["threshold"], "0.55");
    let n =
        |r: &std::collections::HashMap<String, String>| r["alerted_1s"].parse::<usize>().unwrap();
    assert!(
        n(&model) <= n(&union) && n(&ttc_part) <= n(&union),
        "{fams:?}"
    );
    let curve = rows(&std::fs::read_to_string(w.path("ev/transfer_curve.csv")).unwrap());
    assert!(
        curve.iter().any(|r| r["scorer"] == "mlcp") && curve.iter().any(|r| r["scorer"] == "ttc")
    );
    assert!(
        std::fs::metadata(w.path("ev/transfer_curve.png"))
            .unwrap()
            .len()
            > 1000
    );
    assert!(w.path("ev/transfer_curve.svg").exists());
}

#[test]
fn eval_transfer_names_a_missing_corpus() {
    let w = Workdir::new();
    let o = w.run(&["eval", "--experiment", "transfer", "--corpus", "nowhere"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("nowhere/truth.csv"), "{}", stderr(&o));
}

/// Checks a committed ordinary-traffic corpus's truth and checksums: `per_split` logs in each
/// named split (three hours each), every one collision-free ordinary traffic of about 60 s with
/// a checksum.
fn ordinary_truth_is_committed(name: &str, per_split: &[(&str, usize)]) {
    let truth = truth_of(name);
    let total: usize = per_split.iter().map(|p| p.1).sum();
    assert_eq!(truth.len(), total, "{name}");
    let sums = std::fs::read_to_string(corpus_at(name).join("SHA256SUMS")).unwrap();
    let listed: BTreeSet<&str> = sums
        .lines()
        .filter_map(|l| l.split_whitespace().nth(1))
        .collect();
    for &(split, n) in per_split {
        let part: Vec<&Row> = truth.iter().filter(|t| t["split"] == split).collect();
        assert_eq!(part.len(), n, "{name} {split}");
        let hours: f64 = part.iter().map(|t| num(t, "duration_s")).sum::<f64>() / 3600.0;
        assert!(
            n == 0 || (2.9..3.1).contains(&hours),
            "{name} {split}: {hours} h"
        );
    }
    for t in &truth {
        assert_eq!(
            (t["family"].as_str(), t["kind"].as_str()),
            ("ordinary", "ordinary")
        );
        assert!(t["collision_t"].is_empty(), "{}", t["log"]);
        assert!(
            listed.contains(t["mcap"].as_str()),
            "{} has no checksum",
            t["mcap"]
        );
    }
}

/// The long ordinary-traffic corpus (`validation/sumo-ordinary/`, built by
/// `build_corpus.py --seed 31 --ordinary-only 360 --mcap-only`): its truth and checksums are
/// committed, its 40 MB of logs are not. Truth: 360 collision-free ordinary logs of about
/// 60 s, alternately validation and reported, three hours each; every log is checksummed.
#[test]
fn the_ordinary_corpus_truth_and_checksums_are_committed() {
    ordinary_truth_is_committed(ORDINARY, &[("validation", 180), ("reported", 180)]);
}

/// The spent ordinary-traffic hold-out sets (`validation/sumo-holdouts/ordinary-fresh` …
/// `ordinary-fresh6`, seeds in `scripts/sumo/rebuild.sh`): 180 logs each, three hours, all in
/// the reported split; truth and checksums committed, logs rebuilt on demand.
#[test]
fn the_ordinary_hold_outs_truth_and_checksums_are_committed() {
    for name in [
        "ordinary-fresh",
        "ordinary-fresh2",
        "ordinary-fresh3",
        "ordinary-fresh4",
        "ordinary-fresh5",
        "ordinary-fresh6",
    ] {
        ordinary_truth_is_committed(
            &format!("validation/sumo-holdouts/{name}"),
            &[("reported", 180), ("validation", 0)],
        );
    }
}

/// The rebuilt logs of the ordinary corpus are the committed ones (SHA-256) and hold no
/// collision (one log's end is read as a contact; see the body). Needs the logs (`scripts/sumo/rebuild.sh sumo-ordinary`, about
/// 12 minutes with SUMO installed): run with `cargo nextest run --run-ignored only sumo_corpus`.
#[test]
#[ignore = "needs validation/sumo-ordinary's logs, rebuilt with SUMO (not committed, 40 MB)"]
fn the_rebuilt_ordinary_corpus_matches_its_checksums_and_has_no_collision() {
    use sha2::{Digest, Sha256};
    let dir = corpus_at(ORDINARY);
    let sums = std::fs::read_to_string(dir.join("SHA256SUMS")).unwrap();
    for line in sums.lines() {
        let (want, rel) = line.split_once("  ").expect("sha256sum format");
        let bytes = std::fs::read(dir.join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
        let got: String = Sha256::digest(&bytes)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(got, want, "{rel}");
    }
    let w = Workdir::new();
    let (logs, events) = scan_corpus_at(&w, ORDINARY);
    assert_eq!(logs.iter().filter(|l| l["status"] == "ok").count(), 360);
    // No collision but the scan's reading of a log that ends with two boxes a few decimetres
    // apart and closing (its rule for recorded logs that stop at a crash): reported/ordinary_180
    // ends with a follower 0.26 m behind the ego at 1.8 m/s closing speed (the truth's smallest
    // gap: 0.22 m, no contact within the 60 s).
    let collisions: Vec<&Row> = events.iter().filter(|e| e["kind"] == "collision").collect();
    assert!(collisions.len() <= 1, "{collisions:?}");
    for e in collisions {
        assert!(
            e["log"].ends_with("reported/mcap/ordinary_180.mcap"),
            "{e:?}"
        );
        // At the log's last sample, with the boxes apart.
        assert!(
            (num(e, "collision_t") - 59.9).abs() < 1e-6 && num(e, "min_gap_m") > 0.2,
            "{e:?}"
        );
    }
}

/// The corpus's truth comes from its own box geometry (`scripts/sumo/boxes.py`), written apart
/// from mlcp-audit's on purpose. The two must still agree on what they both measure: on 300
/// random pairs of boxes (seeded), the script's overlap test and smallest gap equal
/// [`mlcp_frame::geom::Obb::overlaps`] and [`mlcp_frame::geom::Obb::distance`] (the distance
/// `scan` writes as `min_gap_m`). Needs `python3` (CI installs it); the script's self-test
/// runs first.
#[test]
fn the_corpus_box_geometry_agrees_with_ours() {
    use mlcp_frame::geom::Obb;
    use rand::{Rng, SeedableRng};
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/sumo");
    let o = std::process::Command::new("python3")
        .arg(root.join("boxes.py"))
        .output()
        .expect("python3 runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut rng = rand::rngs::StdRng::seed_from_u64(13);
    let mut boxes = || {
        Obb::new(
            rng.gen_range(-6.0..6.0),
            rng.gen_range(-6.0..6.0),
            rng.gen_range(-3.2..3.2),
            rng.gen_range(3.5..18.0),
            rng.gen_range(1.5..2.6),
        )
    };
    let pairs: Vec<(Obb, Obb)> = (0..300).map(|_| (boxes(), boxes())).collect();
    let mut input = String::new();
    for (a, b) in &pairs {
        for o in [a, b] {
            input.push_str(&format!(
                "{:?} {:?} {:?} {:?} {:?} ",
                o.cx, o.cy, o.yaw, o.length, o.width
            ));
        }
        input.push('\n');
    }
    let script = "import sys\nsys.path.insert(0, sys.argv[1])\nimport boxes\n\
        for line in sys.stdin:\n    v = [float(x) for x in line.split()]\n    \
        a, b = boxes.corners(*v[:5]), boxes.corners(*v[5:])\n    \
        print(int(boxes.overlap(a, b)), repr(boxes.gap(a, b)))\n";
    let mut child = std::process::Command::new("python3")
        .args(["-c", script, root.to_str().unwrap()])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("python3 runs");
    use std::io::Write;
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), pairs.len());
    let mut overlapping = 0;
    for ((a, b), line) in pairs.iter().zip(lines) {
        let (ov, gap) = line.split_once(' ').unwrap();
        let gap: f64 = gap.parse().unwrap();
        let what = format!(
            "{a:?} {b:?}: script {line}, ours {} {}",
            a.overlaps(b),
            a.distance(b)
        );
        assert_eq!(ov == "1", a.overlaps(b), "{what}");
        assert!((gap - a.distance(b)).abs() < 1e-9, "{what}");
        overlapping += usize::from(a.overlaps(b));
    }
    // Both kinds of pair are tested.
    assert!(
        overlapping > 30 && overlapping < 270,
        "{overlapping} of 300 overlap"
    );
}
