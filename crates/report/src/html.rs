//! The report as one self-contained HTML page: inline CSS, PNG plots embedded as base64 data
//! URIs, no script and no network. Every number is in an element whose `data-json` attribute is
//! the JSON pointer of the same number in `report.json` (so a test can check one against the
//! other); all text from logs is escaped ([`super::escape::html`]).

use super::escape::{base64, html as esc, int, num};
use super::metrics::{GroupStats, Report};
use super::stats::{Rate, Ratio, Summary};
use std::fmt::Write;

/// A plot to embed: its caption and PNG bytes.
pub struct Image {
    pub id: String,
    pub caption: String,
    pub png: Vec<u8>,
}

/// The plots of the page.
#[derive(Default)]
pub struct Images {
    pub rates: Option<Image>,
    pub timeline: Option<Image>,
    pub lead_time: Option<Image>,
    /// By worst-event rank.
    pub events: Vec<(usize, Image)>,
    /// The pre-crash records' plots, by worst-event rank.
    pub records: Vec<(usize, Image)>,
}

/// Evidence longer than this is cut in the page (report.json has all of it).
const MAX_EVIDENCE_CHARS: usize = 600;

const CSS: &str = "body{font-family:sans-serif;margin:2em;max-width:1300px;color:#222}\
table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #bbb;padding:3px 7px;\
text-align:right}th{background:#eee}td.t,th.t{text-align:left}.notice{background:#fff3cd;\
border:2px solid #d39e00;padding:0.6em 1em;margin:0.5em 0}.mixed{background:#f8d7da;\
border-color:#c00}img{max-width:100%;border:1px solid #ddd}figure{margin:1em 0}\
.ci{color:#555}code{font-size:90%}";

fn n(ptr: &str, v: Option<f64>) -> String {
    format!("<span data-json=\"{}\">{}</span>", esc(ptr), num(v))
}

fn i(ptr: &str, v: u64) -> String {
    format!("<span data-json=\"{}\">{}</span>", esc(ptr), int(v))
}

fn rate(ptr: &str, r: &Rate) -> String {
    estimate(ptr, r.value, r.lo, r.hi)
}

fn ratio(ptr: &str, r: &Ratio) -> String {
    estimate(ptr, r.value, r.lo, r.hi)
}

/// A value with its confidence interval (only the value when there is none).
fn estimate(ptr: &str, value: Option<f64>, lo: Option<f64>, hi: Option<f64>) -> String {
    let head = n(&format!("{ptr}/value"), value);
    if value.is_none() {
        return head;
    }
    format!(
        "{head} <span class=\"ci\">[{}, {}]</span>",
        n(&format!("{ptr}/lo"), lo),
        n(&format!("{ptr}/hi"), hi)
    )
}

fn img(im: &Image) -> String {
    format!(
        "<figure id=\"{}\"><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure>\n",
        esc(&im.id),
        esc(&im.caption),
        base64(&im.png),
        esc(&im.caption)
    )
}

fn group_row(out: &mut String, p: &str, g: &GroupStats, baseline: bool) {
    let _ = write!(
        out,
        "<tr><td class=\"t\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
         <td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{} ({})</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>",
        esc(&g.name),
        i(&format!("{p}/logs/read"), g.logs.read),
        i(&format!("{p}/logs/failed"), g.logs.failed),
        n(&format!("{p}/exposure/hours"), Some(g.exposure.hours)),
        n(&format!("{p}/exposure/distance"), Some(g.exposure.distance)),
        i(&format!("{p}/exposure/actors_met"), g.exposure.actors_met),
        i(&format!("{p}/counts/alerts"), g.counts.alerts),
        i(&format!("{p}/counts/collisions"), g.counts.collisions),
        i(&format!("{p}/counts/at_fault_collisions"), g.counts.at_fault_collisions),
        rate(&format!("{p}/rates/alerts_per_1k"), &g.rates.alerts_per_1k),
        rate(&format!("{p}/rates/alerts_per_hour"), &g.rates.alerts_per_hour),
        i(&format!("{p}/counts/serious_conflicts"), g.counts.serious_conflicts),
        i(&format!("{p}/counts/graded_alerts"), g.counts.graded_alerts),
        rate(
            &format!("{p}/rates/serious_conflicts_per_hour"),
            &g.rates.serious_conflicts_per_hour
        ),
        rate(&format!("{p}/rates/collisions_per_1m"), &g.rates.collisions_per_1m),
        rate(
            &format!("{p}/rates/at_fault_collisions_per_1m"),
            &g.rates.at_fault_collisions_per_1m
        ),
        if g.rates.collisions_per_1m.upper_bound_only && g.rates.collisions_per_1m.value.is_some() {
            "no collisions: the interval's upper end (3.689 events) is the one-sided 97.5 % upper bound"
        } else if g.rates.collisions_per_1m.value.is_none() {
            "no exposure: rates undefined"
        } else {
            ""
        }
    );
    if let (true, Some(b)) = (baseline, &g.baseline) {
        let _ = write!(
            out,
            "<td>{}</td><td>{}</td>",
            ratio(&format!("{p}/baseline/collisions"), &b.collisions),
            ratio(
                &format!("{p}/baseline/at_fault_collisions"),
                &b.at_fault_collisions
            )
        );
    }
    out.push_str("</tr>\n");
}

fn rates_table(out: &mut String, r: &Report) {
    let u = esc(&r.units);
    let base = r.baseline_per_1m.is_some();
    let _ = writeln!(
        out,
        "<table id=\"rates\"><tr><th class=\"t\">group</th><th>logs read</th><th>logs failed</th>\
         <th>hours</th><th>{u}</th><th>actors met</th><th>alerts</th><th>collisions</th>\
         <th>ego at fault</th><th>alerts / 1,000 {u} [95 % CI]</th><th>alerts / h [95 % CI]</th>\
         <th>serious conflicts (of graded alerts)</th><th>serious conflicts / h [95 % CI]</th>\
         <th>collisions / million {u} [95 % CI]</th><th>at-fault collisions / million {u} [95 % CI]</th>\
         <th>note</th>{}</tr>",
        if base {
            "<th>collision rate ratio to baseline [95 % CI]</th><th>at-fault ratio to baseline [95 % CI]</th>"
        } else {
            ""
        }
    );
    group_row(out, "/fleet", &r.fleet, base);
    for (k, g) in r.groups.iter().enumerate() {
        group_row(out, &format!("/groups/{k}"), g, base);
    }
    out.push_str("</table>\n");
}

fn summary_row(out: &mut String, label: &str, p: &str, s: &Summary) {
    let _ = writeln!(
        out,
        "<tr><td class=\"t\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
        esc(label),
        i(&format!("{p}/n"), s.n as u64),
        n(&format!("{p}/min"), s.min),
        n(&format!("{p}/p25"), s.p25),
        n(&format!("{p}/median"), s.median),
        n(&format!("{p}/p75"), s.p75),
        n(&format!("{p}/max"), s.max),
        n(&format!("{p}/mean"), s.mean)
    );
}

fn severity(out: &mut String, r: &Report) {
    let s = &r.severity;
    let _ = writeln!(
        out,
        "<h2>Severity</h2><p>{} collisions, {} preceded by an alert ({} at least 1 s ahead, {} at least 3 s ahead); {} alerts without a collision (near misses).</p>",
        i("/severity/collisions", s.collisions),
        i("/severity/collisions_alerted", s.collisions_alerted),
        i("/severity/collisions_alerted_1s", s.collisions_alerted_1s),
        i("/severity/collisions_alerted_3s", s.collisions_alerted_3s),
        i("/severity/near_misses", s.near_misses)
    );
    out.push_str("<table id=\"severity\"><tr><th class=\"t\">quantity</th><th>n</th><th>min</th><th>25 %</th><th>median</th><th>75 %</th><th>max</th><th>mean</th></tr>\n");
    summary_row(
        out,
        "lead time of alerted collisions (s)",
        "/severity/lead_time_s",
        &s.lead_time_s,
    );
    summary_row(
        out,
        "closing speed at collision (m/s)",
        "/severity/closing_speed_mps",
        &s.closing_speed_mps,
    );
    summary_row(
        out,
        "near misses: smallest gap (m)",
        "/severity/near_miss_min_gap_m",
        &s.near_miss_min_gap_m,
    );
    summary_row(
        out,
        "near misses: smallest time-to-collision (s)",
        "/severity/near_miss_min_ttc_s",
        &s.near_miss_min_ttc_s,
    );
    out.push_str("</table>\n");
}

fn fault(out: &mut String, r: &Report) {
    out.push_str("<h2>Fault by rule</h2>\n");
    for (what, rows, share, p) in [
        (
            "collisions",
            &r.fault.collisions,
            r.fault.collisions_ego_share,
            "collisions",
        ),
        (
            "alerts",
            &r.fault.alerts,
            r.fault.alerts_ego_share,
            "alerts",
        ),
    ] {
        let _ = write!(
            out,
            "<p>Share of {what} with the ego at fault: {}</p>\n<table><tr><th class=\"t\">rule</th><th>ego</th><th>other</th><th>unclear</th><th>total</th><th>ego share</th></tr>\n",
            n(&format!("/fault/{p}_ego_share"), share)
        );
        for (k, row) in rows.iter().enumerate() {
            let q = format!("/fault/{p}/{k}");
            let _ = writeln!(
                out,
                "<tr><td class=\"t\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                esc(&row.rule),
                i(&format!("{q}/ego"), row.ego),
                i(&format!("{q}/other"), row.other),
                i(&format!("{q}/unclear"), row.unclear),
                i(&format!("{q}/total"), row.total),
                n(&format!("{q}/ego_share"), row.ego_share)
            );
        }
        out.push_str("</table>\n");
    }
}

fn worst(out: &mut String, r: &Report, images: &Images) {
    out.push_str("<h2>Worst events</h2>\n<table id=\"worst\"><tr><th>rank</th><th class=\"t\">log</th><th>event</th><th class=\"t\">kind</th><th>ego</th><th>other</th><th>start (s)</th><th>lead time (s)</th><th>peak score</th><th>closing speed (m/s)</th><th>min gap (m)</th><th>min TTC (s)</th><th class=\"t\">at fault</th><th class=\"t\">rule</th><th class=\"t\">plot</th></tr>\n");
    for (k, e) in r.worst_events.iter().enumerate() {
        let p = format!("/worst_events/{k}");
        let link = if images.events.iter().any(|(rank, _)| *rank == e.rank) {
            format!("<a href=\"#event-{}\">plot</a>", e.rank)
        } else {
            "no trace".into()
        };
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td class=\"t\">{}</td><td>{}</td><td class=\"t\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"t\">{}</td><td class=\"t\">{}</td><td class=\"t\">{}</td></tr>",
            i(&format!("{p}/rank"), e.rank as u64),
            esc(&e.log),
            i(&format!("{p}/event"), e.event),
            esc(&e.kind),
            i(&format!("{p}/ego_id"), e.ego_id),
            i(&format!("{p}/other_id"), e.other_id),
            n(&format!("{p}/start_t"), Some(e.start_t)),
            n(&format!("{p}/lead_time_s"), e.lead_time_s),
            n(&format!("{p}/peak_score"), e.peak_score),
            n(&format!("{p}/closing_speed_mps"), e.closing_speed_mps),
            n(&format!("{p}/min_gap_m"), e.min_gap_m),
            n(&format!("{p}/min_ttc_s"), e.min_ttc_s),
            esc(&e.at_fault),
            esc(&e.rule),
            link
        );
    }
    out.push_str("</table>\n");
    let impacts: Vec<(usize, &crate::severity::Impact)> = r
        .worst_events
        .iter()
        .enumerate()
        .filter_map(|(k, e)| e.impact.as_ref().map(|i| (k, i)))
        .collect();
    if !impacts.is_empty() {
        out.push_str("<h3>The collisions' impacts</h3>\n<p>Speeds just before the contact (at a recorded impact: each vehicle's last sample before it, smoothed from pre-impact samples only) and the change of velocity across it (delta-v, over 0.25 s). The 5 s before each impact: the pre-crash records below, for the logs that could be read again (the notices above name the others).</p>\n<table id=\"impacts\"><tr><th>rank</th><th>ego speed (m/s)</th><th>other speed (m/s)</th><th>relative speed (m/s)</th><th>ego delta-v (m/s)</th><th>other delta-v (m/s)</th><th class=\"t\">recorded impact</th></tr>\n");
        for (k, im) in impacts {
            let p = format!("/worst_events/{k}/impact");
            let _ = writeln!(
                out,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"t\">{}</td></tr>",
                r.worst_events[k].rank,
                n(&format!("{p}/ego_speed_mps"), im.ego_speed_mps),
                n(&format!("{p}/other_speed_mps"), im.other_speed_mps),
                n(&format!("{p}/relative_speed_mps"), im.relative_speed_mps),
                n(&format!("{p}/ego_delta_v_mps"), im.ego_delta_v_mps),
                n(&format!("{p}/other_delta_v_mps"), im.other_delta_v_mps),
                match (im.recorded_impact, im.between_samples) {
                    (true, true) => "yes, between two samples",
                    (true, false) => "yes",
                    _ => "no",
                }
            );
        }
        out.push_str("</table>\n");
    }
    pre_crash(out, r, images);
    out.push_str("<h3>Evidence of the fault rules</h3>\n<table id=\"evidence\"><tr><th>rank</th><th class=\"t\">evidence</th></tr>\n");
    for e in &r.worst_events {
        let ev: String = e.evidence.chars().take(MAX_EVIDENCE_CHARS).collect();
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td class=\"t\"><code>{}</code></td></tr>",
            e.rank,
            esc(&ev)
        );
    }
    out.push_str("</table>\n");
    for (_, im) in &images.events {
        out.push_str(&img(im));
    }
}

/// The worst collisions' pre-crash records (made from their logs), a table and a plot each.
fn pre_crash(out: &mut String, r: &Report, images: &Images) {
    let with: Vec<_> = r
        .worst_events
        .iter()
        .filter_map(|e| e.pre_crash.as_ref().map(|p| (e.rank, p)))
        .collect();
    if with.is_empty() {
        return;
    }
    out.push_str("<h3>Pre-crash records</h3>\n<p>Both vehicles in the 5 s before each impact, modelled on the event data recorder elements of 49 CFR 563, every 0.5 s (every sample in report.json and in <code>mlcp-audit query LOG --event N --json</code>): conditioned | recorded.</p>\n");
    for (rank, p) in with {
        let _ = writeln!(
            out,
            "<h4 id=\"precrash-{rank}\">#{rank}: {}</h4>\n<p>{}.</p>\n<table id=\"precrash-table-{rank}\"><tr>{}</tr>",
            esc(&p.title),
            esc(&p.legend),
            p.columns
                .iter()
                .map(|c| format!("<th>{}</th>", esc(c)))
                .collect::<String>()
        );
        for row in &p.rows {
            let _ = writeln!(
                out,
                "<tr>{}</tr>",
                row.iter()
                    .map(|c| format!("<td>{}</td>", esc(c)))
                    .collect::<String>()
            );
        }
        out.push_str("</table>\n");
        if let Some((_, im)) = images.records.iter().find(|(k, _)| *k == rank) {
            out.push_str(&img(im));
        }
    }
}

fn header(out: &mut String, r: &Report, title: &str) {
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; style-src 'unsafe-inline'\">\
         <title>{t}</title><style>{CSS}</style></head><body>\n<h1>{t}</h1>\n\
         <p>mlcp-audit {v}; rates per {u}; intervals: exact Poisson (Garwood) {lvl} % confidence.</p>\n",
        t = esc(title),
        v = esc(&r.tool_version),
        u = esc(&r.units),
        lvl = (r.confidence_level * 100.0).round()
    );
    out.push_str("<h2>Scans</h2><table id=\"scans\"><tr><th class=\"t\">folder</th><th class=\"t\">scorer</th><th class=\"t\">model</th><th class=\"t\">model SHA-256</th><th class=\"t\">model data SHA-256</th><th>threshold</th></tr>\n");
    for (k, s) in r.scans.iter().enumerate() {
        let _ = writeln!(
            out,
            "<tr><td class=\"t\">{}</td><td class=\"t\">{}</td><td class=\"t\">{}</td><td class=\"t\"><code>{}</code></td><td class=\"t\"><code>{}</code></td><td>{}</td></tr>",
            esc(&s.dir),
            esc(&s.scorer),
            esc(&s.model_source),
            esc(s.model_sha256.get(..16).unwrap_or(&s.model_sha256)),
            esc(s.model_data_sha256.get(..16).unwrap_or(&s.model_data_sha256)),
            n(&format!("/scans/{k}/threshold"), s.threshold)
        );
    }
    out.push_str("</table>\n");
    for no in &r.notices {
        let class = if no.kind == "mixed_models" {
            "notice mixed"
        } else {
            "notice"
        };
        let _ = writeln!(
            out,
            "<div class=\"{class}\" data-notice=\"{}\"><strong>{}</strong> {}</div>",
            esc(&no.kind),
            if no.kind == "mixed_models" {
                "MIXED MODEL VERSIONS."
            } else {
                "Note."
            },
            esc(&no.message)
        );
    }
}

/// The page.
pub fn render(r: &Report, images: &Images, title: &str) -> String {
    let mut out = String::with_capacity(1 << 16);
    header(&mut out, r, title);
    out.push_str("<h2>Exposure and rates</h2>\n");
    if let Some(b) = r.baseline_per_1m {
        let _ = writeln!(
            out,
            "<p>Baseline: {} collisions per million {}.</p>",
            n("/baseline_per_1m", Some(b)),
            esc(&r.units)
        );
    }
    if let Some(g) = &r.group_by {
        let _ = writeln!(out, "<p>Grouped by <code>{}</code>.</p>", esc(g));
    }
    rates_table(&mut out, r);
    for im in [&images.rates, &images.timeline].into_iter().flatten() {
        out.push_str(&img(im));
    }
    severity(&mut out, r);
    if let Some(im) = &images.lead_time {
        out.push_str(&img(im));
    }
    fault(&mut out, r);
    worst(&mut out, r, images);
    if !r.failed_logs.is_empty() {
        out.push_str("<h2>Logs that could not be read</h2><table id=\"failed\"><tr><th class=\"t\">log</th><th class=\"t\">error</th></tr>\n");
        for f in &r.failed_logs {
            let _ = writeln!(
                out,
                "<tr><td class=\"t\">{}</td><td class=\"t\">{}</td></tr>",
                esc(&f.log),
                esc(&f.error)
            );
        }
        out.push_str("</table>\n");
    }
    out.push_str("</body></html>\n");
    out
}
