//! The HTML report in a real browser (headless Chromium, Debian's `chromium`): it renders with
//! every image loaded, every number shown equals the one in report.json, and text from logs
//! (a log named `<script>…</script>.csv`, hostile metadata) cannot add markup or script.
//!
//! The two tests that need the browser are `#[ignore]`d, so `cargo test` shows them as ignored;
//! `.ci/run` installs Chromium and runs them with `cargo test --features lstm --test it report_html:: -- --ignored`,
//! where a missing browser fails them. `MLCP_AUDIT_CHROMIUM` names another browser binary.

use crate::report_common;

use report_common::{json, report_ok, sample_scan, stderr, Workdir};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("MLCP_AUDIT_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.exists())
}

/// The browser. The tests that need it are `#[ignore]`d (so `cargo test` counts them as
/// ignored where there is no browser) and run by `.ci/run` with `--ignored`; asked for, a
/// missing browser fails them.
fn require_chromium() -> PathBuf {
    chromium().unwrap_or_else(|| {
        panic!("no Chromium at /usr/bin/chromium (set MLCP_AUDIT_CHROMIUM): install Debian's `chromium` (.ci/run does)")
    })
}

/// `chromium --headless … --dump-dom file://page` in a fresh profile, at most 120 s.
fn dump_dom(browser: &Path, page: &Path, work: &Workdir) -> String {
    let profile = work.path(&format!(
        "chrome-profile-{}",
        page.file_stem().unwrap().to_string_lossy()
    ));
    let out_file = work.path("dom.html");
    let out = std::fs::File::create(&out_file).unwrap();
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-dev-shm-usage",
            "--virtual-time-budget=10000",
            &format!("--user-data-dir={}", profile.display()),
            "--dump-dom",
        ])
        .arg(format!("file://{}", page.display()))
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(Stdio::null())
        .spawn()
        .expect("start chromium");
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "chromium failed: {status}");
            break;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("chromium did not finish in 120 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    std::fs::read_to_string(&out_file).unwrap()
}

/// A copy of the page without its Content-Security-Policy, plus a script that records, after
/// load, (complete, naturalWidth, naturalHeight) of every image in `<pre id="imgcheck">`.
fn instrumented(html: &str) -> String {
    let start = html
        .find("<meta http-equiv=\"Content-Security-Policy\"")
        .expect("CSP");
    let end = start + html[start..].find('>').unwrap() + 1;
    let script = "<script>window.addEventListener('load',()=>{const r=[...document.images]\
        .map(i=>[i.complete,i.naturalWidth,i.naturalHeight]);const p=document.createElement('pre');\
        p.id='imgcheck';p.textContent=JSON.stringify(r);document.body.appendChild(p);});</script>";
    format!("{}{}", &html[..start], &html[end..]).replace("</body>", &format!("{script}</body>"))
}

/// (JSON pointer, shown text) of every `<span data-json="…">…</span>`.
fn shown_numbers(dom: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = dom;
    while let Some(i) = rest.find("data-json=\"") {
        rest = &rest[i + 11..];
        let q = rest.find('"').unwrap();
        let ptr = rest[..q].to_string();
        let gt = rest.find('>').unwrap();
        let lt = rest.find('<').unwrap();
        out.push((ptr, rest[gt + 1..lt].to_string()));
        rest = &rest[lt..];
    }
    out
}

/// The shown text is the JSON value to the shown precision (4 significant digits, integers in
/// full, em dash for null).
fn agrees(shown: &str, value: &serde_json::Value) -> bool {
    if value.is_null() {
        return shown == "\u{2014}";
    }
    let (Some(v), Ok(s)) = (value.as_f64(), shown.replace(',', "").parse::<f64>()) else {
        return false;
    };
    if v == 0.0 {
        return s == 0.0;
    }
    let mag = v.abs().log10().floor();
    let tol = if mag >= 3.0 {
        0.5
    } else {
        0.5 * 10f64.powf(mag - 3.0).max(1e-12)
    };
    (s - v).abs() <= tol * 1.000_001
}

#[test]
#[ignore = "needs headless Chromium; .ci/run installs it and runs this with --ignored"]
fn html_renders_every_image_and_shows_the_json_numbers() {
    let browser = require_chromium();
    let w = Workdir::new();
    let scan = sample_scan(&w);
    let s = scan.to_str().unwrap();
    report_ok(
        &w,
        &[
            s,
            "--out",
            "rep",
            "--top",
            "2",
            "--group-by",
            "folder",
            "--baseline",
            "3",
        ],
    );
    let html = std::fs::read_to_string(w.path("rep/report.html")).unwrap();
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "no network"
    );
    let n_img = html.matches("<img ").count();
    let report = json(&w.path("rep/report.json"));
    let records = report["worst_events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e.get("pre_crash").is_some())
        .count();
    assert!(records >= 1, "the worst two hold a collision");
    assert_eq!(
        n_img,
        5 + records,
        "rates, timeline, lead time, 2 events, their pre-crash records"
    );
    let page = w.write("check.html", instrumented(&html));
    let dom = dump_dom(&browser, &page, &w);
    let i = dom
        .find("<pre id=\"imgcheck\">")
        .expect("the load script ran");
    let list = &dom[i + 19..i + dom[i..].find("</pre>").unwrap()];
    let imgs: Vec<(bool, u64, u64)> = serde_json::from_str(list).unwrap();
    assert_eq!(imgs.len(), n_img);
    for (k, (complete, width, height)) in imgs.iter().enumerate() {
        assert!(
            *complete && *width >= 800 && *height >= 300,
            "image {k}: {imgs:?}"
        );
    }
    let numbers = shown_numbers(&dom);
    assert!(numbers.len() > 150, "{}", numbers.len());
    for (ptr, shown) in &numbers {
        let value = report
            .pointer(ptr)
            .unwrap_or_else(|| panic!("{ptr} not in report.json"));
        assert!(agrees(shown, value), "{ptr}: HTML {shown} vs JSON {value}");
    }
    for ptr in [
        "/fleet/rates/collisions_per_1m/hi",
        "/fleet/baseline/collisions/value",
        "/groups/3/exposure/hours",
    ] {
        assert!(numbers.iter().any(|(p, _)| p == ptr), "{ptr} not shown");
    }
}

/// A report (in `rep/`) over logs whose names and metadata hold markup; returns its HTML.
fn evil_report(w: &Workdir) -> String {
    let o = w.run(&["-q", "samples", "--out", "logs"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A log at `evil/<script>alert(1)</script>.csv`: the folder ends in `<`, the name starts
    // with `script>` (a file name cannot hold `/`).
    let evil_dir = w.path("evil/<script>alert(1)<");
    std::fs::create_dir_all(&evil_dir).unwrap();
    std::fs::copy(
        w.path("logs/csv/cut_in_collision_9.csv"),
        evil_dir.join("script>.csv"),
    )
    .unwrap();
    std::fs::copy(
        w.path("logs/csv/safe_traffic_9.csv"),
        w.path("evil/<img src=x onerror=alert(2)>.csv"),
    )
    .unwrap();
    w.write("evil/broken'\"&.csv", "t,actor_id,x\n0,0,<b>bold</b>\n");
    w.write(
        "meta.csv",
        "log,vehicle\nscript>.csv,\"<iframe src=javascript:alert(3)></iframe>\"\n",
    );
    let o = w.run(&["-q", "scan", "evil", "--out", "scan"]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    report_ok(
        w,
        &[
            "scan",
            "--out",
            "rep",
            "--top",
            "1",
            "--meta",
            "meta.csv",
            "--group-by",
            "vehicle",
        ],
    );
    std::fs::read_to_string(w.path("rep/report.html")).unwrap()
}

#[test]
fn text_from_logs_cannot_inject_markup_or_script() {
    let w = Workdir::new();
    let html = evil_report(&w);
    for raw in ["<script", "<img src=x", "<iframe", "<b>bold"] {
        assert!(!html.contains(raw), "{raw} reached the page");
    }
    assert!(html.contains("&lt;script&gt;alert(1)&lt;/script&gt;.csv"));
    assert!(html.contains("&lt;iframe src=javascript:alert(3)&gt;"));
    assert!(html.contains("broken&#39;&quot;&amp;.csv"));
    let md = std::fs::read_to_string(w.path("rep/report.md")).unwrap();
    assert!(!md.contains("<script") && md.contains("&lt;script&gt;"));
    // A forged scan folder: markup in the scorer name, the rule and the evidence.
    w.write(
        "forged/logs.csv",
        "log,status,driven_s,distance_km,n_actors\na.csv,ok,60,1.5,3\n",
    );
    w.write(
        "forged/summary.json",
        r#"{"scorer":"<svg onload=alert(4)>","threshold":0.5}"#,
    );
    w.write(
        "forged/events.csv",
        "log,ego_id,other_id,kind,start_t,end_t,at_fault,rule,evidence\n\
         a.csv,0,1,collision,1,1,ego,<u>rule</u>,\"<script>alert(5)</script>\"\n",
    );
    report_ok(&w, &["forged", "--out", "rep2", "--top", "1"]);
    let forged = std::fs::read_to_string(w.path("rep2/report.html")).unwrap();
    for raw in ["<svg", "<script", "<u>"] {
        assert!(!forged.contains(raw), "{raw} reached the page");
    }
    assert!(forged.contains("&lt;script&gt;alert(5)&lt;/script&gt;"));
    assert!(forged.contains("&lt;svg onload=alert(4)&gt;"));
}

#[test]
#[ignore = "needs headless Chromium; .ci/run installs it and runs this with --ignored"]
fn escaped_markup_stays_inert_in_the_browser() {
    let browser = require_chromium();
    let w = Workdir::new();
    let html = evil_report(&w);
    // The browser's own view: no script or frame element, only the report's own images.
    let dom = dump_dom(&browser, &w.path("rep/report.html"), &w);
    assert!(
        !dom.contains("<script") && !dom.contains("<iframe"),
        "{dom}"
    );
    assert_eq!(dom.matches("<img ").count(), html.matches("<img ").count());
    assert!(!dom.contains("src=\"x\""));
}
