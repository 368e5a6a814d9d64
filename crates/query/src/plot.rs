//! The query plot (PNG or SVG by the file's extension): the MLCP score, the gap and the
//! time-to-collision over time, stacked above a bird's-eye view of the trajectories on the lane
//! grid in the ego's road frame ([`mlcp_features::road::RoadFrame`]: along the road × across it from the
//! ego's lane, so a car in the next lane on a curve is drawn in the next lane; lane lines dashed
//! at the lane width, boxes at the moment).

use super::report::QueryReport;
use super::timeline::TTC_HORIZON_S;
use mlcp_plot::draw_legend;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use thiserror::Error;

/// Why a plot could not be written.
#[derive(Debug, Error)]
pub enum PlotError {
    #[error("--plot {}: the file name must end in .png or .svg", path.display())]
    Extension { path: std::path::PathBuf },
    #[error("--plot {}: {message}", path.display())]
    Draw {
        path: std::path::PathBuf,
        message: String,
    },
}

const SIZE: (u32, u32) = (1200, 1150);
const FOCUS: RGBColor = RGBColor(200, 30, 30);
const GREY: RGBColor = RGBColor(150, 150, 150);

/// Writes the plot to `path` (`.png` or `.svg`).
pub fn write_plot(report: &QueryReport, path: &Path) -> Result<(), PlotError> {
    write_with(path, SIZE, |a| draw(a, report), |a| draw(a, report))
}

/// Draws a figure of `size` into `path` by its extension: `png` with `bitmap`, `svg` with
/// `svg` (the same drawing, one per backend type).
fn write_with(
    path: &Path,
    size: (u32, u32),
    bitmap: impl FnOnce(DrawingArea<BitMapBackend, Shift>) -> Res,
    svg: impl FnOnce(DrawingArea<SVGBackend, Shift>) -> Res,
) -> Result<(), PlotError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let res = match ext.as_deref() {
        Some("png") => bitmap(mlcp_plot::bitmap(path, size).into_drawing_area()),
        Some("svg") => svg(mlcp_plot::svg(path, size).into_drawing_area()),
        _ => {
            return Err(PlotError::Extension {
                path: path.to_path_buf(),
            })
        }
    };
    res.map_err(|message| PlotError::Draw {
        path: path.to_path_buf(),
        message,
    })
}

type Res = Result<(), String>;

/// Dark, distinct colours for the other actors (the focus actor is red, the ego black).
const OTHERS: [RGBColor; 6] = [
    RGBColor(31, 90, 180),
    RGBColor(20, 140, 60),
    RGBColor(130, 60, 170),
    RGBColor(170, 110, 20),
    RGBColor(0, 140, 150),
    RGBColor(120, 120, 120),
];

fn color_of(rep: &QueryReport, id: u64, i: usize) -> RGBColor {
    if Some(id) == rep.focus_id {
        FOCUS
    } else {
        OTHERS[i % OTHERS.len()]
    }
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, rep: &QueryReport) -> Res {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let title = format!(
        "{} — ego {}, t = {:.2} s{}",
        rep.log,
        rep.ego_id,
        rep.moment.t,
        rep.focus_id
            .map(|f| format!(", actor {f} in red"))
            .unwrap_or_default()
    );
    let root = root.titled(&title, ("sans-serif", 22)).map_err(e)?;
    let (top, bottom) = root.split_vertically(620);
    let panels = top.split_evenly((3, 1));
    score_panel(&panels[0], rep)?;
    series_panel(&panels[1], rep, "gap between boxes (m)", |r| Some(r.gap_m))?;
    series_panel(&panels[2], rep, "time to collision (s, capped 10)", |r| {
        Some(r.ttc_s.unwrap_or(TTC_HORIZON_S).min(TTC_HORIZON_S))
    })?;
    birds_eye(&bottom, rep)?;
    root.present().map_err(e)
}

fn time_range(rep: &QueryReport) -> (f64, f64) {
    let (a, b) = (rep.window.start_t, rep.window.end_t);
    if b > a {
        (a, b)
    } else {
        (a - 0.5, a + 0.5)
    }
}

/// Vertical markers: the alert start (orange) and the collision (black).
fn markers(rep: &QueryReport) -> Vec<(f64, RGBColor, &'static str)> {
    let mut m = Vec::new();
    if let Some(a) = &rep.alert {
        m.push((a.start_t, RGBColor(230, 140, 0), "alert fired"));
    }
    if let Some(c) = &rep.collision {
        m.push((c.t, BLACK, "collision"));
    }
    m
}

fn score_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, rep: &QueryReport) -> Res {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let (t0, t1) = time_range(rep);
    let mut chart = ChartBuilder::on(area)
        .margin(8)
        .x_label_area_size(28)
        .y_label_area_size(60)
        .build_cartesian_2d(t0..t1, 0f64..1.05)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc("MLCP score")
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(e)?;
    let thr = rep.threshold.min(1.0);
    chart
        .draw_series(DashedLineSeries::new(
            [(t0, thr), (t1, thr)],
            6,
            4,
            BLACK.stroke_width(1),
        ))
        .map_err(e)?
        .label(format!("alert threshold {thr:.2}"))
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK));
    for (i, a) in rep.actors.iter().enumerate() {
        let pts: Vec<(f64, f64)> = a
            .rows
            .iter()
            .filter_map(|r| r.score.map(|s| (r.t, s)))
            .collect();
        let c = color_of(rep, a.actor_id, i);
        let w = if Some(a.actor_id) == rep.focus_id {
            3
        } else {
            1
        };
        chart
            .draw_series(LineSeries::new(pts.clone(), c.stroke_width(w)))
            .map_err(e)?
            .label(format!("actor {}", a.actor_id))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(w)));
        chart
            .draw_series(pts.into_iter().map(|p| Circle::new(p, 2, c.filled())))
            .map_err(e)?;
    }
    for (t, c, what) in markers(rep) {
        chart
            .draw_series(LineSeries::new([(t, 0.0), (t, 1.05)], c.stroke_width(2)))
            .map_err(e)?
            .label(format!("{what} {t:.2} s"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, None).map_err(e)
}

fn series_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    rep: &QueryReport,
    label: &str,
    f: impl Fn(&super::report::ActorRow) -> Option<f64>,
) -> Res {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let (t0, t1) = time_range(rep);
    let hi = rep
        .actors
        .iter()
        .flat_map(|a| a.rows.iter().filter_map(&f))
        .fold(1.0f64, f64::max)
        .min(60.0);
    let mut chart = ChartBuilder::on(area)
        .margin(8)
        .x_label_area_size(28)
        .y_label_area_size(60)
        .build_cartesian_2d(t0..t1, 0f64..hi * 1.05)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(label)
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(e)?;
    for (i, a) in rep.actors.iter().enumerate() {
        let pts: Vec<(f64, f64)> = a
            .rows
            .iter()
            .filter_map(|r| f(r).map(|v| (r.t, v.min(hi))))
            .collect();
        let c = color_of(rep, a.actor_id, i);
        let w = if Some(a.actor_id) == rep.focus_id {
            3
        } else {
            1
        };
        chart
            .draw_series(LineSeries::new(pts, c.stroke_width(w)))
            .map_err(e)?;
    }
    for (t, c, _) in markers(rep) {
        chart
            .draw_series(LineSeries::new(
                [(t, 0.0), (t, hi * 1.05)],
                c.stroke_width(2),
            ))
            .map_err(e)?;
    }
    Ok(())
}

/// One actor's id, (s, d) path over the window, and box size.
type Path2 = (u64, Vec<(f64, f64)>, (f64, f64));

/// Everyone's (s, d) path over the window.
fn paths(rep: &QueryReport) -> Vec<Path2> {
    let mut out = vec![(
        rep.ego_id,
        rep.ego.rows.iter().map(|p| (p.s_m, p.d_m)).collect(),
        (rep.ego.length_m, rep.ego.width_m),
    )];
    for a in &rep.actors {
        out.push((
            a.actor_id,
            a.rows.iter().map(|p| (p.s_m, p.d_m)).collect(),
            (a.length_m, a.width_m),
        ));
    }
    out
}

fn birds_eye<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, rep: &QueryReport) -> Res {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let all = paths(rep);
    let pts = all.iter().flat_map(|p| p.1.iter().copied());
    let (s0, s1, d0, d1) = pts.fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), (s, y)| (a.min(s), b.max(s), c.min(y), d.max(y)),
    );
    if !s0.is_finite() {
        return Ok(());
    }
    let w = rep.road.lane_width_m;
    let (d0, d1) = (
        (d0 / w).floor() * w - 0.5 * w,
        (d1 / w).ceil() * w + 0.5 * w,
    );
    let mut chart = ChartBuilder::on(area)
        .caption(
            "bird's-eye view on the lane grid (dots every 1 s, boxes at the moment)",
            ("sans-serif", 18),
        )
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(60)
        .build_cartesian_2d((s0 - 5.0)..(s1 + 5.0), d0..d1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("along the road (m)")
        .y_desc("across the road (m, + = left; 0 = ego's lane at the start)")
        .draw()
        .map_err(e)?;
    let mut k = (d0 / w).floor() as i64;
    while (k as f64 + 0.5) * w <= d1 {
        let y = (k as f64 + 0.5) * w;
        chart
            .draw_series(DashedLineSeries::new(
                [(s0 - 5.0, y), (s1 + 5.0, y)],
                10,
                8,
                GREY.stroke_width(1),
            ))
            .map_err(e)?;
        k += 1;
    }
    let t_m = rep.collision.as_ref().map(|c| c.t).unwrap_or(rep.moment.t);
    let times: Vec<f64> = rep.ego.rows.iter().map(|r| r.t).collect();
    for (i, (id, p, (len, wid))) in all.iter().enumerate() {
        let c = if *id == rep.ego_id {
            BLACK
        } else {
            color_of(rep, *id, i - 1)
        };
        let name = if *id == rep.ego_id {
            "ego".to_string()
        } else {
            format!("actor {id}")
        };
        chart
            .draw_series(LineSeries::new(p.iter().copied(), c.stroke_width(2)))
            .map_err(e)?
            .label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
        let rows_t: Vec<f64> = if *id == rep.ego_id {
            times.clone()
        } else {
            rep.actors[i - 1].rows.iter().map(|r| r.t).collect()
        };
        let dots = p
            .iter()
            .zip(&rows_t)
            .filter(|(_, t)| ((*t / 1.0).round() - *t / 1.0).abs() < 1e-6)
            .map(|(q, _)| Circle::new(*q, 3, c.filled()));
        chart.draw_series(dots).map_err(e)?;
        if let Some(j) = (0..rows_t.len())
            .min_by(|&a, &b| (rows_t[a] - t_m).abs().total_cmp(&(rows_t[b] - t_m).abs()))
        {
            let (s, d) = p[j];
            chart
                .draw_series([Rectangle::new(
                    [
                        (s - len / 2.0, d - wid / 2.0),
                        (s + len / 2.0, d + wid / 2.0),
                    ],
                    c.stroke_width(2),
                )])
                .map_err(e)?;
        }
    }
    let braking = rep
        .counterfactuals
        .as_ref()
        .and_then(|c| c.braking.as_ref());
    if let Some(b) = braking {
        let pts: Vec<(f64, f64)> = b
            .ego_path_road
            .iter()
            .map(|p| (p[1], p[2]))
            .filter(|p| p.0 <= s1 + 5.0)
            .collect();
        chart
            .draw_series(DashedLineSeries::new(
                pts,
                6,
                4,
                BLACK.mix(0.6).stroke_width(2),
            ))
            .map_err(e)?
            .label("ego braking from the first alert (kinematic estimate)")
            .legend(|(x, y)| {
                PathElement::new([(x, y), (x + 20, y)], BLACK.mix(0.6).stroke_width(2))
            });
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, None).map_err(e)
}

/// The path of the pre-crash figure beside a `--plot` path: `crash.png` → `crash.precrash.png`.
pub fn pre_crash_path(plot: &Path) -> std::path::PathBuf {
    let stem = plot.file_stem().and_then(|s| s.to_str()).unwrap_or("query");
    let ext = plot.extension().and_then(|s| s.to_str()).unwrap_or("png");
    plot.with_file_name(format!("{stem}.precrash.{ext}"))
}

/// Writes the pre-crash record ([`super::precrash`]) as four panels over the time to impact:
/// speed, acceleration along the heading, yaw rate and position in the lane, both vehicles
/// (the ego black, the other red), conditioned solid and recorded dashed.
pub fn write_pre_crash_plot(
    rec: &super::precrash::PreCrashRecord,
    title: &str,
    path: &Path,
) -> Result<(), PlotError> {
    write_with(
        path,
        (1100, 1200),
        |a| draw_pre_crash(a, rec, title),
        |a| draw_pre_crash(a, rec, title),
    )
}

type Pick = fn(&super::precrash::PreCrashRow) -> (Option<f64>, Option<f64>);

/// Decimals for the ticks of an axis spanning `span`: about ten ticks, each readable.
fn tick_decimals(span: f64) -> usize {
    if span >= 20.0 {
        0
    } else if span >= 1.0 {
        1
    } else if span >= 0.1 {
        2
    } else {
        3
    }
}

/// The y range of values spanning `lo..hi` (infinite when there are none): 8 % padding, and
/// at least `min_span` wide around their middle.
fn padded_range(lo: f64, hi: f64, min_span: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (-0.5 * min_span, 0.5 * min_span);
    }
    let pad = 0.08 * (hi - lo);
    let (lo, hi) = (lo - pad, hi + pad);
    if hi - lo >= min_span {
        return (lo, hi);
    }
    let mid = 0.5 * (lo + hi);
    (mid - 0.5 * min_span, mid + 0.5 * min_span)
}

fn draw_pre_crash<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    rec: &super::precrash::PreCrashRecord,
    title: &str,
) -> Res {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(e)?;
    // Each panel's smallest y span, so that tracker noise of millimetres or hundredths of a
    // m/s² is drawn as the flat line it is, not as weaving or jerking.
    let panels: [(&str, f64, Pick); 4] = [
        ("speed (m/s)", 2.0, |r| {
            (Some(r.speed_mps), Some(r.raw_speed_mps))
        }),
        ("acceleration along heading (m/s²)", 2.0, |r| {
            (Some(r.accel_mps2), r.raw_accel_mps2)
        }),
        ("yaw rate (rad/s)", 0.1, |r| {
            (r.yaw_rate_radps, r.raw_yaw_rate_radps)
        }),
        ("offset from lane centre (m, + left)", 1.0, |r| {
            (Some(r.lane_offset_m), Some(r.raw_lane_offset_m))
        }),
    ];
    let areas = root.split_evenly((4, 1));
    let t0 = -rec.record_s;
    for (k, (area, (label, min_span, pick))) in areas.iter().zip(panels).enumerate() {
        let vals: Vec<f64> = rec
            .vehicles
            .iter()
            .flat_map(|v| v.rows.iter())
            .flat_map(|r| {
                let (a, b) = pick(r);
                [a, b]
            })
            .flatten()
            .filter(|v| v.is_finite())
            .collect();
        let (lo, hi) = vals
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                (l.min(v), h.max(v))
            });
        let (lo, hi) = padded_range(lo, hi, min_span);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(35)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..0.0, lo..hi)
            .map_err(e)?;
        let decimals = tick_decimals(hi - lo);
        chart
            .configure_mesh()
            .x_desc("time to impact (s)")
            .y_desc(label)
            .y_label_formatter(&|v| super::precrash::fixed(*v, decimals))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e)?;
        for (i, v) in rec.vehicles.iter().enumerate() {
            let c = if i == 0 { BLACK } else { FOCUS };
            let who = if i == 0 { "ego" } else { "actor" };
            let cond: Vec<(f64, f64)> = v
                .rows
                .iter()
                .filter_map(|r| pick(r).0.map(|y| (r.t_to_impact_s, y)))
                .collect();
            let raw: Vec<(f64, f64)> = v
                .rows
                .iter()
                .filter_map(|r| pick(r).1.map(|y| (r.t_to_impact_s, y)))
                .collect();
            chart
                .draw_series(LineSeries::new(cond, c.stroke_width(2)))
                .map_err(e)?
                .label(format!("{who} {} conditioned", v.actor_id))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], c.stroke_width(2)));
            chart
                .draw_series(DashedLineSeries::new(raw, 5, 4, c.mix(0.7).stroke_width(1)))
                .map_err(e)?
                .label(format!("{who} {} recorded", v.actor_id))
                .legend(move |(x, y)| {
                    // Dashed, as the curve is.
                    EmptyElement::at((x, y))
                        + PathElement::new([(0, 0), (7, 0)], c.mix(0.7))
                        + PathElement::new([(11, 0), (18, 0)], c.mix(0.7))
                });
            if let Some(t) = v.braking_onset_t {
                let x = t - rec.impact_t;
                chart
                    .draw_series(DashedLineSeries::new(
                        [(x, lo), (x, hi)],
                        3,
                        3,
                        c.mix(0.4).stroke_width(1),
                    ))
                    .map_err(e)?;
            }
        }
        if k == 0 {
            draw_legend(&mut chart, SeriesLabelPosition::LowerLeft, None).map_err(e)?;
        }
    }
    root.present().map_err(e)
}

#[cfg(test)]
mod tests {
    use super::padded_range;

    #[test]
    fn ticks_never_read_minus_zero() {
        use super::super::precrash::fixed as tick;
        use super::tick_decimals;
        assert_eq!(tick(-0.0001, 1), "0.0");
        assert_eq!(tick(-0.26, 1), "-0.3");
        assert_eq!(tick(0.013, tick_decimals(0.05)), "0.013");
        assert_eq!(tick(0.01, tick_decimals(0.1)), "0.01");
        assert_eq!(tick(25.0, tick_decimals(30.0)), "25");
    }

    #[test]
    fn ranges_are_padded_and_never_narrower_than_the_panel_minimum() {
        // Millimetres of lane-offset noise: drawn on a 1 m span around their middle.
        let (lo, hi) = padded_range(0.101, 0.104, 1.0);
        assert!((hi - lo - 1.0).abs() < 1e-12 && (lo + hi - 0.205).abs() < 1e-9);
        // A wide range: 8 % padding each side.
        let (lo, hi) = padded_range(0.0, 10.0, 1.0);
        assert!((lo + 0.8).abs() < 1e-12 && (hi - 10.8).abs() < 1e-12);
        // One value, or none.
        assert_eq!(padded_range(3.0, 3.0, 2.0), (2.0, 4.0));
        assert_eq!(
            padded_range(f64::INFINITY, f64::NEG_INFINITY, 2.0),
            (-1.0, 1.0)
        );
    }
}
