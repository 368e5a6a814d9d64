//! Rendering experiment results: Markdown and CSV tables (as strings) and the lead-time plot
//! (PNG and SVG via plotters).

use crate::error::EvalError;
use crate::experiments::{HeldOutTypes, LeadPoint, ModelRow, Table1};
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

pub(crate) fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Table I as Markdown.
pub fn table1_markdown(t: &Table1) -> String {
    let mut s = if t.splits > 1 {
        let sets = if t.sets > 1 {
            format!(" over {} generated data sets", t.sets)
        } else {
            String::new()
        };
        format!(
            "# Table I: classifiers on held-out batches (X = {} s)\n\n{} grouped splits{sets} (by batch_id, stratified by label), on average {} training windows (train + calibration parts) and {} test windows each; counts summed over the splits and rates computed from the sums; ROC-AUC and training time are means; notes are the first split's.\n\n",
            t.lead_s, t.splits, t.train_windows, t.test_windows
        )
    } else {
        format!(
            "# Table I: classifiers on held-out batches (X = {} s)\n\n{} training windows (train + calibration parts), {} test windows; split grouped by batch_id, stratified by label.\n\n",
            t.lead_s, t.train_windows, t.test_windows
        )
    };
    if !t.learned_features.is_empty() {
        let _ = writeln!(
            s,
            "The learned models see {} per-step features: {}; the TTC and RSS rules read the whole window.\n",
            t.learned_features.len(),
            t.learned_features.join(", ")
        );
    }
    s.push_str("| classifier | recall | precision | F1 | F1 per split: mean [min, max] | balanced acc. | ROC-AUC | TP | FP | TN | FN | training time (s) | notes |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in &t.rows {
        let m = &r.metrics;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.model,
            num(m.recall),
            num(m.precision),
            num(m.f1),
            spread(&r.f1_splits),
            num(m.balanced_accuracy),
            num(m.roc_auc),
            m.tp,
            m.fp,
            m.tn,
            m.fn_,
            num(r.train_time_s),
            r.note
        );
    }
    for r in t.rows.iter().filter(|r| !r.by_path_type.is_empty()) {
        let _ = write!(
            s,
            "\n{}: misclassified test windows by path type\n\n| path type | test windows | misclassified | share |\n|---|---|---|---|\n",
            r.model
        );
        for e in &r.by_path_type {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} |",
                e.path_type,
                e.windows,
                e.misclassified,
                num(e.misclassified as f64 / e.windows.max(1) as f64)
            );
        }
    }
    s
}

/// `mean [min, max]` of per-split values; the value alone for one split.
fn spread(v: &[f64]) -> String {
    match v {
        [] => "–".into(),
        [x] => num(*x),
        _ => {
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            format!("{} [{}, {}]", num(mean), num(lo), num(hi))
        }
    }
}

/// Model rows as CSV (with a leading lead-time column).
pub fn rows_csv(rows: &[(f64, &ModelRow)]) -> String {
    let mut s = String::from("lead_s,model,recall,precision,f1,balanced_accuracy,roc_auc,tp,fp,tn,fn,train_time_s,note\n");
    for (lead, r) in rows {
        let m = &r.metrics;
        let _ = writeln!(
            s,
            "{lead},{},{},{},{},{},{},{},{},{},{},{},{}",
            csv_field(&r.model),
            m.recall,
            m.precision,
            m.f1,
            m.balanced_accuracy,
            m.roc_auc,
            m.tp,
            m.fp,
            m.tn,
            m.fn_,
            r.train_time_s,
            csv_field(&r.note)
        );
    }
    s
}

/// Lead-time results as Markdown: F1 per model (columns) and lead time (rows).
pub fn lead_time_markdown(points: &[LeadPoint]) -> String {
    let mut s = String::from("# F1 vs lead time (Fig. 7)\n\nEach X: windows end X s before the (potential) collision; same grouped split procedure per X.\n\n");
    let names: Vec<&str> = points
        .first()
        .map(|p| p.rows.iter().map(|r| r.model.as_str()).collect())
        .unwrap_or_default();
    let _ = writeln!(s, "| X (s) | windows | skipped | {} |", names.join(" | "));
    let _ = writeln!(s, "|---|---|---|{}", "---|".repeat(names.len()));
    for p in points {
        let f1s: Vec<String> = p.rows.iter().map(|r| num(r.metrics.f1)).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            p.lead_s,
            p.windows,
            p.skipped,
            f1s.join(" | ")
        );
    }
    s
}

/// Core-vs-other results as Markdown.
pub fn held_out_markdown(title: &str, r: &HeldOutTypes, paper: &str) -> String {
    let m = &r.metrics;
    format!(
        "# {title}\n\nRandom forest trained on {} ({} windows), tested on {} ({} windows).\n\n| misclassified | recall | precision | F1 | TP | FP | TN | FN | training time (s) |\n|---|---|---|---|---|---|---|---|---|\n| {} of {} | {} | {} | {} | {} | {} | {} | {} | {} |\n\nPaper: {paper}\n",
        r.trained_on, r.train_windows, r.tested_on, r.test_windows, r.misclassified, r.test_windows,
        num(m.recall), num(m.precision), num(m.f1), m.tp, m.fp, m.tn, m.fn_, num(r.train_time_s)
    )
}

/// Core-vs-other results as CSV.
pub fn held_out_csv(r: &HeldOutTypes) -> String {
    let m = &r.metrics;
    format!(
        "trained_on,tested_on,train_windows,test_windows,misclassified,recall,precision,f1,tp,fp,tn,fn,train_time_s\n{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
        csv_field(&r.trained_on), csv_field(&r.tested_on), r.train_windows, r.test_windows, r.misclassified,
        m.recall, m.precision, m.f1, m.tp, m.fp, m.tn, m.fn_, r.train_time_s
    )
}

/// Draws F1 vs lead time to `stem.png` and `stem.svg`.
pub fn plot_lead_time(points: &[LeadPoint], stem: &Path) -> Result<(), EvalError> {
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    draw(
        mlcp_plot::bitmap(&png, (960, 600)).into_drawing_area(),
        points,
    )
    .map_err(|what| EvalError::Plot {
        path: png.clone(),
        what,
    })?;
    draw(mlcp_plot::svg(&svg, (960, 600)).into_drawing_area(), points).map_err(|what| {
        EvalError::Plot {
            path: svg.clone(),
            what,
        }
    })?;
    Ok(())
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    points: &[LeadPoint],
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let x_max = points.iter().map(|p| p.lead_s).fold(1.0, f64::max) + 0.5;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "F1 score vs lead time before the collision",
            ("sans-serif", 26),
        )
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(0.5f64..x_max, 0f64..1.05)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("lead time X: window end before the (potential) collision (s)")
        .y_desc("F1 score on held-out batches")
        .axis_desc_style(("sans-serif", 18))
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(e)?;
    let n_models = points.first().map_or(0, |p| p.rows.len());
    let colors = [BLUE, RED, RGBColor(0, 150, 0), MAGENTA, CYAN, BLACK];
    for k in 0..n_models {
        let color = colors[k % colors.len()];
        let name = points[0].rows[k].model.clone();
        let pts: Vec<(f64, f64)> = points
            .iter()
            .filter_map(|p| p.rows.get(k).map(|r| (p.lead_s, r.metrics.f1)))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(3)))
            .map_err(e)?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
            });
        chart
            .draw_series(pts.into_iter().map(|p| Circle::new(p, 5, color.filled())))
            .map_err(e)?;
    }
    draw_legend(
        &mut chart,
        SeriesLabelPosition::MiddleRight,
        Some(("sans-serif", 16)),
    )
    .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_model::Metrics;

    fn row(name: &str, f1_pred: &[bool]) -> ModelRow {
        let y = [1, 0, 1, 0];
        ModelRow::new(
            name,
            Metrics::from_predictions(f1_pred, &y, None),
            f64::NAN,
            "a, \"quoted\" note".into(),
        )
    }

    fn points() -> Vec<LeadPoint> {
        (1..=3)
            .map(|x| LeadPoint {
                lead_s: x as f64,
                windows: 4,
                skipped: 0,
                rows: vec![
                    row("RF", &[true, false, true, false]),
                    row("RSS", &[true, true, false, false]),
                ],
            })
            .collect()
    }

    #[test]
    fn tables_render_every_row_and_quote_csv() {
        let mut t = Table1 {
            lead_s: 1.0,
            sets: 1,
            splits: 1,
            learned_features: Vec::new(),
            train_windows: 8,
            test_windows: 4,
            rows: vec![row("RF", &[true, false, true, false])],
        };
        let md = table1_markdown(&t);
        assert!(
            md.contains("| RF | 1.000 | 1.000 | 1.000 | 1.000 |"),
            "{md}"
        );
        t.splits = 3;
        t.rows[0].f1_splits = vec![0.9, 1.0, 0.95];
        t.learned_features = vec!["rel_x".into(), "rel_y".into()];
        let md = table1_markdown(&t);
        assert!(md.contains("3 grouped splits"), "{md}");
        assert!(
            md.contains("see 2 per-step features: rel_x, rel_y;"),
            "{md}"
        );
        assert!(md.contains("| 1.000 | 0.950 [0.900, 1.000] |"), "{md}");
        assert!(
            md.contains("| – |"),
            "NaN training time shows as a dash: {md}"
        );
        let csv = rows_csv(&[(1.0, &t.rows[0])]);
        assert!(
            csv.lines()
                .nth(1)
                .unwrap()
                .ends_with("\"a, \"\"quoted\"\" note\""),
            "{csv}"
        );
        let lt = lead_time_markdown(&points());
        assert!(lt.contains("| X (s) | windows | skipped | RF | RSS |"));
        assert!(lt.contains("| 3 | 4 | 0 | 1.000 | 0.500 |"), "{lt}");
    }

    #[test]
    fn plot_writes_png_and_svg() {
        let dir = tempfile::tempdir().unwrap();
        plot_lead_time(&points(), &dir.path().join("lt")).unwrap();
        let png = std::fs::read(dir.path().join("lt.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(dir.path().join("lt.svg")).unwrap();
        assert!(svg.contains("F1 score on held-out batches") && svg.contains("RSS"));
    }
}
