//! `mlcp-audit report` end to end: tool-made sample logs with known truth → `scan` → `report`;
//! the numbers in report.json against the scan tables and the truth, grouping by a metadata
//! CSV, baselines and miles, and every bad-input case.

use crate::report_common;

use report_common::{csv_rows, f, json, report_ok, sample_scan, stderr, Workdir};

/// Garwood 95 % limits for 6 events (Poisson tail sums solved by bisection).
const K6: (f64, f64) = (2.201_894, 13.059_474);

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-12)
}

#[test]
fn report_numbers_match_the_scan_and_the_truth() {
    let w = Workdir::new();
    let scan = sample_scan(&w);
    report_ok(
        &w,
        &[
            scan.to_str().unwrap(),
            "--out",
            "rep",
            "--top",
            "2",
            "--baseline",
            "2.0",
        ],
    );
    let r = json(&w.path("rep/report.json"));
    // Exposure: the scan's own per-log table.
    let logs = csv_rows(&std::fs::read_to_string(scan.join("logs.csv")).unwrap());
    let ok: Vec<_> = logs.iter().filter(|l| l["status"] == "ok").collect();
    let km: f64 = ok
        .iter()
        .map(|l| l["distance_km"].parse::<f64>().unwrap())
        .sum();
    let h: f64 = ok
        .iter()
        .map(|l| l["driven_s"].parse::<f64>().unwrap())
        .sum::<f64>()
        / 3600.0;
    assert_eq!(f(&r, "/fleet/logs/read") as usize, ok.len());
    assert_eq!(ok.len(), 12);
    assert!(close(f(&r, "/fleet/exposure/km"), km, 1e-12));
    assert!(close(f(&r, "/fleet/exposure/hours"), h, 1e-12));
    // Three actors per sample log: two met by the ego.
    assert_eq!(f(&r, "/fleet/exposure/actors_met"), 24.0);
    // Events: the truth has 6 collisions, 3 with the ego at fault.
    let truth = csv_rows(&std::fs::read_to_string(w.path("logs/truth.csv")).unwrap());
    let collisions = truth
        .iter()
        .filter(|t| !t["collision_t"].is_empty())
        .count();
    let ego = truth.iter().filter(|t| t["at_fault"] == "ego").count();
    assert_eq!((collisions, ego), (6, 3));
    assert_eq!(f(&r, "/fleet/counts/collisions") as usize, collisions);
    assert_eq!(f(&r, "/fleet/counts/at_fault_collisions") as usize, ego);
    let events = csv_rows(&std::fs::read_to_string(scan.join("events.csv")).unwrap());
    let alerts = events.iter().filter(|e| e["kind"] == "alert").count();
    assert_eq!(f(&r, "/fleet/counts/alerts") as usize, alerts);
    // Rates and their exact intervals.
    let c = "/fleet/rates/collisions_per_1m";
    assert!(close(f(&r, &format!("{c}/value")), 6.0 / km * 1e6, 1e-9));
    assert!(close(f(&r, &format!("{c}/lo")), K6.0 / km * 1e6, 1e-5));
    assert!(close(f(&r, &format!("{c}/hi")), K6.1 / km * 1e6, 1e-5));
    let a = "/fleet/rates/alerts_per_hour";
    assert!(close(f(&r, &format!("{a}/value")), alerts as f64 / h, 1e-9));
    let b = "/fleet/baseline/collisions";
    assert!(close(
        f(&r, &format!("{b}/value")),
        6.0 / km * 1e6 / 2.0,
        1e-9
    ));
    assert!(close(
        f(&r, &format!("{b}/hi")),
        K6.1 / km * 1e6 / 2.0,
        1e-5
    ));
    // Severity: every sample collision is alerted at least 1 s ahead (scan's own test).
    assert_eq!(f(&r, "/severity/collisions_alerted_1s"), 6.0);
    assert!(f(&r, "/severity/lead_time_s/min") >= 1.0);
    assert!(f(&r, "/severity/closing_speed_mps/min") > 0.0);
    // Worst events: collisions first, with their plots drawn.
    assert_eq!(r["worst_events"].as_array().unwrap().len(), 2);
    assert_eq!(r["worst_events"][0]["kind"], "collision");
    let plot = r["worst_events"][0]["plot"].as_str().unwrap();
    assert!(w.path(&format!("rep/{plot}")).exists());
    for p in ["rates", "timeline", "lead_time", "event_01"] {
        for ext in ["png", "svg"] {
            assert!(
                w.path(&format!("rep/plots/{p}.{ext}")).exists(),
                "{p}.{ext}"
            );
        }
    }
    let md = std::fs::read_to_string(w.path("rep/report.md")).unwrap();
    assert!(
        md.contains("| fleet |") && md.contains("(plots/event_01.png)"),
        "{md}"
    );
    assert_eq!(
        r["notices"].as_array().unwrap().len(),
        0,
        "{}",
        r["notices"]
    );
}

#[test]
fn grouping_by_vehicle_from_meta_and_by_folder_in_miles() {
    let w = Workdir::new();
    let scan = sample_scan(&w);
    w.write(
        "meta.csv",
        "log,vehicle,operator\nmcap/cut_in_collision_7.mcap,car-1,acme\nmcap/ego_rear_end_7.mcap,car-1,acme\n\
         mcap/near_miss_7.mcap,car-2,acme\nmcap/safe_traffic_7.mcap,car-2,acme\n",
    );
    let s = scan.to_str().unwrap();
    let args = [
        s,
        "--out",
        "g",
        "--meta",
        "meta.csv",
        "--group-by",
        "vehicle",
        "--format",
        "json",
    ];
    report_ok(&w, &args);
    let r = json(&w.path("g/report.json"));
    let groups = r["groups"].as_array().unwrap();
    let names: Vec<&str> = groups.iter().map(|g| g["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["(not in --meta)", "car-1", "car-2"]);
    let g = |name: &str| groups.iter().find(|g| g["name"] == name).unwrap();
    assert_eq!(g("car-1")["counts"]["collisions"], 2);
    assert_eq!(g("car-1")["counts"]["at_fault_collisions"], 1);
    assert_eq!(g("car-2")["counts"]["collisions"], 0);
    assert_eq!(
        g("car-2")["rates"]["collisions_per_1m"]["upper_bound_only"],
        true
    );
    assert_eq!(g("car-2")["logs"]["read"], 2);
    let sum: f64 = groups
        .iter()
        .map(|g| g["exposure"]["km"].as_f64().unwrap())
        .sum();
    assert!(close(sum, f(&r, "/fleet/exposure/km"), 1e-12));
    assert!(r["notices"]
        .as_array()
        .unwrap()
        .iter()
        .any(|n| n["kind"] == "unmapped_logs"));

    report_ok(
        &w,
        &[
            s,
            "--out",
            "m",
            "--group-by",
            "folder",
            "--units",
            "mi",
            "--format",
            "json",
        ],
    );
    let m = json(&w.path("m/report.json"));
    assert_eq!(m["units"], "mi");
    let km = f(&m, "/fleet/exposure/km");
    assert!(close(
        f(&m, "/fleet/exposure/distance"),
        km / 1.609_344,
        1e-12
    ));
    let folders: Vec<&str> = m["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g["name"].as_str().unwrap())
        .collect();
    assert_eq!(folders, ["logs", "logs/csv", "logs/highd", "logs/mcap"]);
}

#[test]
fn bad_inputs_are_clear_errors() {
    let w = Workdir::new();
    std::fs::create_dir_all(w.path("notascan")).unwrap();
    let cases: [(&[&str], &str); 6] = [
        (&["report", "missing"], "not a scan output folder"),
        (&["report", "notascan"], "logs.csv not found"),
        (&["report", "notascan", "--baseline=-1"], "--baseline -1"),
        (&["report", "notascan", "--format", "pdf"], "--format pdf"),
        (
            &["report", "notascan", "--group-by", "vehicle"],
            "--group-by vehicle",
        ),
        (
            &["report", "notascan", "--meta", "nometa.csv"],
            "--meta nometa.csv",
        ),
    ];
    for (args, msg) in cases {
        let o = w.run(args);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert!(stderr(&o).contains(msg), "{args:?}: {}", stderr(&o));
    }
    // A corrupt events table names the file.
    w.write("bad/logs.csv", "log,status\na.csv,ok\n");
    w.write("bad/summary.json", "{}");
    w.write(
        "bad/events.csv",
        "log,ego_id,other_id,kind,start_t,end_t\na.csv,0,1,crash,1,2\n",
    );
    let o = w.run(&["report", "bad", "--out", "x"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("column `kind`") && stderr(&o).contains("crash"),
        "{}",
        stderr(&o)
    );
    let o = w.run(&["report", "--help"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("--group-by"));
}

#[test]
fn empty_failed_zero_exposure_and_mixed_models_are_marked() {
    let w = Workdir::new();
    // Only a file that is not a log; only a broken log; a log whose cars never move.
    w.write("empty/readme.txt", "not a log");
    w.write("broken/a.csv", "t,actor_id,x\n0,0,zero\n");
    let mut still = String::from("t,actor_id,role,x,y,vx,vy,length,width\n");
    for i in 0..100 {
        let t = i as f64 * 0.05;
        still.push_str(&format!(
            "{t},0,ego,0,0,0,0,4.6,1.9\n{t},1,other,30,3.5,0,0,4.6,1.9\n"
        ));
    }
    w.write("still/a.csv", still);
    for (logs, code) in [("empty", 0), ("broken", 4), ("still", 0)] {
        let o = w.run(&["-q", "scan", logs, "--out", &format!("s-{logs}")]);
        assert_eq!(o.status.code(), Some(code), "{logs}: {}", stderr(&o));
    }
    for (name, kind) in [
        ("empty", "no_logs_read"),
        ("broken", "no_logs_read"),
        ("still", "zero_exposure"),
    ] {
        report_ok(&w, &[&format!("s-{name}"), "--out", &format!("r-{name}")]);
        let text = std::fs::read_to_string(w.path(&format!("r-{name}/report.json"))).unwrap();
        assert!(!text.contains("NaN") && !text.contains("inf"), "{name}");
        let r: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert!(
            r["notices"]
                .as_array()
                .unwrap()
                .iter()
                .any(|n| n["kind"] == kind),
            "{name}: {}",
            r["notices"]
        );
        assert!(
            r["fleet"]["rates"]["alerts_per_1k"]["value"].is_null(),
            "{name}"
        );
        let html = std::fs::read_to_string(w.path(&format!("r-{name}/report.html"))).unwrap();
        assert!(html.contains(&format!("data-notice=\"{kind}\"")), "{name}");
        assert!(!html.contains("NaN"));
    }
    // Mixed models: the sample logs scanned with the MLCP and with the TTC rule.
    let scan = sample_scan(&w);
    let o = w.run(&["-q", "scan", "logs", "--ttc", "2.5", "--out", "scan-ttc"]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    report_ok(
        &w,
        &[
            scan.to_str().unwrap(),
            "scan-ttc",
            "--out",
            "mix",
            "--top",
            "1",
            "--group-by",
            "scan",
        ],
    );
    let r = json(&w.path("mix/report.json"));
    assert_eq!(r["mixed_models"], true);
    assert_eq!(r["groups"].as_array().unwrap().len(), 2);
    let html = std::fs::read_to_string(w.path("mix/report.html")).unwrap();
    assert!(html.contains("MIXED MODEL VERSIONS"));
}

/// Every worst collision gets its pre-crash record, read back from its log: a table every
/// 0.5 s in report.html and report.md, a plot (PNG and SVG), every sample in report.json. A
/// log gone since the scan is a note naming it and the report is still written.
#[test]
fn worst_collisions_carry_their_pre_crash_record() {
    let w = Workdir::new();
    let scan = sample_scan(&w);
    report_ok(&w, &[scan.to_str().unwrap(), "--out", "rep"]);
    let r = json(&w.path("rep/report.json"));
    let worst = r["worst_events"].as_array().unwrap();
    let collisions: Vec<_> = worst.iter().filter(|e| e["kind"] == "collision").collect();
    assert!(!collisions.is_empty());
    let html = std::fs::read_to_string(w.path("rep/report.html")).unwrap();
    let md = std::fs::read_to_string(w.path("rep/report.md")).unwrap();
    for e in &collisions {
        let rank = e["rank"].as_u64().unwrap();
        let p = &e["pre_crash"];
        let data = &p["data"];
        assert!(
            (f(data, "/impact_t") - f(e, "/start_t")).abs() <= 0.05,
            "{p}"
        );
        let vehicles = data["vehicles"].as_array().unwrap();
        assert_eq!(vehicles.len(), 2);
        assert_eq!(vehicles[0]["actor_id"], e["ego_id"]);
        assert_eq!(vehicles[1]["actor_id"], e["other_id"]);
        for v in vehicles {
            let rows = v["rows"].as_array().unwrap();
            // 5 s at the sample logs' 10 Hz or more, ending just before the impact.
            assert!(rows.len() >= 45, "{} rows", rows.len());
            let last = f(rows.last().unwrap(), "/t_to_impact_s");
            assert!((-0.2..0.0).contains(&last), "{last}");
            assert!(f(&rows[0], "/t_to_impact_s") >= -5.0 - 1e-9);
        }
        // The table every 0.5 s: at most 11 rows a vehicle.
        let table = p["rows"].as_array().unwrap();
        assert!(table.len() >= 10 && table.len() <= 24, "{}", table.len());
        assert!(
            html.contains(&format!("id=\"precrash-table-{rank}\"")),
            "#{rank}"
        );
        assert!(
            md.contains(&format!("### Pre-crash record of #{rank}:")),
            "#{rank}"
        );
        for ext in ["png", "svg"] {
            let plot = w.path(&format!("rep/plots/event_{rank:02}_precrash.{ext}"));
            assert!(
                std::fs::metadata(&plot).is_ok_and(|m| m.len() > 1000),
                "{plot:?}"
            );
        }
    }
    // JSON alone: the records without their plots.
    report_ok(
        &w,
        &[
            scan.to_str().unwrap(),
            "--format",
            "json",
            "--out",
            "rep-json",
        ],
    );
    let rj = json(&w.path("rep-json/report.json"));
    let with_record: Vec<_> = rj["worst_events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e.get("pre_crash").is_some())
        .collect();
    assert_eq!(with_record.len(), collisions.len());
    assert!(with_record.iter().all(|e| e["pre_crash"]["plot"].is_null()));
    assert!(!w.path("rep-json/plots").exists());
    // The records are read with the scan's own settings (summary.json): settings it cannot
    // use are a note naming them, not a record made with other settings.
    let summary_path = scan.join("summary.json");
    let original = std::fs::read_to_string(&summary_path).unwrap();
    let mut summary: serde_json::Value = serde_json::from_str(&original).unwrap();
    summary["settings"]["conditioning"]["no_such_setting"] = serde_json::json!(1);
    std::fs::write(&summary_path, summary.to_string()).unwrap();
    let o = w.run(&["report", scan.to_str().unwrap(), "--out", "rep-bad"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("unusable settings.conditioning"),
        "{}",
        stderr(&o)
    );
    std::fs::write(&summary_path, original).unwrap();
    // The logs moved away after the scan: the report is written without the records, and
    // says why for each.
    std::fs::rename(w.path("logs"), w.path("logs-moved")).unwrap();
    let o = w.run(&["report", scan.to_str().unwrap(), "--out", "rep2"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let err = stderr(&o);
    let first = collisions[0]["log"].as_str().unwrap();
    assert!(
        err.contains("no pre-crash record for worst event") && err.contains(first),
        "{err}"
    );
    let r2 = json(&w.path("rep2/report.json"));
    let notices = r2["notices"].as_array().unwrap();
    assert!(
        notices
            .iter()
            .any(|n| n["kind"] == "pre_crash_record"
                && n["message"].as_str().unwrap().contains(first)),
        "{notices:?}"
    );
    assert!(r2["worst_events"]
        .as_array()
        .unwrap()
        .iter()
        .all(|e| e.get("pre_crash").is_none()));
}
