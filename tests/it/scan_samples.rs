//! `mlcp-audit scan sample_logs/` (MCAP, highD, CSV): every collision in `truth.csv` is found at
//! its contact time with the right party at fault, and nothing collides in the other logs.

use crate::common;

use common::{csv_rows as rows, stderr, Workdir};
use std::collections::HashMap;
use std::path::Path;
use std::sync::OnceLock;

/// `events.csv` of `scan sample_logs/ --ttc 2.5` (the rule needs no model, so retraining cannot
/// move it), run once for the tests that read it.
fn ttc_events_csv() -> &'static str {
    static EVENTS: OnceLock<String> = OnceLock::new();
    EVENTS.get_or_init(|| ttc_events_with(&[]))
}

/// `events.csv` of `scan sample_logs/ --ttc 2.5` with `extra` flags.
fn ttc_events_with(extra: &[&str]) -> String {
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs");
    let w = Workdir::new();
    let mut args = vec![
        "-q",
        "scan",
        samples.to_str().unwrap(),
        "--ttc",
        "2.5",
        "--out",
        "out",
    ];
    args.extend_from_slice(extra);
    let o = w.run(&args);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    std::fs::read_to_string(w.path("out/events.csv")).unwrap()
}

#[test]
fn sample_log_collisions_and_fault_match_the_truth() {
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs");
    let events = rows(ttc_events_csv());
    let truth = rows(&std::fs::read_to_string(samples.join("truth.csv")).unwrap());
    assert!(truth.len() >= 12);
    for t in &truth {
        let log = &t["log"];
        let found: Vec<&HashMap<String, String>> = events
            .iter()
            .filter(|e| e["kind"] == "collision" && e["log"].ends_with(log.as_str()))
            .collect();
        match t["collision_t"].parse::<f64>() {
            Ok(tc) => {
                assert_eq!(found.len(), 1, "{log}: {found:?}");
                let c = found[0];
                let got: f64 = c["collision_t"].parse().unwrap();
                assert!((got - tc).abs() < 0.06, "{log}: contact {got} vs {tc}");
                assert_eq!(c["at_fault"], t["at_fault"], "{log}");
                assert_eq!(c["at_fault_id"], t["at_fault_id"], "{log}");
            }
            Err(_) => assert!(found.is_empty(), "{log}: {found:?}"),
        }
    }
}

/// The README's first command: the bundled default model on the bundled sample logs alerts every
/// collision at least 1 s ahead (the ego's view) and raises no alert in the safe-traffic logs.
/// Near-miss logs (gaps of 0.05–1.5 m) may alert — a warning before a 0.3 m miss is what the
/// retrained model is for, and the TTC rule alerts half of them — so they are not asserted
/// either way here (what each model does there is in the README).
#[test]
fn bundled_model_alerts_sample_collisions_ahead_and_is_quiet_on_safe_logs() {
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs");
    let w = Workdir::new();
    let o = w.run(&["-q", "scan", samples.to_str().unwrap(), "--out", "out"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let events = rows(&std::fs::read_to_string(w.path("out/events.csv")).unwrap());
    let truth = rows(&std::fs::read_to_string(samples.join("truth.csv")).unwrap());
    for t in &truth {
        let log = &t["log"];
        let of_log = |kind: &str| -> Vec<&HashMap<String, String>> {
            events
                .iter()
                .filter(|e| e["kind"] == kind && e["log"].ends_with(log.as_str()))
                .collect()
        };
        if t["kind"] == "near_miss" {
            continue;
        }
        if t["collision_t"].is_empty() {
            assert!(
                of_log("alert").is_empty(),
                "{log}: false alert {:?}",
                of_log("alert")
            );
        } else {
            let c = of_log("collision");
            assert_eq!(c.len(), 1, "{log}");
            let lead: f64 = c[0]["lead_time_s"].parse().unwrap_or(f64::NAN);
            assert!(lead >= 1.0, "{log}: collision alerted {lead} s ahead");
        }
    }
}

/// `events.csv` of `scan DIR --out OUT EXTRA…` in `w` (which must find something: exit 3).
fn scan_events(w: &Workdir, dir: &Path, out: &str, extra: &[&str]) -> String {
    let mut args = vec!["-q", "scan", dir.to_str().unwrap(), "--out", out];
    args.extend_from_slice(extra);
    let o = w.run(&args);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    std::fs::read_to_string(w.path(&format!("{out}/events.csv"))).unwrap()
}

/// A scan configuration in `w` with `policy` as its `[policy]` section; its path.
fn policy_config(w: &Workdir, name: &str, policy: &str) -> String {
    w.write(&format!("{name}.toml"), format!("[policy]\n{policy}\n"))
        .display()
        .to_string()
}

/// The alert rows of an `events.csv`.
fn alerts_of(events: &str) -> Vec<HashMap<String, String>> {
    rows(events)
        .into_iter()
        .filter(|e| e["kind"] == "alert")
        .collect()
}

/// `scan --threshold P` alerts as a model storing P would: strictly above P (the card's rule),
/// not at P. An override equal to the stored threshold changes nothing, and an override equal
/// to an alert's peak vote share removes that alert.
#[test]
fn a_threshold_override_alerts_like_the_stored_threshold() {
    let highd = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs/highd");
    let w = Workdir::new();
    let peaks_of = |events: &str| -> Vec<f64> {
        alerts_of(events)
            .iter()
            .map(|e| e["peak_score"].parse().unwrap())
            .collect()
    };
    // The model alone: the union of the card's alert policy has a threshold of its own.
    let scan = |out: &str, extra: &[&str]| {
        let mut args = vec!["--model-only"];
        args.extend_from_slice(extra);
        scan_events(&w, &highd, out, &args)
    };
    let stored = scan("a", &[]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(w.path("a/summary.json")).unwrap()).unwrap();
    let threshold = summary["threshold"].as_f64().unwrap();
    assert_eq!(
        threshold,
        summary["model_card"]["threshold"]["value"]
            .as_f64()
            .unwrap(),
        "the summary states the stored threshold"
    );
    assert_eq!(
        scan("b", &["--threshold", &threshold.to_string()]),
        stored,
        "an override equal to the stored threshold"
    );
    let peaks = peaks_of(&stored);
    assert!(peaks.len() >= 2, "{stored}");
    let lowest = peaks.iter().copied().fold(f64::INFINITY, f64::min);
    let alerts = peaks_of(&scan("c", &["--threshold", &lowest.to_string()]));
    assert!(alerts.iter().all(|&p| p > lowest), "{alerts:?} at {lowest}");
    // The stronger alerts stay.
    let highest = peaks.iter().copied().fold(0.0, f64::max);
    assert!(
        highest > lowest && alerts.contains(&highest),
        "{alerts:?} {peaks:?}"
    );
}

/// `scan --or-ttc 2.5` alerts where the bundled model or the TTC rule does: every alert of
/// either scorer on its own overlaps an alert of the union for the same pair, and the union
/// adds none of its own. Bad horizons and `--ttc` with it are refused.
#[test]
fn or_ttc_alerts_the_union_of_the_model_and_the_ttc_rule() {
    let csv = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs/csv");
    let w = Workdir::new();
    let scan = |out: &str, extra: &[&str]| {
        alerts_of(&scan_events(&w, &csv, out, extra))
            .into_iter()
            .map(|e| {
                let t = |k: &str| e[k].parse::<f64>().unwrap();
                (
                    e["log"].clone(),
                    e["ego_id"].clone(),
                    e["other_id"].clone(),
                    t("start_t"),
                    t("end_t"),
                )
            })
            .collect::<Vec<_>>()
    };
    let or_ttc = policy_config(&w, "or-ttc", "or_ttc_s = 2.5");
    let union = scan("u", &["--scan-config", &or_ttc]);
    let model = scan("m", &["--model-only"]);
    let ttc = scan("t", &["--ttc", "2.5"]);
    assert!(!union.is_empty());
    let overlaps = |a: &(String, String, String, f64, f64),
                    b: &(String, String, String, f64, f64)| {
        a.0 == b.0 && a.1 == b.1 && a.2 == b.2 && a.3 <= b.4 + 1e-9 && b.3 <= a.4 + 1e-9
    };
    for a in model.iter().chain(&ttc) {
        assert!(
            union.iter().any(|u| overlaps(a, u)),
            "{a:?} not in {union:?}"
        );
    }
    for u in &union {
        assert!(
            model.iter().chain(&ttc).any(|a| overlaps(a, u)),
            "{u:?} from neither"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(w.path("u/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["model_card"]["kind"], "or_ttc");
    // `or_ttc_s = S` does not take the card's lateral cap.
    assert!(
        summary["scorer"].as_str().unwrap().ends_with("|ttc<2.5s"),
        "{summary}"
    );
    let bad = policy_config(&w, "bad", "or_ttc_s = -1");
    let bad = w.run(&["scan", csv.to_str().unwrap(), "--scan-config", &bad]);
    assert_eq!(bad.status.code(), Some(1), "{}", stderr(&bad));
    assert!(
        stderr(&bad).contains("bad.toml") && stderr(&bad).contains("policy.or_ttc_s"),
        "{}",
        stderr(&bad)
    );
    let both = w.run(&[
        "scan",
        csv.to_str().unwrap(),
        "--scan-config",
        &or_ttc,
        "--ttc",
        "2",
    ]);
    assert_eq!(both.status.code(), Some(1), "{}", stderr(&both));
    assert!(stderr(&both).contains("or_ttc_s"), "{}", stderr(&both));
}

/// Without flags, `scan` alerts with the bundled card's alert policy: the same events as the
/// union written out (`[policy] or_ttc_s = S` and `--threshold P` with the card's S and P),
/// which are not the model alone's. `--model-only` goes with neither `or_ttc_s` nor `--ttc`.
#[test]
fn the_default_scan_alerts_with_the_card_s_alert_policy() {
    let csv = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs/csv");
    let w = Workdir::new();
    let default = scan_events(&w, &csv, "d", &[]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(w.path("d/summary.json")).unwrap()).unwrap();
    let card = &summary["model_card"];
    assert_eq!(card["kind"], "or_ttc", "{summary}");
    let policy = &card["model"]["alert_policy"];
    let (ttc_s, p) = (
        policy["ttc_s"].as_f64().unwrap(),
        policy["threshold"].as_f64().unwrap(),
    );
    assert_eq!(
        (card["ttc_s"].as_f64(), card["threshold"].as_f64()),
        (Some(ttc_s), Some(p))
    );
    assert_eq!(summary["threshold"].as_f64(), Some(p));
    let stored = card["model"]["threshold"]["value"].as_f64().unwrap();
    assert_ne!(p, stored, "the policy's model threshold is its own");
    // The bundled policy caps the TTC rule's lateral extrapolation and extrapolates
    // accelerations; the summary says so.
    let lateral = policy["ttc_lateral_s"].as_f64().expect("a lateral cap");
    assert_eq!(card["ttc_lateral_s"].as_f64(), Some(lateral));
    assert_eq!(policy["ttc_accel"], true, "{policy}");
    assert_eq!(card["ttc_accel"], true, "{card}");
    assert!(
        summary["scorer"]
            .as_str()
            .unwrap()
            .ends_with(&format!(",lat{lateral}s,accel")),
        "{summary}"
    );
    // The card's policy written out: `[policy] or_ttc_s = S` and `--threshold P`, with the
    // lateral cap and the accelerations when asked for.
    let written_out = |out: &str, lateral: Option<f64>, accel: bool| {
        let mut keys = format!("or_ttc_s = {ttc_s:?}\nttc_accel = {accel}");
        if let Some(l) = lateral {
            keys.push_str(&format!("\nttc_lateral_s = {l:?}"));
        }
        let config = policy_config(&w, out, &keys);
        let p = p.to_string();
        scan_events(
            &w,
            &csv,
            out,
            &["--scan-config", &config, "--threshold", &p],
        )
    };
    assert_eq!(default, written_out("u", Some(lateral), true));
    // `ttc_accel = false` sets the card's accelerations aside: the union written out without.
    let config = policy_config(&w, "c", "ttc_accel = false");
    let constant = scan_events(&w, &csv, "c", &["--scan-config", &config]);
    assert_eq!(constant, written_out("cw", Some(lateral), false));
    // `ttc_lateral_s = inf` lifts the stored cap: the union written out without one.
    let config = policy_config(&w, "i", "ttc_lateral_s = inf");
    let uncapped = scan_events(&w, &csv, "i", &["--scan-config", &config]);
    assert_eq!(uncapped, written_out("v", None, true));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(w.path("i/summary.json")).unwrap()).unwrap();
    assert!(
        summary["model_card"]["ttc_lateral_s"].is_null(),
        "{summary}"
    );
    let model_only = scan_events(&w, &csv, "m", &["--model-only"]);
    assert_ne!(alerts_of(&default), alerts_of(&model_only));
    // Each alert says which rule raised it; the model alone's are all the model's.
    let sources = |events: &str| -> Vec<String> {
        alerts_of(events)
            .iter()
            .map(|e| e["source"].clone())
            .collect()
    };
    let union_sources = sources(&default);
    assert!(
        union_sources
            .iter()
            .all(|s| ["model", "ttc", "model+ttc"].contains(&s.as_str())),
        "{union_sources:?}"
    );
    assert!(
        union_sources.iter().any(|s| s.contains("ttc")),
        "{union_sources:?}"
    );
    assert!(
        sources(&model_only).iter().all(|s| s == "model"),
        "{model_only}"
    );
    // A threshold of 1 would silence the union's TTC alerts (they score 1): refused.
    let o = w.run(&["scan", csv.to_str().unwrap(), "--threshold", "1"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("silence it"), "{}", stderr(&o));
    let or_ttc = policy_config(&w, "or-ttc", "or_ttc_s = 2");
    let cases: [([&str; 2], i32); 2] = [(["--scan-config", &or_ttc], 1), (["--ttc", "2"], 2)];
    for (bad, code) in cases {
        let mut args = vec!["scan", csv.to_str().unwrap(), "--model-only"];
        args.extend_from_slice(&bad);
        let o = w.run(&args);
        assert_eq!(o.status.code(), Some(code), "{}", stderr(&o));
    }
}

/// The sample logs' events with the TTC rule (no model, so retraining cannot move them), every
/// column, pinned to `tests/data/sample_events_ttc.csv`: speed work on the scan (road-frame
/// searches, conditioning, contact tests) must not change a single figure. Regenerate the file
/// only for a deliberate change of the method, and say why in the commit. The grid-only scan
/// (`[policy] start_substeps = 1`, the grid alone) is pinned to `sample_events_ttc_grid.csv`,
/// the file as it was before alert starts were refined: the refinement moves only alert starts
/// (and the leads they give), so every other figure is the same in both.
#[test]
fn sample_log_events_with_the_ttc_rule_are_pinned() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let samples = root.join("sample_logs");
    let prefix = format!("{}/", samples.display());
    let grid = Workdir::new();
    let grid = policy_config(&grid, "grid", "start_substeps = 1");
    for (got, file) in [
        (ttc_events_csv().to_string(), "sample_events_ttc.csv"),
        (
            ttc_events_with(&["--scan-config", &grid]),
            "sample_events_ttc_grid.csv",
        ),
    ] {
        let got: Vec<String> = got.lines().map(|l| l.replacen(&prefix, "", 1)).collect();
        let want = std::fs::read_to_string(root.join("tests/data").join(file)).unwrap();
        let want: Vec<&str> = want.lines().collect();
        assert_eq!(got.len(), want.len(), "{file}: {got:#?}");
        for (g, w) in got.iter().zip(&want) {
            assert_eq!(g, w, "{file}");
        }
    }
}

/// `[policy] ttc_lateral_s = S` caps how long the TTC rule extrapolates lateral motion: on the
/// sample logs the capped rule still alerts every collision at least 1 s ahead, the summary
/// records the cap, and bad values (or `--model-only`, which has no TTC rule) are refused.
#[test]
fn a_lateral_cap_keeps_the_sample_collisions_and_is_checked() {
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs");
    let w = Workdir::new();
    let capped = policy_config(&w, "capped", "ttc_lateral_s = 1.5");
    let events = rows(&scan_events(
        &w,
        &samples,
        "l",
        &["--ttc", "2.5", "--scan-config", &capped],
    ));
    let collisions: Vec<_> = events.iter().filter(|e| e["kind"] == "collision").collect();
    assert_eq!(collisions.len(), 6, "{events:?}");
    for c in collisions {
        let lead: f64 = c["lead_time_s"].parse().unwrap_or(f64::NAN);
        assert!(lead >= 1.0, "{c:?}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(w.path("l/summary.json")).unwrap()).unwrap();
    assert_eq!(summary["model_card"]["ttc_lateral_s"].as_f64(), Some(1.5));
    assert_eq!(summary["scorer"], "ttc<2.5s,lat1.5s");
    let dir = samples.to_str().unwrap();
    let bad = policy_config(&w, "bad", "ttc_lateral_s = -1");
    let bad = w.run(&["scan", dir, "--scan-config", &bad]);
    assert_eq!(bad.status.code(), Some(1), "{}", stderr(&bad));
    assert!(
        stderr(&bad).contains("policy.ttc_lateral_s"),
        "{}",
        stderr(&bad)
    );
    let o = w.run(&["scan", dir, "--model-only", "--scan-config", &capped]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("--model-only"), "{}", stderr(&o));
}

/// Every absolute time in the outputs is the log's start (as `inspect --json` reads it from
/// the MCAP file) plus the event's relative seconds; formats without a start (CSV, highD) leave
/// it null. `logs.parquet` holds the same rows as `logs.csv`, with typed timestamps, and
/// `summary.json` names the schema version.
#[test]
fn outputs_carry_each_logs_wall_clock_time() {
    use polars::prelude::*;
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs");
    let w = Workdir::new();
    let o = w.run(&[
        "-q",
        "scan",
        samples.to_str().unwrap(),
        "--ttc",
        "2.5",
        "--out",
        "out",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let parquet = |name: &str| {
        ParquetReader::new(std::fs::File::open(w.path(&format!("out/{name}"))).unwrap())
            .finish()
            .unwrap()
    };
    let ns = |df: &DataFrame, c: &str| -> Vec<Option<i64>> {
        let col = df.column(c).unwrap();
        assert_eq!(
            col.dtype(),
            &DataType::Datetime(TimeUnit::Nanoseconds, Some(TimeZone::UTC)),
            "{c}"
        );
        col.cast(&DataType::Int64)
            .unwrap()
            .i64()
            .unwrap()
            .iter()
            .collect()
    };
    let strs = |df: &DataFrame, c: &str| -> Vec<String> {
        df.column(c)
            .unwrap()
            .str()
            .unwrap()
            .iter()
            .map(|s| s.unwrap_or_default().to_string())
            .collect()
    };
    // The start of each MCAP log, from `inspect --json`.
    let start_of = |log: &str| -> i64 {
        let o = w.run(&["inspect", "--json", log]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v.pointer("/0/meta/start_time_ns")
            .or_else(|| v.pointer("/meta/start_time_ns"))
            .and_then(|x| x.as_i64())
            .unwrap_or_else(|| panic!("no start_time_ns in {v}"))
    };
    let logs = parquet("logs.parquet");
    let logs_csv = rows(&std::fs::read_to_string(w.path("out/logs.csv")).unwrap());
    assert_eq!(logs.height(), logs_csv.len());
    let (names, formats, starts) = (
        strs(&logs, "log"),
        strs(&logs, "format"),
        ns(&logs, "start_time"),
    );
    let mut start = HashMap::new();
    let mut n_mcap = 0;
    for i in 0..logs.height() {
        if formats[i] == "mcap" {
            let want = start_of(&names[i]);
            assert_eq!(starts[i], Some(want), "{}", names[i]);
            start.insert(names[i].clone(), want);
            n_mcap += 1;
            // The CSV writes the same instant as RFC 3339 UTC.
            let text = &logs_csv[i]["start_time"];
            assert!(text.ends_with('Z') && text.len() == 30, "{text}");
        } else {
            assert_eq!(starts[i], None, "{}: {} has no start", names[i], formats[i]);
            assert_eq!(logs_csv[i]["start_time"], "");
        }
    }
    assert!(n_mcap >= 2, "{n_mcap} MCAP sample logs");
    let events = parquet("events.parquet");
    assert_eq!(events.column("ego_id").unwrap().dtype(), &DataType::Int64);
    let logs_of = strs(&events, "log");
    let rel =
        |c: &str| -> Vec<Option<f64>> { events.column(c).unwrap().f64().unwrap().iter().collect() };
    let mut checked = 0;
    for (abs, rel_c) in [
        ("start_time", "start_t"),
        ("end_time", "end_t"),
        ("collision_time", "collision_t"),
    ] {
        for ((log, a), r) in logs_of.iter().zip(ns(&events, abs)).zip(rel(rel_c)) {
            match (start.get(log), r) {
                (Some(s), Some(r)) => {
                    assert_eq!(a, Some(s + (r * 1e9).round() as i64), "{log} {abs}");
                    checked += 1;
                }
                _ => assert_eq!(a, None, "{log} {abs}"),
            }
        }
    }
    assert!(checked >= 6, "{checked} absolute times checked");
    let traces = parquet("traces.parquet");
    let trace_logs = strs(&traces, "log");
    let trace_t: Vec<Option<f64>> = traces.column("t").unwrap().f64().unwrap().iter().collect();
    let mut traced = 0;
    for ((log, a), t) in trace_logs.iter().zip(ns(&traces, "time")).zip(trace_t) {
        match start.get(log) {
            Some(s) => {
                assert_eq!(a, Some(s + (t.unwrap() * 1e9).round() as i64), "{log}");
                traced += 1;
            }
            None => assert_eq!(a, None, "{log}"),
        }
    }
    assert!(traced >= 10, "{traced} trace times checked");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(w.path("out/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["schema_version"], 3);
}

/// `summary.json`'s `timing` says where the time went: every phase is there, none is negative,
/// decoding and the pairs took some time, and for one log on one worker the phases fit in the
/// run's wall time (with several logs in parallel they overlap: see `docs/formats.md`).
#[test]
fn the_summary_times_each_phase() {
    let log =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs/mcap/cut_in_collision_7.mcap");
    let w = Workdir::new();
    let o = w.run(&[
        "-v",
        "scan",
        log.to_str().unwrap(),
        "--jobs",
        "1",
        "--out",
        "out",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("time per phase"), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(w.path("out/summary.json")).unwrap())
            .unwrap();
    let t = &v["timing"];
    let phases = t["phases_s"].as_object().expect("timing.phases_s");
    let mut sum = 0.0;
    for k in ["decode", "condition", "road_frame", "pairs", "events"] {
        let x = phases[k].as_f64().unwrap_or_else(|| panic!("{k}: {t}"));
        assert!(x >= 0.0, "{k} = {x}");
        sum += x;
    }
    assert!(phases["decode"].as_f64().unwrap() > 0.0 && phases["pairs"].as_f64().unwrap() > 0.0);
    let wall = t["elapsed_s"].as_f64().unwrap();
    let write = t["write_s"].as_f64().unwrap();
    assert!(write > 0.0);
    assert!(sum <= wall + 0.01, "phases {sum} s in {wall} s");
}
