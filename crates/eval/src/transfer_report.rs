//! Rendering the transfer experiment: Markdown and CSV (as strings) and the curve of recall
//! ≥ 1 s against near misses alerted over thresholds (PNG and SVG via plotters).

use crate::error::EvalError;
use crate::transfer::{CurvePoint, CurveScorer, ScorerResult, Transfer};
use mlcp_plot::draw_legend;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::fmt::Write;
use std::path::Path;

fn num(v: f64) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        format!("{v:.3}")
    }
}

fn frac(a: usize, b: usize) -> String {
    if b == 0 {
        "–".into()
    } else {
        format!("{:.3} ({a}/{b})", a as f64 / b as f64)
    }
}

fn side_by_side_rows(s: &mut String, results: &[ScorerResult]) {
    s.push_str("| scorer | threshold | family | collisions | detected | recall ≥ 1 s | recall ≥ 3 s | near misses alerted | of them: serious conflict / none |\n|---|---|---|---|---|---|---|---|---|\n");
    for r in results {
        for f in &r.families {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} / {} |",
                r.scorer,
                num(r.threshold),
                f.family,
                f.collisions,
                f.detected,
                frac(f.alerted_1s, f.collisions),
                frac(f.alerted_3s, f.collisions),
                frac(f.near_misses_alerted, f.near_misses),
                f.near_misses_alerted_serious,
                f.near_misses_alerted_no_conflict,
            );
        }
    }
    s.push_str(
        "\n| scorer | ordinary logs | hours | alerts | false alerts / h |\n|---|---|---|---|---|\n",
    );
    for r in results {
        let _ = writeln!(
            s,
            "| {} | {} | {:.3} | {} | {} |",
            r.scorer,
            r.ordinary_logs,
            r.ordinary_hours,
            r.ordinary_alerts,
            num(r.false_alerts_per_hour)
        );
    }
}

/// 95 % intervals of each scorer's recall ≥ 1 s (Wilson) and false alerts per hour (Garwood),
/// then the paired comparison on the same collisions.
fn uncertainty(s: &mut String, t: &Transfer) {
    let iv = |x: [f64; 2]| format!("[{:.3}, {:.3}]", x[0], x[1]);
    let mut parts = Vec::new();
    for r in &t.side_by_side {
        let a = r.all();
        let recall = if a.collisions > 0 {
            let w = mlcp_ce::estimate::wilson(a.alerted_1s as u64, a.collisions as u64);
            format!("recall ≥ 1 s {} {}", num(a.recall_1s), iv(w))
        } else {
            "no collision".into()
        };
        let fa = if r.ordinary_hours > 0.0 {
            let (lo, hi) = mlcp_report::stats::garwood(r.ordinary_alerts as u64, 0.95);
            format!(
                "false alerts / h {} {}",
                num(r.false_alerts_per_hour),
                iv([lo / r.ordinary_hours, hi / r.ordinary_hours])
            )
        } else {
            "no ordinary traffic".into()
        };
        parts.push(format!("{}: {recall}, {fa}", r.scorer));
    }
    let _ = writeln!(
        s,
        "\n95 % intervals (recall: Wilson; false alerts: Garwood, exact Poisson): {}.",
        parts.join("; ")
    );
    if let Some(p) = &t.paired {
        let _ = writeln!(
            s,
            "\nPaired on the same {} collisions (alerted ≥ 1 s ahead): both {}, {} only {}, the TTC rule only {}, neither {}; exact two-sided McNemar p = {:.3}.",
            p.collisions,
            p.both,
            t.side_by_side.first().map_or("the MLCP", |r| r.scorer.as_str()),
            p.mlcp_only,
            p.ttc_only,
            p.neither,
            p.p_value
        );
    }
}

/// The experiment as Markdown.
pub fn markdown(t: &Transfer) -> String {
    let mut s = format!(
        "# Transfer: a bundled-simulator model on the SUMO corpus\n\n{} logs of the `{}` part, read from {}; model: {}. Scored with `scan` (the library's scan path). A collision counts as alerted ≥ X s when the scan found it within 0.2 s of the truth's contact time and an alert of the same pair started ≥ X s before it.\n\n",
        t.n_logs, t.part, t.format, t.model
    );
    if let Some(union) = t.side_by_side.first().filter(|r| r.scorer.contains('|')) {
        let _ = writeln!(
            s,
            "The MLCP scorer here is the union `{}` (the card's alert policy, or `--or-ttc`): its rows and the sweep's MLCP points count an alert of either; the sweep moves the model's threshold.\n",
            union.scorer
        );
    }
    side_by_side_rows(&mut s, &t.side_by_side);
    uncertainty(&mut s, t);
    if t.ttc_recall_1s.is_nan() {
        // No collision in the corpus: there is no recall to compare.
        s.push_str("\nThe corpus has no collision: only false alerts are measured.\n\n");
    } else {
        let _ = writeln!(
            s,
            "\nAt the TTC rule's near-miss rate, the best MLCP recall ≥ 1 s on the curve is {} (TTC rule: {}).\n",
            num(t.mlcp_recall_at_ttc_near_miss_rate),
            num(t.ttc_recall_1s)
        );
    }
    s.push_str("## Sweep (all families)\n\n| scorer | threshold | recall ≥ 1 s | recall ≥ 3 s | near misses alerted | false alerts / h |\n|---|---|---|---|---|---|\n");
    for p in &t.curve {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            scorer_name(p.scorer),
            num(p.threshold),
            num(p.recall_1s),
            num(p.recall_3s),
            frac(p.near_misses_alerted, p.near_misses),
            num(p.false_alerts_per_hour)
        );
    }
    s
}

fn scorer_name(s: CurveScorer) -> &'static str {
    match s {
        CurveScorer::Mlcp => "MLCP (alert threshold)",
        CurveScorer::Ttc => "TTC rule (horizon, s)",
    }
}

/// Per scorer and family, as CSV.
pub fn families_csv(t: &Transfer) -> String {
    let mut s = String::from("scorer,threshold,family,collisions,detected,alerted_1s,alerted_3s,recall_1s,recall_3s,near_misses,near_misses_alerted,ordinary_hours,ordinary_alerts,false_alerts_per_hour,near_misses_alerted_serious,near_misses_alerted_no_conflict\n");
    for r in &t.side_by_side {
        for f in &r.families {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                crate::report::csv_field(&r.scorer),
                r.threshold,
                f.family,
                f.collisions,
                f.detected,
                f.alerted_1s,
                f.alerted_3s,
                f.recall_1s,
                f.recall_3s,
                f.near_misses,
                f.near_misses_alerted,
                r.ordinary_hours,
                r.ordinary_alerts,
                r.false_alerts_per_hour,
                f.near_misses_alerted_serious,
                f.near_misses_alerted_no_conflict
            );
        }
    }
    s
}

/// The sweep, as CSV.
pub fn curve_csv(points: &[CurvePoint]) -> String {
    let mut s = String::from(
        "scorer,threshold,recall_1s,recall_3s,near_misses_alerted,near_misses,false_alerts_per_hour\n",
    );
    for p in points {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{}",
            match p.scorer {
                CurveScorer::Mlcp => "mlcp",
                CurveScorer::Ttc => "ttc",
            },
            p.threshold,
            p.recall_1s,
            p.recall_3s,
            p.near_misses_alerted,
            p.near_misses,
            p.false_alerts_per_hour
        );
    }
    s
}

/// Writes `stem.png` and `stem.svg`.
pub fn plot_curve(t: &Transfer, stem: &Path) -> Result<(), EvalError> {
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    draw(mlcp_plot::bitmap(&png, (960, 640)).into_drawing_area(), t).map_err(|what| {
        EvalError::Plot {
            path: png.clone(),
            what,
        }
    })?;
    draw(mlcp_plot::svg(&svg, (960, 640)).into_drawing_area(), t).map_err(|what| {
        EvalError::Plot {
            path: svg.clone(),
            what,
        }
    })?;
    Ok(())
}

fn xy(p: &CurvePoint) -> Option<(f64, f64)> {
    let x = p.near_misses_alerted as f64 / p.near_misses.max(1) as f64;
    p.recall_1s.is_finite().then_some((x, p.recall_1s))
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, t: &Transfer) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    if !t.curve.iter().any(|p| xy(p).is_some()) {
        return draw_false_alerts(root, t);
    }
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "SUMO corpus ({} part): recall vs near misses alerted",
                t.part
            ),
            ("sans-serif", 24),
        )
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.02f64..1.02, -0.02f64..1.02)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("share of near misses alerted")
        .y_desc("collisions alerted >= 1 s ahead")
        .axis_desc_style(("sans-serif", 18))
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(e)?;
    for (scorer, color) in [(CurveScorer::Mlcp, BLUE), (CurveScorer::Ttc, RED)] {
        let mut pts: Vec<(f64, f64, f64)> = t
            .curve
            .iter()
            .filter(|p| p.scorer == scorer)
            .filter_map(|p| xy(p).map(|(x, y)| (x, y, p.threshold)))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        let line: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.1)).collect();
        chart
            .draw_series(LineSeries::new(line.clone(), color.stroke_width(3)))
            .map_err(e)?
            .label(scorer_name(scorer))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
            });
        chart
            .draw_series(line.into_iter().map(|p| Circle::new(p, 4, color.filled())))
            .map_err(e)?;
    }
    // The operating points of the side-by-side table.
    for (r, color) in t.side_by_side.iter().zip([BLUE, RED]) {
        let a = r.all();
        let p = (a.near_miss_rate(), a.recall_1s);
        if p.0.is_finite() && p.1.is_finite() {
            chart
                .draw_series(std::iter::once(Cross::new(p, 10, color.stroke_width(3))))
                .map_err(e)?;
        }
    }
    draw_legend(
        &mut chart,
        SeriesLabelPosition::LowerRight,
        Some(("sans-serif", 16)),
    )
    .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

/// For a corpus without collisions (ordinary traffic only), where recall is undefined: false
/// alerts per hour against the MLCP's threshold (left) and the TTC rule's horizon (right).
fn draw_false_alerts<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    t: &Transfer,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let hours = t.side_by_side.first().map_or(0.0, |r| r.ordinary_hours);
    let root = root
        .titled(
            &format!(
                "SUMO corpus ({} part, {:.1} h of ordinary traffic): false alerts per hour",
                t.part, hours
            ),
            ("sans-serif", 24),
        )
        .map_err(e)?;
    let panels = root.split_evenly((1, 2));
    for (area, (scorer, color, x_desc)) in panels.iter().zip([
        (CurveScorer::Mlcp, BLUE, "MLCP alert threshold"),
        (CurveScorer::Ttc, RED, "TTC rule horizon (s)"),
    ]) {
        let pts: Vec<(f64, f64)> = t
            .curve
            .iter()
            .filter(|p| p.scorer == scorer && p.false_alerts_per_hour.is_finite())
            .map(|p| (p.threshold, p.false_alerts_per_hour))
            .collect();
        let (x0, x1) = pts
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
        // Log scale from a tenth of an alert per hour (0 drawn there).
        let y1 = pts.iter().map(|p| p.1).fold(1.0, f64::max) * 1.5;
        let floor = 0.1;
        let mut chart = ChartBuilder::on(area)
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, (floor..y1).log_scale())
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc("false alerts / h (0 drawn at 0.1)")
            .axis_desc_style(("sans-serif", 18))
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(e)?;
        let line: Vec<(f64, f64)> = pts.iter().map(|&(x, y)| (x, y.max(floor))).collect();
        chart
            .draw_series(LineSeries::new(line.clone(), color.stroke_width(3)))
            .map_err(e)?;
        chart
            .draw_series(line.into_iter().map(|p| Circle::new(p, 4, color.filled())))
            .map_err(e)?;
        // The side-by-side table's operating point.
        let side = t.side_by_side.iter().find(|r| match scorer {
            CurveScorer::Mlcp => r.scorer.starts_with("mlcp"),
            CurveScorer::Ttc => !r.scorer.starts_with("mlcp"),
        });
        if let Some(r) = side.filter(|r| r.false_alerts_per_hour.is_finite()) {
            let p = (r.threshold, r.false_alerts_per_hour.max(floor));
            chart
                .draw_series(std::iter::once(Cross::new(p, 10, color.stroke_width(3))))
                .map_err(e)?;
        }
    }
    root.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transfer::FamilyRow;

    fn result(name: &str, alerted: usize) -> ScorerResult {
        ScorerResult {
            scorer: name.into(),
            threshold: 0.5,
            families: vec![FamilyRow {
                family: "all".into(),
                collisions: 4,
                detected: 4,
                alerted_1s: alerted,
                alerted_3s: 0,
                recall_1s: alerted as f64 / 4.0,
                recall_3s: 0.0,
                near_misses: 2,
                near_misses_alerted: 1,
                near_misses_alerted_serious: 1,
                near_misses_alerted_no_conflict: 0,
            }],
            ordinary_logs: 1,
            ordinary_hours: 0.5,
            ordinary_alerts: 1,
            false_alerts_per_hour: 2.0,
            alerted_1s_logs: (0..alerted).collect(),
        }
    }

    #[test]
    fn renders_tables_csv_and_plots() {
        let t = Transfer {
            part: "reported".into(),
            format: "csv".into(),
            n_logs: 7,
            model: "m".into(),
            side_by_side: vec![result("mlcp", 1), result("ttc<2.5s", 3)],
            curve: vec![CurvePoint {
                scorer: CurveScorer::Ttc,
                threshold: 2.5,
                recall_1s: 0.75,
                recall_3s: 0.0,
                near_misses_alerted: 1,
                near_misses: 2,
                false_alerts_per_hour: 2.0,
            }],
            mlcp_recall_at_ttc_near_miss_rate: 0.25,
            ttc_recall_1s: 0.75,
            paired: Some(crate::transfer::Paired::new(4, &[0], &[0, 1, 2])),
        };
        let md = markdown(&t);
        assert!(
            md.contains("| mlcp | 0.500 | all | 4 | 4 | 0.250 (1/4) | 0.000 (0/4) | 0.500 (1/2) |"),
            "{md}"
        );
        assert!(md.contains("| ttc<2.5s | 1 | 0.500 | 1 | 2.000 |"), "{md}");
        assert!(
            md.contains("best MLCP recall ≥ 1 s on the curve is"),
            "{md}"
        );
        // Wilson for 1 of 4 and Garwood for 1 alert in 0.5 h (0.025–5.572 events).
        assert!(
            md.contains("mlcp: recall ≥ 1 s 0.250 [0.046, 0.699]"),
            "{md}"
        );
        assert!(
            md.contains("false alerts / h 2.000 [0.051, 11.143]"),
            "{md}"
        );
        assert!(
            md.contains("both 1, mlcp only 0, the TTC rule only 2, neither 1; exact two-sided McNemar p = 0.500"),
            "{md}"
        );
        assert!(families_csv(&t)
            .lines()
            .nth(2)
            .unwrap()
            .starts_with("ttc<2.5s,0.5,all,4,4,3,0,0.75,0,2,1,"));
        assert_eq!(
            curve_csv(&t.curve).lines().nth(1),
            Some("ttc,2.5,0.75,0,1,2,2")
        );
        let dir = std::env::temp_dir().join(format!("transfer_plot_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        plot_curve(&t, &dir.join("curve")).unwrap();
        assert!(std::fs::metadata(dir.join("curve.png")).unwrap().len() > 1000);
        assert!(std::fs::read_to_string(dir.join("curve.svg"))
            .unwrap()
            .contains("<svg"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Without collisions (an ordinary-traffic corpus) the plot shows false alerts per hour
    /// against each scorer's threshold, not an empty recall chart.
    #[test]
    fn an_ordinary_only_corpus_plots_false_alerts_per_hour() {
        let point = |scorer, threshold, fa| CurvePoint {
            scorer,
            threshold,
            recall_1s: f64::NAN,
            recall_3s: f64::NAN,
            near_misses_alerted: 0,
            near_misses: 0,
            false_alerts_per_hour: fa,
        };
        let t = Transfer {
            part: "validation".into(),
            format: "mcap".into(),
            n_logs: 3,
            model: "m".into(),
            side_by_side: vec![result("mlcp", 0), result("ttc<2.5s", 0)],
            curve: vec![
                point(CurveScorer::Mlcp, 0.2, 19.7),
                point(CurveScorer::Mlcp, 0.4, 2.3),
                point(CurveScorer::Mlcp, 0.6, 0.0),
                point(CurveScorer::Ttc, 2.0, 1.0),
                point(CurveScorer::Ttc, 2.5, 3.3),
            ],
            mlcp_recall_at_ttc_near_miss_rate: f64::NAN,
            ttc_recall_1s: f64::NAN,
            paired: None,
        };
        let dir = std::env::temp_dir().join(format!("transfer_fa_plot_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        plot_curve(&t, &dir.join("curve")).unwrap();
        assert!(std::fs::metadata(dir.join("curve.png")).unwrap().len() > 1000);
        let svg = std::fs::read_to_string(dir.join("curve.svg")).unwrap();
        assert!(
            svg.contains("false alerts per hour"),
            "the false-alert panels"
        );
        assert!(svg.contains("TTC rule horizon"));
        assert!(!svg.contains("recall vs near misses"));
        std::fs::remove_dir_all(&dir).unwrap();
        let md = markdown(&t);
        assert!(md.contains("no collision: only false alerts"), "{md}");
        assert!(!md.contains("best MLCP recall"), "{md}");
    }
}
