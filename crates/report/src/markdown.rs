//! The report as Markdown (`report.md`): the same tables as the HTML page, plots linked as
//! files in `plots/`. Text from logs is escaped ([`super::escape::markdown`]).

use super::escape::{int, markdown as esc, num};
use super::metrics::{GroupStats, Report};
use super::stats::{Rate, Ratio, Summary};
use std::fmt::Write;

fn rate(r: &Rate) -> String {
    match r.value {
        None => num(None),
        Some(_) => format!("{} [{}, {}]", num(r.value), num(r.lo), num(r.hi)),
    }
}

fn ratio(r: &Ratio) -> String {
    match r.value {
        None => num(None),
        Some(_) => format!("{} [{}, {}]", num(r.value), num(r.lo), num(r.hi)),
    }
}

fn group_row(out: &mut String, g: &GroupStats, baseline: bool) {
    let _ = write!(
        out,
        "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} of {} | {} | {} | {} |",
        esc(&g.name),
        int(g.logs.read),
        int(g.logs.failed),
        num(Some(g.exposure.hours)),
        num(Some(g.exposure.distance)),
        int(g.exposure.actors_met),
        int(g.counts.alerts),
        int(g.counts.collisions),
        int(g.counts.at_fault_collisions),
        rate(&g.rates.alerts_per_1k),
        rate(&g.rates.alerts_per_hour),
        int(g.counts.serious_conflicts),
        int(g.counts.graded_alerts),
        rate(&g.rates.serious_conflicts_per_hour),
        rate(&g.rates.collisions_per_1m),
        rate(&g.rates.at_fault_collisions_per_1m),
    );
    if let (true, Some(b)) = (baseline, &g.baseline) {
        let _ = write!(
            out,
            " {} | {} |",
            ratio(&b.collisions),
            ratio(&b.at_fault_collisions)
        );
    }
    out.push('\n');
}

fn summary_row(out: &mut String, label: &str, s: &Summary) {
    let _ = writeln!(
        out,
        "| {label} | {} | {} | {} | {} | {} | {} | {} |",
        s.n,
        num(s.min),
        num(s.p25),
        num(s.median),
        num(s.p75),
        num(s.max),
        num(s.mean)
    );
}

/// The page; `plots` lists the plot files written (relative to the report folder).
pub fn render(r: &Report, title: &str, plots: &[(String, String)]) -> String {
    let mut o = String::new();
    let u = esc(&r.units);
    let _ = writeln!(o, "# {}\n", esc(title));
    let _ = writeln!(
        o,
        "mlcp-audit {}; rates per {u}; intervals: exact Poisson (Garwood) {:.0} % confidence.\n",
        esc(&r.tool_version),
        r.confidence_level * 100.0
    );
    o.push_str(
        "## Scans\n\n| folder | scorer | model | model SHA-256 | model data SHA-256 | threshold |\n|---|---|---|---|---|---|\n",
    );
    for s in &r.scans {
        let sha = s
            .model_data_sha256
            .get(..16)
            .unwrap_or(&s.model_data_sha256);
        let model_sha = s.model_sha256.get(..16).unwrap_or(&s.model_sha256);
        let _ = writeln!(
            o,
            "| {} | {} | {} | `{}` | `{}` | {} |",
            esc(&s.dir),
            esc(&s.scorer),
            esc(&s.model_source),
            esc(model_sha),
            esc(sha),
            num(s.threshold)
        );
    }
    for n in &r.notices {
        let head = if n.kind == "mixed_models" {
            "**MIXED MODEL VERSIONS.**"
        } else {
            "**Note.**"
        };
        let _ = writeln!(o, "\n> {head} {}", esc(&n.message));
    }
    o.push_str("\n## Exposure and rates\n\n");
    if let Some(b) = r.baseline_per_1m {
        let _ = writeln!(
            o,
            "Baseline: {} collisions per million {u}.\n",
            num(Some(b))
        );
    }
    let base = r.baseline_per_1m.is_some();
    let _ = write!(
        o,
        "| group | logs read | logs failed | hours | {u} | actors met | alerts | collisions | ego at fault | alerts / 1,000 {u} [95 % CI] | alerts / h [95 % CI] | serious conflicts (of graded alerts) | serious conflicts / h [95 % CI] | collisions / million {u} [95 % CI] | at-fault collisions / million {u} [95 % CI] |{}\n|{}\n",
        if base { " collision ratio to baseline | at-fault ratio to baseline |" } else { "" },
        "---|".repeat(if base { 17 } else { 15 })
    );
    group_row(&mut o, &r.fleet, base);
    for g in &r.groups {
        group_row(&mut o, g, base);
    }
    let s = &r.severity;
    let _ = writeln!(
        o,
        "\n## Severity\n\n{} collisions, {} preceded by an alert ({} at least 1 s ahead, {} at least 3 s ahead); {} near misses.\n",
        s.collisions, s.collisions_alerted, s.collisions_alerted_1s, s.collisions_alerted_3s, s.near_misses
    );
    o.push_str("| quantity | n | min | 25 % | median | 75 % | max | mean |\n|---|---|---|---|---|---|---|---|\n");
    summary_row(
        &mut o,
        "lead time of alerted collisions (s)",
        &s.lead_time_s,
    );
    summary_row(
        &mut o,
        "closing speed at collision (m/s)",
        &s.closing_speed_mps,
    );
    summary_row(
        &mut o,
        "near misses: smallest gap (m)",
        &s.near_miss_min_gap_m,
    );
    summary_row(
        &mut o,
        "near misses: smallest TTC (s)",
        &s.near_miss_min_ttc_s,
    );
    o.push_str("\n## Fault by rule\n\n| events | rule | ego | other | unclear | total | ego share |\n|---|---|---|---|---|---|---|\n");
    for (what, rows) in [
        ("collisions", &r.fault.collisions),
        ("alerts", &r.fault.alerts),
    ] {
        for row in rows.iter() {
            let _ = writeln!(
                o,
                "| {what} | {} | {} | {} | {} | {} | {} |",
                esc(&row.rule),
                row.ego,
                row.other,
                row.unclear,
                row.total,
                num(row.ego_share)
            );
        }
    }
    o.push_str("\n## Worst events\n\n| rank | log | event | kind | ego | other | start (s) | lead (s) | peak score | closing speed (m/s) | min gap (m) | min TTC (s) | at fault | rule | plot |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for e in &r.worst_events {
        let plot = e
            .plot
            .as_ref()
            .map_or("no trace".to_string(), |p| format!("[plot]({})", esc(p)));
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {plot} |",
            e.rank,
            esc(&e.log),
            e.event,
            esc(&e.kind),
            e.ego_id,
            e.other_id,
            num(Some(e.start_t)),
            num(e.lead_time_s),
            num(e.peak_score),
            num(e.closing_speed_mps),
            num(e.min_gap_m),
            num(e.min_ttc_s),
            esc(&e.at_fault),
            esc(&e.rule)
        );
    }
    for e in &r.worst_events {
        let Some(p) = &e.pre_crash else { continue };
        let _ = writeln!(
            o,
            "\n### Pre-crash record of #{}: {}\n",
            e.rank,
            esc(&p.title)
        );
        let _ = writeln!(o, "Every 0.5 s; {}.\n", esc(&p.legend));
        let _ = writeln!(
            o,
            "| {} |",
            p.columns
                .iter()
                .map(|c| esc(c))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(o, "|{}", "---|".repeat(p.columns.len()));
        for row in &p.rows {
            let _ = writeln!(
                o,
                "| {} |",
                row.iter().map(|c| esc(c)).collect::<Vec<_>>().join(" | ")
            );
        }
        if let Some(plot) = &p.plot {
            let _ = writeln!(o, "\n[plot]({})", esc(plot));
        }
    }
    if !plots.is_empty() {
        o.push_str("\n## Plots\n\n");
        for (caption, file) in plots {
            let _ = writeln!(o, "- [{}]({}) ", esc(caption), esc(file));
        }
    }
    if !r.failed_logs.is_empty() {
        o.push_str("\n## Logs that could not be read\n\n| log | error |\n|---|---|\n");
        for f in &r.failed_logs {
            let _ = writeln!(o, "| {} | {} |", esc(&f.log), esc(&f.error));
        }
    }
    o
}
