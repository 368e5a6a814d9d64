//! Issue 12 part B end to end (the real binary): recorded touches become `contact` events,
//! object classes choose what is scanned, `--ego-size` and `[vehicle]` move and size the ego,
//! gaps are counted, and bad values name the flag, the file, the column and the row.

use crate::common;

use common::{csv_rows, stderr, stdout, Workdir};

/// Rows `t,actor_id,role,x,y,yaw,vx,vy,ax,ay,length,width,class` of two cars at 10 m/s:
/// the ego at y = 0 and `other` at y = `y(t)`, every 0.05 s for 10 s (minus `hole`).
fn two_cars(class: &str, y: impl Fn(f64) -> f64, hole: Option<(f64, f64)>) -> String {
    let mut s = String::from("t,actor_id,role,x,y,yaw,vx,vy,ax,ay,length,width,class\n");
    for k in 0..=200 {
        let t = k as f64 * 0.05;
        s.push_str(&format!(
            "{t},0,ego,{},0,0,10,0,0,0,4.5,1.8,car\n",
            10.0 * t
        ));
        if hole.is_some_and(|(a, b)| t >= a && t < b) {
            continue;
        }
        let vy = (y(t + 1e-4) - y(t - 1e-4)) / 2e-4;
        s.push_str(&format!(
            "{t},1,other,{},{},0,10,{vy},0,0,4.5,1.8,{class}\n",
            10.0 * t,
            y(t)
        ));
    }
    s
}

/// The other drifts `depth` m into the ego's left side for about 0.2 s and back.
fn bump(depth: f64) -> impl Fn(f64) -> f64 {
    move |t: f64| 1.85 - (0.05 + depth) * (-((t - 5.0) / 0.25).powi(2)).exp()
}

/// The other moves into the ego's lane from 4 s (a side-swipe).
fn swipe(t: f64) -> f64 {
    if t < 4.0 {
        3.5
    } else {
        (3.5 - 1.5 * (t - 4.0)).max(0.0)
    }
}

fn read(w: &Workdir, name: &str) -> String {
    std::fs::read_to_string(w.path(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn a_recorded_touch_is_listed_as_a_contact_not_counted_as_a_collision() {
    let w = Workdir::new();
    w.write("touch.csv", two_cars("car", bump(0.015), None));
    w.write("raw.toml", "[conditioning]\nsmooth = false\n");
    let o = w.run(&[
        "-q",
        "scan",
        "touch.csv",
        "--ttc",
        "2.5",
        "--scan-config",
        "raw.toml",
        "--out",
        "o",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let logs = csv_rows(&read(&w, "o/logs.csv"));
    assert_eq!(logs[0]["n_collisions"], "0", "{logs:?}");
    assert_eq!(logs[0]["n_contacts"], "1", "{logs:?}");
    assert_eq!(logs[0]["n_gaps"], "0", "{logs:?}");
    let text = read(&w, "o/events.csv");
    let line = text
        .lines()
        .find(|l| l.contains(",contact,"))
        .expect("a contact row");
    // The evidence is quoted JSON (quotes doubled): read the depth after its key.
    let key = "penetration_m\"\":";
    let at = line.find(key).unwrap_or_else(|| panic!("{line}")) + key.len();
    let depth: f64 = line[at..]
        .split([',', '}'])
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!(depth > 0.01 && depth < 0.02, "{line}");
    assert!(
        !text.lines().any(|l| common::kind_is(l, "collision")),
        "{text}"
    );
    let summary: serde_json::Value = serde_json::from_str(&read(&w, "o/summary.json")).unwrap();
    assert_eq!(summary["events"]["collisions"], 0);
    assert_eq!(summary["events"]["contacts"], 1);
    assert!(stdout(&o).contains("1 contacts"), "{}", stdout(&o));
}

#[test]
fn classes_choose_what_is_scanned() {
    let w = Workdir::new();
    w.write("ped.csv", two_cars("pedestrian", swipe, None));
    let o = w.run(&["-q", "scan", "ped.csv", "--ttc", "2.5", "--out", "o1"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = w.run(&[
        "-q",
        "scan",
        "ped.csv",
        "--ttc",
        "2.5",
        "--out",
        "o2",
        "--classes",
        "car,pedestrian",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert_eq!(csv_rows(&read(&w, "o2/logs.csv"))[0]["n_collisions"], "1");
}

#[test]
fn ego_size_and_reference_point_move_the_contact() {
    let w = Workdir::new();
    w.write("swipe.csv", two_cars("truck", swipe, None));
    let contact_t = |w: &Workdir, extra: &[&str], out: &str| -> f64 {
        let mut args = vec!["-q", "scan", "swipe.csv", "--ttc", "2.5", "--out", out];
        args.extend_from_slice(extra);
        let o = w.run(&args);
        assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
        let events = csv_rows(&read(w, &format!("{out}/events.csv")));
        let c = events
            .iter()
            .find(|e| e["kind"] == "collision")
            .expect("a collision");
        c["collision_t"].parse().unwrap()
    };
    let base = contact_t(&w, &[], "o1");
    // A wider ego (3.8 m instead of 1.8) is touched 1 m of lateral travel earlier (1.5 m/s).
    let wide = contact_t(&w, &["--ego-size", "4.5,3.8"], "o2");
    assert!((base - wide - 1.0 / 1.5).abs() < 0.05, "{base} vs {wide}");
    // A pose measured 1 m left of the box centre: the box is 1 m further right, touched later.
    w.write("vehicle.toml", "[vehicle]\nref_offset_m = [0.0, 1.0]\n");
    let shifted = contact_t(&w, &["--scan-config", "vehicle.toml"], "o3");
    assert!(
        (shifted - base - 1.0 / 1.5).abs() < 0.05,
        "{base} vs {shifted}"
    );
}

#[test]
fn gaps_are_counted_and_not_bridged() {
    let w = Workdir::new();
    // The swipe happens while the other's track has a 3 s hole: no collision is invented.
    w.write("hole.csv", two_cars("car", swipe, Some((4.0, 7.0))));
    let o = w.run(&["-q", "scan", "hole.csv", "--ttc", "2.5", "--out", "o"]);
    assert!(
        o.status.code() == Some(0) || o.status.code() == Some(3),
        "{}",
        stderr(&o)
    );
    let logs = csv_rows(&read(&w, "o/logs.csv"));
    assert_eq!(logs[0]["n_gaps"], "1", "{logs:?}");
    let events = csv_rows(&read(&w, "o/events.csv"));
    for e in &events {
        let t: f64 = e["start_t"].parse().unwrap();
        assert!(e["kind"] != "collision" || t >= 7.0, "{e:?}");
    }
}

#[test]
fn bad_values_name_the_flag_the_file_or_the_cell() {
    let w = Workdir::new();
    w.write("ok.csv", two_cars("car", swipe, None));
    for (flag, value) in [
        ("--ego-size", "4.8"),
        ("--ego-size", "4.8,-1"),
        ("--classes", "car,tram"),
    ] {
        let o = w.run(&["scan", "ok.csv", "--ttc", "2.5", flag, value]);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}");
        assert!(stderr(&o).contains(flag), "{flag} {value}: {}", stderr(&o));
    }
    w.write("bad.toml", "[contact]\nmax_depth_m = -1\n");
    let o = w.run(&[
        "scan",
        "ok.csv",
        "--ttc",
        "2.5",
        "--scan-config",
        "bad.toml",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("bad.toml") && e.contains("max_depth_m"), "{e}");
    w.write("bad_class.csv", two_cars("tram", swipe, None));
    let o = w.run(&["-q", "scan", "bad_class.csv", "--ttc", "2.5", "--out", "o"]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    let logs = read(&w, "o/logs.csv");
    assert!(
        logs.contains("bad_class.csv") && logs.contains("`class`") && logs.contains("tram"),
        "{logs}"
    );
}
