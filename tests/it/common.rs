//! Helpers shared by the integration tests: a fresh work folder and the real binary.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh temporary folder for one test.
pub struct Workdir {
    pub dir: tempfile::TempDir,
}

impl Workdir {
    pub fn new() -> Self {
        Workdir {
            dir: tempfile::tempdir().expect("temp dir"),
        }
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    pub fn write(&self, name: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let p = self.path(name);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        std::fs::write(&p, contents).unwrap();
        p
    }

    /// Runs `mlcp-audit ARGS` in this folder.
    pub fn run(&self, args: &[&str]) -> Output {
        Command::new(env!("CARGO_BIN_EXE_mlcp-audit"))
            .args(args)
            .current_dir(self.dir.path())
            .output()
            .expect("run mlcp-audit")
    }
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A canonical CSV: an ego at 25 m/s in lane 0 and another car at 27 m/s in the left lane.
pub fn two_car_csv(n: usize, dt: f64) -> String {
    let mut s = String::from("t,actor_id,role,x,y,vx,vy,length,width\n");
    for (id, (y, v)) in [(0.0, 25.0), (3.5, 27.0)].iter().enumerate() {
        for i in 0..n {
            let t = i as f64 * dt;
            let role = if id == 0 { "ego" } else { "other" };
            s.push_str(&format!("{t},{id},{role},{},{y},{v},0,4.6,1.9\n", v * t));
        }
    }
    s
}

pub fn exists(p: &Path) -> bool {
    p.exists()
}

/// Rows of a CSV with a header row, as maps. Cells are split at every comma, so a column after
/// one holding commas (the events' JSON `evidence`) is cut: read only the columns before it.
pub fn csv_rows(text: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut lines = text.lines();
    let header = csv_fields(lines.next().unwrap_or_default());
    lines
        .map(|l| header.iter().cloned().zip(csv_fields(l)).collect())
        .collect()
}

/// The fields of one CSV line: commas inside double quotes belong to the field, `""` inside
/// quotes is one quote (RFC 4180, one line per record).
pub fn csv_fields(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// Whether a line of `events.csv` is an event of `kind` (its fifth field; the fields before it,
/// log, event and ids, hold no comma in these tests).
pub fn kind_is(line: &str, kind: &str) -> bool {
    line.split(',').nth(4) == Some(kind)
}
