//! Plain CSV/Parquet and highD ingestion through the library and the real binary: round trips,
//! bad input (each case named), `inspect` and `convert`.

use crate::common;
use common::*;
use mlcp_frame::io::{write, TableFormat};
use mlcp_ingest::{highd, read_log, IngestErrorKind, LogFormat, ReadOptions};

fn read_err(w: &Workdir, name: &str, body: &str) -> String {
    let p = w.write(name, body);
    match read_log(&p, &ReadOptions::default()) {
        Ok(_) => panic!("{name} should not load"),
        Err(e) => {
            let msg = e.to_string();
            assert!(msg.contains(name), "error must name the file: {msg}");
            msg
        }
    }
}

#[test]
fn csv_and_parquet_round_trip() {
    let w = Workdir::new();
    let p = w.write("a.csv", two_car_csv(40, 0.05));
    let log = read_log(&p, &ReadOptions::default()).unwrap();
    assert_eq!(log.meta.format, LogFormat::Csv);
    assert_eq!(log.frame.actor_ids(), vec![0, 1]);
    for (fmt, name) in [
        (TableFormat::Parquet, "b.parquet"),
        (TableFormat::Csv, "b.csv"),
    ] {
        let out = w.path(name);
        write(&log.frame, &out, fmt).unwrap();
        let back = read_log(&out, &ReadOptions::default()).unwrap();
        assert_eq!(back.frame.df(), log.frame.df(), "{name}");
    }
}

#[test]
fn bad_tables_get_clear_errors() {
    let w = Workdir::new();
    let m = read_err(&w, "missing.csv", "t,actor_id,x,y\n0,1,2,3\n");
    assert!(m.contains("missing column") && m.contains("vx"), "{m}");
    let m = read_err(
        &w,
        "text.csv",
        "t,actor_id,x,y,vx,vy,length,width\n0,1,2,3,4,0,4,2\n0.1,1,abc,3,4,0,4,2\n",
    );
    assert!(m.contains("`x`") && m.contains("abc"), "{m}");
    let m = read_err(
        &w,
        "hole.csv",
        "t,actor_id,x,y,vx,vy,length,width\n0,1,2,3,4,0,4,2\n0.1,1,,3,4,0,4,2\n",
    );
    assert!(m.contains("empty cell"), "{m}");
    let m = read_err(
        &w,
        "nan.csv",
        "t,actor_id,x,y,vx,vy,length,width\n0,1,2,3,4,0,4,2\n0.1,1,2.4,NaN,4,0,4,2\n",
    );
    assert!(m.contains("non-finite"), "{m}");
    let m = read_err(
        &w,
        "inf.csv",
        "t,actor_id,x,y,vx,vy,length,width\n0,1,2,3,4,0,4,2\n0.1,1,2.4,inf,4,0,4,2\n",
    );
    assert!(m.contains("non-finite"), "{m}");
    let m = read_err(&w, "header.csv", "t,actor_id,x,y,vx,vy,length,width\n");
    assert!(m.contains("no rows"), "{m}");
    let m = read_err(&w, "empty.csv", "");
    assert!(m.contains("empty"), "{m}");
    let m = read_err(
        &w,
        "role.csv",
        "t,actor_id,role,x,y,vx,vy,length,width\n0,1,pilot,2,3,4,0,4,2\n",
    );
    assert!(m.contains("pilot"), "{m}");
    let m = read_err(
        &w,
        "neg.csv",
        "t,actor_id,x,y,vx,vy,length,width\n0,-1,2,3,4,0,4,2\n",
    );
    assert!(m.contains("actor_id"), "{m}");
    let m = read_err(
        &w,
        "dup.csv",
        "t,actor_id,x,y,vx,vy,length,width\n0,1,2,3,4,0,4,2\n0,1,2.5,3,4,0,4,2\n",
    );
    assert!(m.contains("two different samples"), "{m}");
    let m = read_err(&w, "junk.parquet", "PAR1 this is not really parquet");
    assert!(m.contains("Parquet"), "{m}");
}

#[test]
fn unsorted_rows_are_sorted_with_a_warning() {
    let w = Workdir::new();
    let body = two_car_csv(10, 0.1);
    let mut lines: Vec<&str> = body.lines().collect();
    let header = lines.remove(0);
    lines.reverse();
    let p = w.write("rev.csv", format!("{header}\n{}\n", lines.join("\n")));
    let log = read_log(&p, &ReadOptions::default()).unwrap();
    assert!(log.meta.warnings.iter().any(|m| m.contains("sorted")));
    assert_eq!(log.frame.track(0).unwrap().t[0], 0.0);
}

#[test]
fn role_may_be_given_on_the_command_line() {
    let w = Workdir::new();
    let p = w.write(
        "norole.csv",
        "t,actor_id,x,y,vx,vy,length,width\n0,4,0,0,20,0,4,2\n0.1,4,2,0,20,0,4,2\n0,9,10,3.5,20,0,4,2\n",
    );
    let log = read_log(
        &p,
        &ReadOptions {
            ego_id: Some(9),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(log.frame.ego_id(), Some(9));
    let log = read_log(&p, &ReadOptions::default()).unwrap();
    assert_eq!(log.frame.ego_id(), None);
}

#[test]
fn highd_round_trip_and_conventions() {
    let w = Workdir::new();
    let p = w.write("a.csv", two_car_csv(50, 0.04));
    let log = read_log(&p, &ReadOptions::default()).unwrap();
    let dir = w.path("highd");
    std::fs::create_dir_all(&dir).unwrap();
    let tracks = highd::write(&log.frame, &dir, 7, 25.0, 3.5).unwrap();
    assert!(tracks.ends_with("07_tracks.csv"));
    assert!(dir.join("07_tracksMeta.csv").exists() && dir.join("07_recordingMeta.csv").exists());
    let back = read_log(&tracks, &ReadOptions::default()).unwrap();
    assert_eq!(back.meta.format, LogFormat::Highd);
    let (a, b) = (log.frame.track(1).unwrap(), back.frame.track(1).unwrap());
    assert_eq!(a.len(), b.len());
    for i in 0..a.len() {
        for (u, v) in [
            (a.t[i], b.t[i]),
            (a.x[i], b.x[i]),
            (a.y[i], b.y[i]),
            (a.vx[i], b.vx[i]),
        ] {
            assert!((u - v).abs() < 1e-9, "{u} vs {v}");
        }
        assert_eq!((a.length[i], a.width[i]), (b.length[i], b.width[i]));
    }
    // No ego in highD; one can be named.
    assert_eq!(back.frame.ego_id(), None);
    // The raw corner convention: x is the rear-left corner in image axes (y down).
    let raw = std::fs::read_to_string(&tracks).unwrap();
    let first = raw.lines().nth(1).unwrap();
    let cells: Vec<f64> = first
        .split(',')
        .take(4)
        .map(|c| c.parse().unwrap())
        .collect();
    assert!(
        (cells[2] - (0.0 - 4.6 / 2.0)).abs() < 1e-9,
        "corner x {}",
        cells[2]
    );
    assert!(
        (cells[3] - (-0.0 - 1.9 / 2.0)).abs() < 1e-9,
        "corner y {}",
        cells[3]
    );
}

#[test]
fn highd_missing_columns_and_meta() {
    let w = Workdir::new();
    let p = w.write(
        "03_tracks.csv",
        "frame,id,x,y,width,height,xVelocity,yVelocity,xAcceleration,yAcceleration\n1,1,0,0,4,2,30,0,0,0\n2,1,1.2,0,4,2,30,0,0,0\n",
    );
    let log = read_log(&p, &ReadOptions::default()).unwrap();
    assert!(log
        .meta
        .warnings
        .iter()
        .any(|m| m.contains("recordingMeta")));
    assert!((log.frame.track(1).unwrap().t[1] - 1.0 / 25.0).abs() < 1e-12);
    w.write("03_recordingMeta.csv", "id,frameRate\n3,-5\n");
    let e = read_log(&p, &ReadOptions::default()).unwrap_err();
    assert!(e.to_string().contains("frameRate"), "{e}");
    let p = w.write(
        "04_tracks.csv",
        "frame,id,x,y,width,xVelocity\n1,1,0,0,4,30\n",
    );
    let e = read_log(&p, &ReadOptions::default()).unwrap_err();
    assert!(matches!(e.kind, IngestErrorKind::Highd(_)), "{e}");
    assert!(e.to_string().contains("height"), "{e}");
}

#[test]
fn inspect_a_directory_with_a_bad_file() {
    let w = Workdir::new();
    w.write("logs/good.csv", two_car_csv(40, 0.05));
    w.write("logs/sub/also_good.csv", two_car_csv(20, 0.1));
    w.write("logs/broken.csv", "t,actor_id,x\n0,1,zz\n");
    w.write("logs/notes.txt", "hello");
    let o = w.run(&["inspect", "logs", "--json"]);
    assert_eq!(o.status.code(), Some(4), "stderr: {}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), 4);
    let status = |name: &str| {
        arr.iter()
            .find(|r| r["path"].as_str().unwrap().ends_with(name))
            .map(|r| r["status"].as_str().unwrap().to_string())
            .unwrap()
    };
    assert_eq!(status("good.csv"), "ok");
    assert_eq!(status("also_good.csv"), "ok");
    assert_eq!(status("broken.csv"), "error");
    assert_eq!(status("notes.txt"), "skipped");
    let good = arr
        .iter()
        .find(|r| r["path"].as_str().unwrap().ends_with("/good.csv"))
        .unwrap();
    assert_eq!(good["actors"][0]["rate_hz"].as_f64().unwrap().round(), 20.0);
    let o = w.run(&["inspect", "logs/good.csv"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(stdout(&o).contains("2 actors, ego 0"), "{}", stdout(&o));
}

#[test]
fn convert_cuts_by_time_and_actor() {
    let w = Workdir::new();
    w.write("a.csv", two_car_csv(100, 0.05));
    let o = w.run(&[
        "convert",
        "a.csv",
        "-o",
        "cut.parquet",
        "--start",
        "1",
        "--end",
        "2",
        "--actors",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let back = read_log(&w.path("cut.parquet"), &ReadOptions::default()).unwrap();
    assert_eq!(back.frame.actor_ids(), vec![1]);
    assert_eq!(back.frame.len(), 21);
    let o = w.run(&["convert", "a.csv", "-o", "cut.json"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains(".parquet or .csv"), "{}", stderr(&o));
    let o = w.run(&["convert", "a.csv", "-o", "x.csv", "--actors", "42"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("its actors are 0, 1"), "{}", stderr(&o));
    let o = w.run(&["convert", "a.csv", "-o", "x.csv", "--start", "50"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("spans t = 0.000 .. 4.950"),
        "{}",
        stderr(&o)
    );
    let o = w.run(&["convert", "missing.csv", "-o", "x.csv"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("missing.csv"), "{}", stderr(&o));
    let o = w.run(&["convert"]);
    assert_eq!(o.status.code(), Some(2));
}
