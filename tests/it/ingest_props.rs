//! Property tests of the table readers: random frames survive CSV/Parquet/highD round trips, and
//! random bytes or mangled tables give errors, never panics.

use crate::common;
use common::Workdir;
use mlcp_frame::io::{write, TableFormat};
use mlcp_frame::{FrameBuilder, RawSample, Role};
use mlcp_ingest::{highd, read_log, ReadOptions};
use proptest::prelude::*;

fn arb_frame() -> impl Strategy<Value = Vec<RawSample>> {
    (1usize..4, 2usize..30, 1u32..50).prop_flat_map(|(actors, n, hz)| {
        let dt = 1.0 / hz as f64;
        prop::collection::vec(
            (
                -500.0..500.0f64,
                -20.0..20.0f64,
                -3.1..3.1f64,
                -35.0..35.0f64,
                -3.0..3.0f64,
                2.0..18.0f64,
                1.2..2.6f64,
            ),
            actors,
        )
        .prop_map(move |per_actor| {
            let mut rows = Vec::new();
            for (a, (x0, y0, yaw, vx, vy, len, wid)) in per_actor.into_iter().enumerate() {
                for i in 0..n {
                    let t = i as f64 * dt;
                    rows.push(RawSample {
                        t,
                        actor_id: a as u64 * 7 + 1,
                        role: if a == 0 { Role::Ego } else { Role::Other },
                        x: x0 + vx * t,
                        y: y0 + vy * t,
                        yaw: Some(yaw),
                        vx,
                        vy,
                        ax: Some(0.1 * a as f64),
                        ay: Some(-0.2),
                        length: len,
                        width: wid,
                        class: Default::default(),
                    });
                }
            }
            rows
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn tables_round_trip(rows in arb_frame()) {
        let mut b = FrameBuilder::new();
        for r in &rows { b.push(*r); }
        let (frame, _) = b.finish().unwrap();
        let w = Workdir::new();
        for (fmt, name) in [(TableFormat::Csv, "f.csv"), (TableFormat::Parquet, "f.parquet")] {
            let p = w.path(name);
            write(&frame, &p, fmt).unwrap();
            let back = read_log(&p, &ReadOptions::default()).unwrap();
            prop_assert_eq!(back.frame.df(), frame.df());
        }
    }

    #[test]
    fn highd_round_trips_positions(rows in arb_frame()) {
        let mut b = FrameBuilder::new();
        for r in &rows { b.push(*r); }
        let (frame, _) = b.finish().unwrap();
        let w = Workdir::new();
        // highD stores frames at its frame rate: use the frame's own rate.
        let tr = frame.tracks();
        let dt = if tr[0].len() > 1 { tr[0].t[1] - tr[0].t[0] } else { 0.04 };
        let tracks = highd::write(&frame, w.dir.path(), 1, 1.0 / dt, 3.5).unwrap();
        let back = read_log(&tracks, &ReadOptions::default()).unwrap();
        for (a, b) in frame.tracks().iter().zip(back.frame.tracks().iter()) {
            prop_assert_eq!(a.actor_id, b.actor_id);
            for i in 0..a.len() {
                prop_assert!((a.x[i] - b.x[i]).abs() < 1e-6);
                prop_assert!((a.y[i] - b.y[i]).abs() < 1e-6);
                prop_assert!((a.vy[i] - b.vy[i]).abs() < 1e-9);
                prop_assert!((a.ay[i] - b.ay[i]).abs() < 1e-9);
                prop_assert!((a.t[i] - b.t[i]).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..600), csv in any::<bool>()) {
        let w = Workdir::new();
        let p = w.write(if csv { "x.csv" } else { "x.parquet" }, &bytes);
        let _ = read_log(&p, &ReadOptions::default());
        let mut with_header = b"t,actor_id,x,y,vx,vy,length,width\n".to_vec();
        with_header.extend_from_slice(&bytes);
        let p = w.write("h.csv", &with_header);
        let _ = read_log(&p, &ReadOptions::default());
        let mut pq = b"PAR1".to_vec();
        pq.extend_from_slice(&bytes);
        let p = w.write("p.parquet", &pq);
        prop_assert!(read_log(&p, &ReadOptions::default()).is_err());
    }

    /// A cell of a number or role column replaced by a word that is neither: an error that
    /// names the file, never a panic and never a frame.
    #[test]
    fn mangled_cells_are_errors_not_panics(rows in arb_frame(), row in 0usize..40, col in 0usize..9, junk in "[a-z]{1,6}") {
        prop_assume!(!["ego", "other", "nan", "inf", "infinity"].contains(&junk.as_str()));
        let (lines, p, _w) = mangled(&rows, row, |header| {
            let name = ["t", "actor_id", "role", "x", "y", "vx", "vy", "length", "width"][col];
            header.iter().position(|h| *h == name).unwrap()
        }, &junk);
        let err = read_log(&p, &ReadOptions::default());
        prop_assert!(err.is_err(), "read a frame from a table with `{junk}` in it: {lines:?}");
        let msg = err.unwrap_err().to_string();
        prop_assert!(msg.contains("f.csv"), "{msg}");
    }

    /// Any cell replaced by anything, commas and quotes included (rows may change shape):
    /// reading never panics.
    #[test]
    fn cells_that_break_the_row_never_panic(rows in arb_frame(), row in 0usize..40, col in 0usize..8, junk in "[a-z ,\"]{0,6}") {
        let (_, p, _w) = mangled(&rows, row, |h| col % h.len(), &junk);
        let _ = read_log(&p, &ReadOptions::default());
    }
}

/// The frame of `rows` written as CSV with one cell (row `row` modulo the rows, column chosen
/// from the header) replaced by `junk`: the lines, the file, and its folder (kept alive).
fn mangled(
    rows: &[RawSample],
    row: usize,
    col: impl Fn(&[&str]) -> usize,
    junk: &str,
) -> (Vec<String>, std::path::PathBuf, Workdir) {
    let mut b = FrameBuilder::new();
    for r in rows {
        b.push(*r);
    }
    let (frame, _) = b.finish().unwrap();
    let w = Workdir::new();
    let p = w.path("f.csv");
    write(&frame, &p, TableFormat::Csv).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let c = col(&header);
    let r = 1 + row % (lines.len() - 1);
    let mut cells: Vec<String> = lines[r].split(',').map(str::to_string).collect();
    cells[c] = junk.to_string();
    lines[r] = cells.join(",");
    std::fs::write(&p, lines.join("\n")).unwrap();
    (lines, p, w)
}
