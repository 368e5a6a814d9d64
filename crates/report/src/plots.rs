//! The report's fleet plots, each as PNG and SVG: rates with 95 % CI bars per group, an event
//! timeline per log, and the lead-time histogram. [`render`] draws any [`Chart`] to both
//! formats; colours are shared with the event plots ([`ALERT`], [`COLLISION`], …).

use super::metrics::{GroupStats, Report};
use super::stats::Rate;
use super::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

pub const ALERT: RGBColor = RGBColor(230, 140, 0);
pub const COLLISION: RGBColor = RGBColor(200, 30, 30);
pub const EGO: RGBColor = RGBColor(30, 90, 200);
pub const OTHER: RGBColor = RGBColor(200, 30, 30);
pub const SCORE: RGBColor = RGBColor(60, 60, 60);
pub const GRID: RGBColor = RGBColor(215, 215, 215);
pub const FONT: &str = "sans-serif";

/// At most this many groups are drawn in the rate plot (the ones with the most exposure).
pub const MAX_PLOT_GROUPS: usize = 25;
/// At most this many logs are drawn in the timeline (the ones with the most events).
pub const MAX_TIMELINE_LOGS: usize = 30;

pub type DrawResult = Result<(), String>;

/// Something drawable on any plotters backend.
pub trait Chart {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult;
}

/// Turns a plotters error into text.
pub fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// Draws `chart` to `dir/stem.png` and `dir/stem.svg`.
pub fn render<C: Chart>(chart: &C, dir: &Path, stem: &str) -> Result<(), ReportError> {
    let size = chart.size();
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    let fail = |p: &Path, message: String| ReportError::Plot {
        path: p.to_path_buf(),
        message,
    };
    {
        let root = mlcp_plot::bitmap(&png, size).into_drawing_area();
        chart.draw(&root).map_err(|m| fail(&png, m))?;
        root.present().map_err(|e| fail(&png, err(e)))?;
    }
    let root = mlcp_plot::svg(&svg, size).into_drawing_area();
    chart.draw(&root).map_err(|m| fail(&svg, m))?;
    root.present().map_err(|e| fail(&svg, err(e)))?;
    Ok(())
}

/// Shortens a label to `max` characters (keeping its end, where file names are).
pub fn short(s: &str, max: usize) -> String {
    let n = s.chars().count();
    if n <= max {
        return s.to_string();
    }
    let tail: String = s.chars().skip(n - (max - 1)).collect();
    format!("…{tail}")
}

/// An axis label: 1.5M, 250k, 12.5, 0.05.
pub fn compact(v: f64) -> String {
    let a = v.abs();
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if a >= 1e6 {
        format!("{}M", trim(format!("{:.2}", v / 1e6)))
    } else if a >= 1e4 {
        format!("{}k", trim(format!("{:.1}", v / 1e3)))
    } else if a >= 10.0 || a == 0.0 {
        format!("{v:.0}")
    } else {
        trim(format!("{v:.2}"))
    }
}

/// Rates with 95 % CI bars, one row per group (and the fleet first).
pub struct RatePlot<'a> {
    pub rows: Vec<&'a GroupStats>,
    pub units: &'a str,
    pub title: String,
}

impl<'a> RatePlot<'a> {
    pub fn new(report: &'a Report) -> Self {
        let mut groups: Vec<&GroupStats> = report.groups.iter().collect();
        groups.sort_by(|a, b| b.exposure.km.total_cmp(&a.exposure.km));
        let total = groups.len();
        groups.truncate(MAX_PLOT_GROUPS);
        let mut rows = vec![&report.fleet];
        rows.extend(groups);
        let title = if total > MAX_PLOT_GROUPS {
            format!("Rates with 95 % CI ({MAX_PLOT_GROUPS} of {total} groups, most exposure)")
        } else {
            "Rates with 95 % confidence intervals".to_string()
        };
        RatePlot {
            rows,
            units: &report.units,
            title,
        }
    }
}

fn rate_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    rows: &[&GroupStats],
    rate: fn(&GroupStats) -> &Rate,
    desc: &str,
    color: RGBColor,
) -> DrawResult {
    let n = rows.len();
    let xmax = rows
        .iter()
        .filter_map(|g| rate(g).hi)
        .fold(0.0f64, f64::max);
    let xmax = if xmax > 0.0 { xmax * 1.1 } else { 1.0 };
    let names: Vec<String> = rows.iter().map(|g| short(&g.name, 22)).collect();
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(170)
        .build_cartesian_2d(0.0..xmax, -0.5..(n as f64 - 0.5))
        .map_err(err)?;
    let label = |y: &f64| {
        let i = y.round();
        if (y - i).abs() < 1e-6 && i >= 0.0 {
            names.get(n - 1 - i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .disable_y_mesh()
        .light_line_style(GRID.mix(0.5))
        .y_labels(n.max(2) * 2 + 1)
        .y_label_formatter(&label)
        .x_label_formatter(&|x| compact(*x))
        .x_desc(desc)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(err)?;
    for (i, g) in rows.iter().enumerate() {
        let y = (n - 1 - i) as f64;
        let r = rate(g);
        let (Some(v), Some(lo), Some(hi)) = (r.value, r.lo, r.hi) else {
            let note = Text::new(
                "no exposure",
                (0.0, y),
                (FONT, 14).into_font().color(&BLACK),
            );
            chart.draw_series([note]).map_err(err)?;
            continue;
        };
        let s = color.stroke_width(2);
        chart
            .draw_series([
                PathElement::new([(lo, y), (hi, y)], s),
                PathElement::new([(lo, y - 0.2), (lo, y + 0.2)], s),
                PathElement::new([(hi, y - 0.2), (hi, y + 0.2)], s),
            ])
            .map_err(err)?;
        chart
            .draw_series([Circle::new((v, y), 5, color.filled())])
            .map_err(err)?;
    }
    Ok(())
}

impl Chart for RatePlot<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 150 + 34 * self.rows.len() as u32)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(&self.title, (FONT, 22)).map_err(err)?;
        let panels = root.split_evenly((1, 2));
        let u = self.units;
        rate_panel(
            &panels[0],
            &self.rows,
            |g| &g.rates.alerts_per_1k,
            &format!("alerts per 1,000 {u} (dot: rate, bar: 95 % CI)"),
            ALERT,
        )?;
        rate_panel(
            &panels[1],
            &self.rows,
            |g| &g.rates.collisions_per_1m,
            &format!("collisions per million {u} (dot: rate, bar: 95 % CI)"),
            COLLISION,
        )
    }
}

/// One log's events on the timeline: (start, end, is collision).
pub type TimelineRow = (String, Vec<(f64, f64, bool)>);

/// Events over time, one row per log.
pub struct TimelinePlot {
    pub rows: Vec<TimelineRow>,
    pub title: String,
}

impl Chart for TimelinePlot {
    fn size(&self) -> (u32, u32) {
        (1200, 140 + 30 * self.rows.len().max(1) as u32)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        root.fill(&WHITE).map_err(err)?;
        let n = self.rows.len().max(1);
        let tmax = self
            .rows
            .iter()
            .flat_map(|r| r.1.iter().map(|e| e.1))
            .fold(1.0f64, f64::max)
            * 1.05;
        let names: Vec<String> = self.rows.iter().map(|r| short(&r.0, 30)).collect();
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, (FONT, 22))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(240)
            .build_cartesian_2d(0.0..tmax, -0.5..(n as f64 - 0.5))
            .map_err(err)?;
        let label = |y: &f64| {
            let i = y.round();
            if (y - i).abs() < 1e-6 && i >= 0.0 {
                names.get(i as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_y_mesh()
            .light_line_style(GRID.mix(0.5))
            .y_labels(n.max(2) * 2 + 1)
            .y_label_formatter(&label)
            .x_label_formatter(&|x| compact(*x))
            .x_desc(
                "time in log (s); orange: alert (first to last alerting window), red ×: collision",
            )
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 16))
            .draw()
            .map_err(err)?;
        for (i, (_, events)) in self.rows.iter().enumerate() {
            let y = i as f64;
            for &(a, b, collision) in events {
                if collision {
                    chart
                        .draw_series([Cross::new((a, y), 7, COLLISION.stroke_width(3))])
                        .map_err(err)?;
                } else {
                    let b = b.max(a + tmax * 0.003);
                    chart
                        .draw_series([Rectangle::new(
                            [(a, y - 0.25), (b, y + 0.25)],
                            ALERT.mix(0.8).filled(),
                        )])
                        .map_err(err)?;
                }
            }
        }
        Ok(())
    }
}

/// The lead-time histogram of alerted collisions.
pub struct LeadTimePlot<'a> {
    pub report: &'a Report,
}

impl Chart for LeadTimePlot<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 520)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        root.fill(&WHITE).map_err(err)?;
        let s = &self.report.severity;
        let bins = &s.lead_time_histogram;
        let title = format!(
            "Lead time of alerted collisions ({} of {} collisions alerted)",
            s.collisions_alerted, s.collisions
        );
        let (x0, x1) = match (bins.first(), bins.last()) {
            (Some(a), Some(b)) => (a.lo.min(0.0), b.hi.max(1.5)),
            _ => (0.0, 3.0),
        };
        let ymax = bins.iter().map(|b| b.count).max().unwrap_or(0).max(1) as f64 * 1.15;
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 22))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, 0.0..ymax)
            .map_err(err)?;
        chart
            .configure_mesh()
            .light_line_style(GRID.mix(0.5))
            .x_desc("lead time = collision time − alert start (s); dashed: 1 s")
            .y_desc("collisions")
            .y_label_formatter(&|y| {
                if (y - y.round()).abs() < 1e-9 {
                    format!("{y:.0}")
                } else {
                    String::new()
                }
            })
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 16))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(bins.iter().map(|b| {
                Rectangle::new(
                    [(b.lo, 0.0), (b.hi, b.count as f64)],
                    COLLISION.mix(0.7).filled(),
                )
            }))
            .map_err(err)?;
        chart
            .draw_series(bins.iter().map(|b| {
                Rectangle::new([(b.lo, 0.0), (b.hi, b.count as f64)], WHITE.stroke_width(2))
            }))
            .map_err(err)?;
        let dash = (0..20).map(|k| {
            let y = ymax * k as f64 / 20.0;
            PathElement::new([(1.0, y), (1.0, y + ymax / 40.0)], BLACK.stroke_width(2))
        });
        chart.draw_series(dash).map_err(err)?;
        if bins.is_empty() {
            root.draw_text(
                "no alerted collisions",
                &(FONT, 20).into_text_style(root),
                (400, 250),
            )
            .map_err(err)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compact_labels() {
        assert_eq!(compact(2_000_000.0), "2M");
        assert_eq!(compact(1_250_000.0), "1.25M");
        assert_eq!(compact(25_000.0), "25k");
        assert_eq!(compact(2500.0), "2500");
        assert_eq!(compact(0.5), "0.5");
        assert_eq!(compact(0.0), "0");
        assert_eq!(short("abcdefgh", 5), "…efgh");
        assert_eq!(short("abc", 5), "abc");
    }
}
