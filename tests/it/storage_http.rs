//! `http://` locations against a local static server with byte ranges
//! (`tests/python/range_server.py`, standard-library Python): scanning logs by URL gives the
//! events of the same files on disk, MCAP objects are read by ranged requests (not fetched
//! whole), and a URL with no object stops the command with a message naming it (as a missing
//! `s3://` key does: a location that is neither an object nor a listable prefix).

use crate::common::{csv_rows, stderr, Workdir};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

struct Server {
    child: Child,
    port: u16,
    log: PathBuf,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Serves `root` (its parent gets `requests.log`).
fn serve(root: &Path) -> Server {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/range_server.py");
    let mut child = Command::new("python3")
        .arg(script)
        .arg(root)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("python3 (CI installs it)");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let port = line.trim().parse().expect("the server prints its port");
    Server {
        child,
        port,
        log: root.parent().unwrap().join("requests.log"),
    }
}

/// (log file name, kind, other id, start_t, collision_t) of every event, sorted.
fn events(dir: &Path) -> Vec<(String, String, String, String, String)> {
    let mut v: Vec<_> = csv_rows(&std::fs::read_to_string(dir.join("events.csv")).unwrap())
        .into_iter()
        .map(|e| {
            let name = Path::new(&e["log"])
                .file_name()
                .unwrap()
                .to_string_lossy()
                .to_string();
            let key = |k: &str| e[k].clone();
            (
                name,
                key("kind"),
                key("other_id"),
                key("start_t"),
                key("collision_t"),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn logs_by_url_scan_as_the_same_files_on_disk() {
    let w = Workdir::new();
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs");
    let root = w.path("www");
    std::fs::create_dir_all(&root).unwrap();
    let files = [
        "mcap/cut_in_collision_7.mcap",
        "mcap/ego_rear_end_7.mcap",
        "csv/cut_in_collision_9.csv",
    ];
    for f in files {
        let to = root.join(Path::new(f).file_name().unwrap());
        std::fs::copy(samples.join(f), &to).unwrap();
    }
    let server = serve(&root);
    let base = format!("http://127.0.0.1:{}", server.port);
    let mut args = vec!["-q".to_string(), "scan".to_string()];
    for f in files {
        args.push(format!(
            "{base}/{}",
            Path::new(f).file_name().unwrap().to_string_lossy()
        ));
    }
    args.extend(["--ttc", "2.5", "--out", "by_url"].map(String::from));
    let arg_refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = w.run(&arg_refs);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let logs = csv_rows(&std::fs::read_to_string(w.path("by_url/logs.csv")).unwrap());
    assert_eq!(logs.len(), 3);
    assert!(logs.iter().all(|l| l["status"] == "ok"), "{logs:?}");
    // The same files on disk.
    let mut local = vec!["-q", "scan"];
    let paths: Vec<String> = files
        .iter()
        .map(|f| {
            root.join(Path::new(f).file_name().unwrap())
                .display()
                .to_string()
        })
        .collect();
    local.extend(paths.iter().map(String::as_str));
    local.extend(["--ttc", "2.5", "--out", "on_disk"]);
    let o = w.run(&local);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let (a, b) = (events(&w.path("by_url")), events(&w.path("on_disk")));
    assert!(!a.is_empty());
    assert_eq!(a, b);
    // The MCAP objects were read by ranges, never fetched whole.
    let log = std::fs::read_to_string(&server.log).unwrap();
    let mcap_gets: Vec<&str> = log
        .lines()
        .filter(|l| l.starts_with("GET") && l.contains(".mcap") && !l.contains("missing"))
        .collect();
    assert!(!mcap_gets.is_empty(), "{log}");
    assert!(
        mcap_gets.iter().all(|l| l.contains("bytes=")),
        "an MCAP object was fetched whole: {log}"
    );
    // A URL with no object behind it.
    let missing = format!("{base}/missing.mcap");
    let o = w.run(&["-q", "scan", &missing, "--out", "missing"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains(&missing) && e.contains("no object at this key"),
        "{e}"
    );
}
