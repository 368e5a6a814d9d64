//! The workspace's layering rules (docs/architecture.md, "Rules"), checked over `cargo metadata`
//! and the crates' sources: which crate may depend on which, no `anyhow` or unconditional `clap`
//! in a library crate, and no import circle between the modules of any crate.

use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A workspace crate: its normal (non-dev) dependencies, each with whether it is optional.
struct Krate {
    deps: BTreeMap<String, bool>,
    dev_deps: BTreeSet<String>,
    src: PathBuf,
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn workspace() -> BTreeMap<String, Krate> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(root())
        .output()
        .expect("run cargo metadata");
    assert!(
        out.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: Value = serde_json::from_slice(&out.stdout).expect("cargo metadata JSON");
    let mut crates = BTreeMap::new();
    for p in meta["packages"].as_array().expect("packages") {
        let name = p["name"].as_str().expect("name").to_string();
        let mut deps = BTreeMap::new();
        let mut dev_deps = BTreeSet::new();
        for d in p["dependencies"].as_array().expect("dependencies") {
            let dep = d["name"].as_str().expect("dependency name").to_string();
            match d["kind"].as_str() {
                Some("dev") => {
                    dev_deps.insert(dep);
                }
                _ => {
                    let optional = d["optional"].as_bool().unwrap_or(false);
                    deps.insert(dep, optional);
                }
            }
        }
        let manifest = PathBuf::from(p["manifest_path"].as_str().expect("manifest path"));
        let src = manifest.parent().expect("crate folder").join("src");
        crates.insert(
            name,
            Krate {
                deps,
                dev_deps,
                src,
            },
        );
    }
    crates
}

fn ours(k: &Krate) -> BTreeSet<&str> {
    k.deps
        .keys()
        .map(String::as_str)
        .filter(|d| d.starts_with("mlcp-"))
        .collect()
}

#[test]
fn the_workspace_has_the_documented_crates() {
    let ws = workspace();
    for name in [
        "mlcp-audit",
        "mlcp-frame",
        "mlcp-ingest",
        "mlcp-storage",
        "mlcp-plot",
        "mlcp-features",
        "mlcp-sim",
        "mlcp-ce",
        "mlcp-fault",
        "mlcp-model",
        "mlcp-train",
        "mlcp-scan",
        "mlcp-report",
        "mlcp-query",
        "mlcp-eval",
        "mlcp-testkit",
    ] {
        assert!(ws.contains_key(name), "{name} is not in the workspace");
    }
}

#[test]
fn the_model_crate_knows_no_scanning_training_or_evaluation() {
    let ws = workspace();
    let model = &ws["mlcp-model"];
    for banned in [
        "mlcp-scan",
        "mlcp-train",
        "mlcp-eval",
        "mlcp-storage",
        "mlcp-report",
        "mlcp-query",
        "linfa",
        "linfa-trees",
        "linfa-ensemble",
        "linfa-svm",
        "smartcore",
        "candle-core",
        "candle-nn",
    ] {
        assert!(
            !model.deps.contains_key(banned),
            "mlcp-model depends on {banned}"
        );
    }
}

#[test]
fn scanning_knows_no_storage_report_query_training_or_evaluation() {
    let ws = workspace();
    let scan = ours(&ws["mlcp-scan"]);
    for banned in [
        "mlcp-storage",
        "mlcp-report",
        "mlcp-query",
        "mlcp-train",
        "mlcp-eval",
    ] {
        assert!(!scan.contains(banned), "mlcp-scan depends on {banned}");
    }
}

#[test]
fn readers_depend_only_on_the_frame() {
    let ws = workspace();
    let ingest = ours(&ws["mlcp-ingest"]);
    assert_eq!(
        ingest,
        BTreeSet::from(["mlcp-frame"]),
        "mlcp-ingest's crates"
    );
}

#[test]
fn no_library_crate_depends_on_anyhow_or_unconditionally_on_clap() {
    for (name, k) in workspace().iter().filter(|(n, _)| *n != "mlcp-audit") {
        assert!(!k.deps.contains_key("anyhow"), "{name} depends on anyhow");
        if let Some(&optional) = k.deps.get("clap") {
            assert!(optional, "{name} depends on clap without a feature");
        }
    }
}

#[test]
fn the_test_kit_is_only_a_dev_dependency() {
    let ws = workspace();
    for (name, k) in &ws {
        assert!(
            !k.deps.contains_key("mlcp-testkit"),
            "{name} depends on mlcp-testkit outside its tests"
        );
    }
    assert!(
        ws.values().any(|k| k.dev_deps.contains("mlcp-testkit")),
        "no crate's tests use the test kit"
    );
}

/// The top-level module each `.rs` file of `src` belongs to (`lib.rs` and `main.rs` are the root
/// and belong to none).
fn top_modules(src: &Path) -> BTreeMap<String, Vec<PathBuf>> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).expect("read a source folder") {
            let p = e.expect("a folder entry").path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    walk(src, &mut files);
    let mut mods: BTreeMap<String, Vec<PathBuf>> = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(src).expect("under src");
        let first = rel
            .components()
            .next()
            .expect("a component")
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        if first != "lib" && first != "main" {
            mods.entry(first).or_default().push(f);
        }
    }
    mods
}

/// The non-test code of a file: up to its first `#[cfg(test)]` (test modules come last), none
/// for a `tests.rs` or `*_tests.rs` file, without comment lines.
fn code(path: &Path) -> Vec<String> {
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    if name.ends_with("tests.rs") {
        return Vec::new();
    }
    let text = std::fs::read_to_string(path).expect("read a source file");
    text.lines()
        .map(str::trim)
        .take_while(|l| *l != "#[cfg(test)]")
        .filter(|l| !l.starts_with("//"))
        .map(String::from)
        .collect()
}

/// Module names `prefix` is followed by in `line` (`crate::scan::…` → `scan`), where `prefix`
/// starts a path (not inside a longer name such as `mycrate::`).
fn uses_after<'a>(line: &'a str, prefix: &'a str) -> Vec<&'a str> {
    line.match_indices(prefix)
        .filter(|(i, _)| {
            let before = line.as_bytes().get(i.wrapping_sub(1));
            *i == 0 || !before.is_some_and(|b| b.is_ascii_alphanumeric() || *b == b'_')
        })
        .map(|(i, _)| {
            let rest = &line[i + prefix.len()..];
            let end = rest
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(rest.len());
            &rest[..end]
        })
        .collect()
}

/// The module graph of one crate: top-level module → the top-level modules its code uses.
fn module_graph(src: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mods = top_modules(src);
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (m, files) in &mods {
        let edges = g.entry(m.clone()).or_default();
        for f in files {
            // `super::x` in a top-level file names a sibling module.
            let top_level = f.parent() == Some(src);
            for line in code(f) {
                let mut add = |x: &str| {
                    if x != m && mods.contains_key(x) {
                        edges.insert(x.to_string());
                    }
                };
                uses_after(&line, "crate::").into_iter().for_each(&mut add);
                if top_level {
                    uses_after(&line, "super::").into_iter().for_each(&mut add);
                }
            }
        }
    }
    g
}

/// A circle in `g`, if there is one.
fn circle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        v: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(v.to_string(), 1);
        path.push(v.to_string());
        for w in g.get(v).into_iter().flatten() {
            match state.get(w.as_str()).copied().unwrap_or(0) {
                1 => {
                    let from = path.iter().position(|p| p == w).unwrap_or(0);
                    let mut c = path[from..].to_vec();
                    c.push(w.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(w, g, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(v.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for v in g.keys() {
        if state.get(v.as_str()).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(v, g, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn no_crate_has_an_import_circle_between_its_modules() {
    let ws = workspace();
    // The walk sees the modules (scan has a dozen) and their uses (scan's pair uses its events).
    let scan = module_graph(&ws["mlcp-scan"].src);
    assert!(scan.len() > 10, "mlcp-scan's modules: {scan:?}");
    assert!(
        scan["pair"].contains("events"),
        "mlcp-scan's pair: {:?}",
        scan["pair"]
    );
    for (name, k) in &ws {
        if let Some(c) = circle(&module_graph(&k.src)) {
            panic!("{name} has an import circle: {}", c.join(" → "));
        }
    }
}

#[test]
fn the_circle_finder_finds_a_circle() {
    let g: BTreeMap<String, BTreeSet<String>> = [
        ("a", vec!["b"]),
        ("b", vec!["c"]),
        ("c", vec!["a"]),
        ("d", vec![]),
    ]
    .into_iter()
    .map(|(k, v)| (k.into(), v.into_iter().map(String::from).collect()))
    .collect();
    assert_eq!(
        circle(&g),
        Some(vec!["a".into(), "b".into(), "c".into(), "a".into()])
    );
    let line = "use crate::scan::Event; let x = mycrate::frame; crate::road::f()";
    assert_eq!(uses_after(line, "crate::"), ["scan", "road"]);
}
