//! One event's picture (like the paper's Fig. 5): a bird's-eye view of the ego and the other
//! vehicle on the lane grid around the event, and below it the MLCP score over time.
//!
//! The bird's-eye view is in the ego's road frame ([`mlcp_features::road::RoadFrame`], stored in the
//! trace): x is the distance along the road from the ego's position at the start of the trace,
//! y the offset across it (to the left) from the ego's lane then, so on a curve a car in the
//! next lane stays in the next lane. Lane lines are drawn at the road frame's lane width with
//! the ego's lane centred on y = 0 (the ego is assumed to start in the middle of its lane).
//! Boxes are drawn with their heading relative to the road, every second (faded) and at the
//! event (collision, or the alert's peak). Traces written before the road columns existed are
//! drawn as before, in the ego's world frame at the start of the trace (x along its heading
//! then, lanes every 3.5 m), and the axis titles say so.

use super::plots::{err, Chart, DrawResult, ALERT, COLLISION, EGO, FONT, GRID, OTHER, SCORE};
use super::severity::WorstEvent;
use super::traces::{RoadTrace, Trace};
use mlcp_frame::geom::Obb;
use mlcp_plot::draw_legend;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Lane width of the drawn grid when the trace has none (m).
pub const LANE_WIDTH_M: f64 = 3.5;

/// The poses to draw `[along, across, heading, length, width]`, the lane width and the axis
/// titles.
struct View {
    ego: Vec<[f64; 5]>,
    other: Vec<[f64; 5]>,
    lane_w: f64,
    x_desc: &'static str,
    y_desc: &'static str,
}

/// Road poses relative to the ego's at the start of the trace.
fn road_view(tr: &Trace, r: &RoadTrace) -> View {
    let o = r.ego[0];
    let rel = |p: &[f64; 3], w: &[f64; 5]| [p[0] - o[0], p[1] - o[1], p[2], w[3], w[4]];
    let lane_w = if r.lane_width_m.is_finite() && r.lane_width_m > 0.0 {
        r.lane_width_m
    } else {
        LANE_WIDTH_M
    };
    View {
        ego: r.ego.iter().zip(&tr.ego).map(|(p, w)| rel(p, w)).collect(),
        other: r
            .other
            .iter()
            .zip(&tr.other)
            .map(|(p, w)| rel(p, w))
            .collect(),
        lane_w,
        x_desc: "along the road from the ego at the start (m)",
        y_desc: "across the road (m, + left; 0 = ego's lane)",
    }
}

/// World poses in the ego's frame at the start (traces without road columns).
fn world_view(tr: &Trace) -> View {
    let origin = tr.ego[0];
    View {
        ego: tr.ego.iter().map(|p| to_frame(p, &origin)).collect(),
        other: tr.other.iter().map(|p| to_frame(p, &origin)).collect(),
        lane_w: LANE_WIDTH_M,
        x_desc: "along the ego's initial heading (m; old trace without road coordinates: a chord)",
        y_desc: "left of the ego (m)",
    }
}

impl Trace {
    fn view(&self) -> View {
        match &self.road {
            Some(r) if r.ego.len() == self.t.len() && !r.ego.is_empty() => road_view(self, r),
            _ => world_view(self),
        }
    }
}

/// The event picture.
pub struct EventPlot<'a> {
    pub event: &'a WorstEvent,
    pub trace: &'a Trace,
    pub threshold: Option<f64>,
}

/// Poses `[x, y, yaw, length, width]` moved into the frame of `origin`.
fn to_frame(p: &[f64; 5], origin: &[f64; 5]) -> [f64; 5] {
    let (s, c) = origin[2].sin_cos();
    let (dx, dy) = (p[0] - origin[0], p[1] - origin[1]);
    [
        dx * c + dy * s,
        -dx * s + dy * c,
        p[2] - origin[2],
        p[3],
        p[4],
    ]
}

fn outline(p: &[f64; 5]) -> Vec<(f64, f64)> {
    let mut c = Obb::new(p[0], p[1], p[2], p[3], p[4]).corners().to_vec();
    c.push(c[0]);
    c
}

impl EventPlot<'_> {
    fn event_time(&self) -> f64 {
        let e = self.event;
        e.collision_t
            .filter(|_| e.kind == "collision")
            .unwrap_or(e.start_t)
    }

    fn title(&self) -> String {
        let e = self.event;
        format!(
            "#{} {} — ego {} and actor {} at t = {:.2} s (at fault: {}, rule {})",
            e.rank,
            e.kind,
            e.ego_id,
            e.other_id,
            self.event_time(),
            e.at_fault,
            e.rule
        )
    }

    fn birds_eye<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult {
        let tr = self.trace;
        let View {
            ego,
            other,
            lane_w,
            x_desc,
            y_desc,
        } = tr.view();
        let all = ego.iter().chain(&other);
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for p in all {
            x0 = x0.min(p[0] - p[3]);
            x1 = x1.max(p[0] + p[3]);
            y0 = y0.min(p[1] - p[4]);
            y1 = y1.max(p[1] + p[4]);
        }
        let half = 1.5 * lane_w;
        let (y0, y1) = (y0.min(-half), y1.max(half));
        let mut chart = ChartBuilder::on(area)
            .caption(self.title(), (FONT, 19))
            .margin(10)
            .x_label_area_size(42)
            .y_label_area_size(60)
            .build_cartesian_2d(x0 - 2.0..x1 + 2.0, y0 - 0.5..y1 + 0.5)
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .draw()
            .map_err(err)?;
        let k0 = ((y0 - 0.5) / lane_w).floor() as i64;
        let k1 = ((y1 + 0.5) / lane_w).ceil() as i64;
        for k in k0..=k1 {
            let y = (k as f64 + 0.5) * lane_w;
            let line = PathElement::new([(x0 - 2.0, y), (x1 + 2.0, y)], GRID.stroke_width(2));
            chart.draw_series([line]).map_err(err)?;
        }
        let t_event = self.event_time();
        let i_event = (0..tr.t.len())
            .min_by(|&a, &b| {
                (tr.t[a] - t_event)
                    .abs()
                    .total_cmp(&(tr.t[b] - t_event).abs())
            })
            .unwrap_or(0);
        for (poses, color, label) in [(&ego, EGO, "ego"), (&other, OTHER, "other")] {
            let path = poses.iter().map(|p| (p[0], p[1]));
            chart
                .draw_series(LineSeries::new(path, color.stroke_width(2)))
                .map_err(err)?
                .label(format!("{label} (boxes every 1 s, solid at the event)"))
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2))
                });
            let mut last = f64::NEG_INFINITY;
            for (i, p) in poses.iter().enumerate() {
                if tr.t[i] - last >= 1.0 - 1e-6 {
                    last = tr.t[i];
                    let faded = PathElement::new(outline(p), color.mix(0.35));
                    chart.draw_series([faded]).map_err(err)?;
                }
            }
            if let Some(p) = poses.get(i_event) {
                let solid = Polygon::new(outline(p), color.mix(0.6).filled());
                chart.draw_series([solid]).map_err(err)?;
            }
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, Some((FONT, 14))).map_err(err)
    }

    fn scores<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult {
        let tr = self.trace;
        let e = self.event;
        let last = tr.t[tr.t.len() - 1].max(e.collision_t.map_or(f64::MIN, |tc| tc + 0.1));
        let (t0, t1) = (tr.t[0], last.max(tr.t[0] + 0.1));
        let mut chart = ChartBuilder::on(area)
            .margin(10)
            .x_label_area_size(42)
            .y_label_area_size(60)
            .build_cartesian_2d(t0..t1, 0.0..1.05)
            .map_err(err)?;
        chart
            .configure_mesh()
            .light_line_style(GRID.mix(0.5))
            .x_desc("time in log (s): end of the scored 2 s window; shaded: alert; red: collision")
            .y_desc("MLCP score")
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .draw()
            .map_err(err)?;
        // The alert: this one, or the one that preceded this collision (start to contact).
        let span = match (e.kind.as_str(), e.collision_t, e.lead_time_s) {
            ("alert", _, _) => Some((e.start_t, e.end_t.max(e.start_t + 0.05))),
            (_, Some(tc), Some(lead)) => Some(((tc - lead).max(t0), tc)),
            _ => None,
        };
        if let Some((a, b)) = span {
            let rect = Rectangle::new([(a, 0.0), (b, 1.05)], ALERT.mix(0.25).filled());
            chart.draw_series([rect]).map_err(err)?;
        }
        if let Some(tc) = e.collision_t.filter(|t| (t0..=t1).contains(t)) {
            let line = PathElement::new([(tc, 0.0), (tc, 1.05)], COLLISION.stroke_width(3));
            chart.draw_series([line]).map_err(err)?;
        }
        if let Some(th) = self.threshold.filter(|t| (0.0..=1.0).contains(t)) {
            let dash = (0..40).map(|k| {
                let a = t0 + (t1 - t0) * k as f64 / 40.0;
                PathElement::new([(a, th), (a + (t1 - t0) / 80.0, th)], BLACK.stroke_width(2))
            });
            chart.draw_series(dash).map_err(err)?;
        }
        // Score line with breaks where windows were not scored.
        let mut run: Vec<(f64, f64)> = Vec::new();
        for (t, s) in tr.t.iter().zip(&tr.score) {
            match s {
                Some(s) => run.push((*t, *s)),
                None if !run.is_empty() => {
                    chart
                        .draw_series(LineSeries::new(run.drain(..), SCORE.stroke_width(2)))
                        .map_err(err)?;
                }
                None => {}
            }
        }
        chart
            .draw_series(LineSeries::new(run, SCORE.stroke_width(2)))
            .map_err(err)?;
        let dots =
            tr.t.iter()
                .zip(&tr.score)
                .filter_map(|(t, s)| s.map(|s| Circle::new((*t, s), 3, SCORE.filled())));
        chart.draw_series(dots).map_err(err)?;
        Ok(())
    }
}

impl Chart for EventPlot<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 720)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        root.fill(&WHITE).map_err(err)?;
        if self.trace.t.is_empty() {
            return Err("empty trace".into());
        }
        let (top, bottom) = root.split_vertically(440);
        self.birds_eye(&top)?;
        self.scores(&bottom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::traces::RoadTrace;
    use mlcp_fault::{FaultVerdict, Party, Rule};
    use mlcp_features::road::RoadFrame;
    use mlcp_scan::severity::trace;
    use mlcp_scan::{Event, EventKind, ScanSettings, TtcRule};
    use mlcp_sim::bend_frame;
    use mlcp_testkit::scripted::{frame, Script};

    /// A car passing in the next lane on a 250 m curve, bent either way, as the report reads
    /// it back from `traces.parquet`.
    fn passing_on_a_curve(kappa: f64) -> Trace {
        let straight = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, -20.0, 3.5, 30.0),
            ],
            0.05,
            12.0,
        );
        let f = bend_frame(&straight, kappa).unwrap();
        let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
        let ev = Event {
            ego_id: 0,
            other_id: 1,
            kind: EventKind::Alert,
            start_t: 4.0,
            end_t: 7.0,
            peak_score: Some(1.0),
            peak_t: Some(5.0),
            collision_t: None,
            lead_time_s: None,
            source: None,
            fault: FaultVerdict {
                at_fault: Party::Unclear,
                at_fault_id: None,
                rule: Rule::Unclear,
                evidence: "{}".into(),
            },
        };
        let road = RoadFrame::from_track(&e, 3.5);
        let pts = trace(
            &ev,
            &road,
            &mlcp_features::Traffic::empty(),
            &e,
            &o,
            None,
            &TtcRule::default(),
            &ScanSettings::default(),
        );
        Trace {
            t: pts.iter().map(|p| p.t).collect(),
            ego: pts.iter().map(|p| p.ego).collect(),
            other: pts.iter().map(|p| p.other).collect(),
            score: pts.iter().map(|p| p.score).collect(),
            road: Some(RoadTrace {
                ego: pts.iter().map(|p| p.ego_road).collect(),
                other: pts.iter().map(|p| p.other_road).collect(),
                lane_width_m: road.lane_width,
            }),
        }
    }

    fn in_next_lane(v: &[[f64; 5]], w: f64) -> bool {
        v.iter().all(|p| p[1] > 0.5 * w && p[1] < 1.5 * w)
    }

    #[test]
    fn a_car_in_the_next_lane_on_a_curve_is_drawn_in_the_next_lane() {
        for kappa in [1.0 / 250.0, -1.0 / 250.0] {
            let tr = passing_on_a_curve(kappa);
            assert!(tr.t.len() >= 30, "{}", tr.t.len());
            let v = tr.view();
            assert!(in_next_lane(&v.other, v.lane_w), "{kappa}: {:?}", v.other);
            assert!(v.ego.iter().all(|p| p[1].abs() < 0.1), "{kappa}");
            // Along the road: the other overtakes by 5 m/s.
            let ds = v.other[v.other.len() - 1][0] - v.other[0][0];
            let de = v.ego[v.ego.len() - 1][0] - v.ego[0][0];
            assert!((ds - de - 5.0 * (tr.t[tr.t.len() - 1] - tr.t[0])).abs() < 0.5);
            // The old world-frame picture (a chord) shows it drifting out of its lane.
            let old = Trace { road: None, ..tr };
            let w = old.view();
            assert!(!in_next_lane(&w.other, w.lane_w), "{kappa}");
        }
    }

    #[test]
    fn the_picture_is_drawn_in_both_frames() {
        let tr = passing_on_a_curve(1.0 / 250.0);
        let ev = WorstEvent {
            rank: 1,
            scan: 0,
            log: "curve.csv".into(),
            event: 1,
            group: None,
            kind: "alert".into(),
            ego_id: 0,
            other_id: 1,
            start_t: 4.0,
            end_t: 7.0,
            collision_t: None,
            lead_time_s: None,
            peak_score: Some(1.0),
            closing_speed_mps: None,
            min_gap_m: None,
            min_ttc_s: None,
            at_fault: "unclear".into(),
            rule: "unclear".into(),
            evidence: "{}".into(),
            plot: None,
            impact: None,
            pre_crash: None,
        };
        let dir = tempfile::tempdir().unwrap();
        let keep = std::env::var_os("MLCP_AUDIT_KEEP_PLOTS").map(std::path::PathBuf::from);
        let out = keep.as_deref().unwrap_or(dir.path());
        for (stem, t) in [("road", tr.clone()), ("world", Trace { road: None, ..tr })] {
            let plot = EventPlot {
                event: &ev,
                trace: &t,
                threshold: Some(0.5),
            };
            super::super::plots::render(&plot, out, stem).unwrap();
            let png = std::fs::metadata(out.join(format!("{stem}.png"))).unwrap();
            assert!(png.len() > 10_000, "{stem}: {}", png.len());
        }
    }
}
