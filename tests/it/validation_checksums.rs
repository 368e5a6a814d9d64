//! Every log the evaluation uses is the one its corpus's `SHA256SUMS` lists: each corpus folder
//! in `validation/` has the file, every committed log in it is listed, and every listed file
//! hashes to its sum. A listed file that is absent must be one the corpus rebuilds on demand
//! (a git-ignored path, e.g. the long ordinary-traffic parts), never a committed one that went
//! missing.

use sha2::{Digest, Sha256};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `git ls-files validation`: the committed files, relative to the repository.
fn committed() -> Vec<String> {
    let out = Command::new("git")
        .args(["ls-files", "validation"])
        .current_dir(root())
        .output()
        .expect("run git ls-files");
    assert!(out.status.success(), "git ls-files failed");
    String::from_utf8(out.stdout)
        .expect("UTF-8 paths")
        .lines()
        .map(String::from)
        .collect()
}

fn ignored(path: &Path) -> bool {
    Command::new("git")
        .args(["check-ignore", "-q"])
        .arg(path)
        .current_dir(root())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

#[test]
fn every_committed_log_matches_its_corpus_checksums() {
    let files = committed();
    // A corpus is a folder with a committed SHA256SUMS (validation/NAME or
    // validation/sumo-holdouts/NAME); every committed file of validation/ belongs to one.
    let corpora: BTreeSet<&str> = files
        .iter()
        .filter_map(|f| f.strip_suffix("/SHA256SUMS"))
        .filter_map(|d| d.strip_prefix("validation/"))
        .collect();
    assert!(corpora.len() >= 2, "corpora: {corpora:?}");
    for f in &files {
        assert!(
            corpora
                .iter()
                .any(|c| f.starts_with(&format!("validation/{c}/"))),
            "{f} is in no corpus folder with a SHA256SUMS"
        );
    }
    let mut hashed = 0;
    for corpus in &corpora {
        let dir = root().join("validation").join(corpus);
        let sums_path = dir.join("SHA256SUMS");
        let sums = std::fs::read_to_string(&sums_path)
            .unwrap_or_else(|e| panic!("{}: {e}", sums_path.display()));
        let mut listed = BTreeSet::new();
        for (i, line) in sums.lines().enumerate() {
            let (want, rel) = line
                .split_once("  ")
                .unwrap_or_else(|| panic!("{corpus}/SHA256SUMS line {}: not `SUM  PATH`", i + 1));
            listed.insert(rel.to_string());
            let path = dir.join(rel);
            match std::fs::read(&path) {
                Ok(bytes) => {
                    assert_eq!(sha256_hex(&bytes), want, "validation/{corpus}/{rel}");
                    hashed += 1;
                }
                Err(_) => assert!(
                    ignored(&path),
                    "validation/{corpus}/{rel} is listed, committed and missing"
                ),
            }
        }
        // Every committed log (anything inside a part folder) is listed.
        let prefix = format!("validation/{corpus}/");
        for f in files.iter().filter(|f| f.starts_with(&prefix)) {
            let rel = &f[prefix.len()..];
            if rel.contains('/') {
                assert!(listed.contains(rel), "{f} is not in its SHA256SUMS");
            }
        }
    }
    assert!(hashed > 100, "only {hashed} files hashed");
}
