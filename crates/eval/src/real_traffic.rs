//! The recorded-traffic experiment (`eval --experiment real-traffic`): the policy scanned, each
//! vehicle as the ego in turn, on recorded scenes in which no crash is known
//! (`validation/recorded/`, listed in its `manifest.csv`), and every alert judged after the fact
//! from the recorded trajectories: its pair's closest approach over the alert's horizon (the
//! smallest exact distance between the recorded boxes and the smallest time to collision at
//! constant velocity). An alert whose pair came within [`SERIOUS_TTC_S`] of contact or within
//! [`SERIOUS_GAP_M`] is a *serious conflict*; any other is a *false alert*. Rates are per
//! vehicle-hour (each vehicle's own time in the scene), with exact Poisson intervals, per
//! dataset and per road type.

use crate::corpus::Part;
use crate::error::{bail, Context, EvalError};
use mlcp_fault::FaultConfig;
use mlcp_features::condition::condition_frame;
use mlcp_frame::{ActorTrack, TrajectoryFrame};
use mlcp_ingest::{read_log, ReadOptions};
use mlcp_report::stats::Rate;
use mlcp_scan::{scan_conditioned, EgoChoice, EventKind, ScanSettings, WindowScorer};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

pub use mlcp_scan::grade::{closest_approach, SERIOUS_GAP_M, SERIOUS_TTC_S};

/// One recorded scene of the corpus.
#[derive(Clone, Debug)]
pub struct Scene {
    pub path: PathBuf,
    /// The file name as `manifest.csv` gives it.
    pub file: String,
    pub dataset: String,
    pub road_type: String,
}

/// Reads `dir/manifest.csv` (columns `file`, `part`, `dataset`, `road_type`; the scenes of a
/// part are in `dir/<part>/`) and keeps the scenes of `part`.
pub fn load_manifest(dir: &Path, part: Part) -> Result<Vec<Scene>, EvalError> {
    let mp = dir.join("manifest.csv");
    let text = std::fs::read_to_string(&mp)
        .with_context(|| format!("cannot read {} (the recorded corpus's list)", mp.display()))?;
    let scenes = parse_manifest(&text, &mp)?
        .into_iter()
        .filter(|(p, _)| part == Part::All || part_name(part) == p.as_str())
        .map(|(p, mut s)| {
            s.path = dir.join(&p).join(&s.file);
            s
        })
        .collect::<Vec<_>>();
    if scenes.is_empty() {
        bail!("{}: no scenes in the {part:?} part", mp.display());
    }
    Ok(scenes)
}

fn part_name(part: Part) -> &'static str {
    match part {
        Part::Reported => "reported",
        Part::Validation => "validation",
        Part::All => "all",
    }
}

/// (part, scene) for every row of `manifest.csv` text; `path` names the file in errors.
pub fn parse_manifest(text: &str, path: &Path) -> Result<Vec<(String, Scene)>, EvalError> {
    let mut lines = text.lines();
    let header = lines
        .next()
        .with_context(|| format!("{}: empty file", path.display()))?;
    let cols: HashMap<&str, usize> = header
        .split(',')
        .enumerate()
        .map(|(i, c)| (c.trim(), i))
        .collect();
    let col = |name: &str| {
        cols.get(name)
            .copied()
            .with_context(|| format!("{}: missing column `{name}`", path.display()))
    };
    let (fi, pi, di, ri) = (
        col("file")?,
        col("part")?,
        col("dataset")?,
        col("road_type")?,
    );
    let mut out = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        let get = |k: usize, name: &str| {
            f.get(k)
                .filter(|v| !v.is_empty())
                .map(|v| v.to_string())
                .with_context(|| format!("{}: row {}: no `{name}`", path.display(), i + 2))
        };
        let file = get(fi, "file")?;
        if file.contains('/') || file.contains('\\') || file.starts_with('.') {
            bail!(
                "{}: row {}: `{file}` is not a plain file name",
                path.display(),
                i + 2
            );
        }
        out.push((
            get(pi, "part")?,
            Scene {
                path: PathBuf::new(),
                file,
                dataset: get(di, "dataset")?,
                road_type: get(ri, "road_type")?,
            },
        ));
    }
    Ok(out)
}

/// Who raised an alert, as `events.csv` names it.
fn source_of(s: Option<&str>) -> &'static str {
    match s {
        Some("model") => "model",
        Some("ttc") => "ttc",
        Some("model+ttc") => "both",
        _ => "none",
    }
}

/// One alert and what the recorded trajectories say of it.
#[derive(Clone, Debug, Serialize)]
pub struct JudgedAlert {
    pub file: String,
    pub dataset: String,
    pub road_type: String,
    pub ego_id: u64,
    pub other_id: u64,
    pub start_t: f64,
    pub end_t: f64,
    /// `model`, `ttc` or `both`.
    pub source: &'static str,
    pub peak_score: f64,
    /// The smallest exact distance between the recorded boxes over the alert's horizon (m; 0
    /// when they overlap).
    pub min_gap_m: f64,
    /// The smallest constant-velocity time to collision over the horizon (s; capped at 10).
    pub min_ttc_s: f64,
    /// A serious conflict (`true`) or a false alert.
    pub serious: bool,
    /// The recording of the pair ends before the horizon does (the scene, or either track,
    /// ends): what came after is not seen, so a false alert may be a conflict left unrecorded.
    pub censored: bool,
}

/// What one scene gave.
#[derive(Clone, Debug, Serialize)]
pub struct SceneResult {
    pub file: String,
    pub dataset: String,
    pub road_type: String,
    pub vehicle_hours: f64,
    pub n_vehicles: usize,
    pub alerts: Vec<JudgedAlert>,
    pub collisions: usize,
    pub artefacts: usize,
    pub ends_close: usize,
    pub contacts: usize,
    /// Why the scene could not be scanned, if it could not.
    pub error: Option<String>,
}

/// Whether the recording of the pair `e`, `o` ends before `to`, the end of an alert's horizon
/// ([`JudgedAlert::censored`]).
fn censored(e: &ActorTrack, o: &ActorTrack, to: f64) -> bool {
    to > e.time_range().1.min(o.time_range().1) + 1e-9
}

/// Scans one scene, each vehicle as the ego, and judges every alert from `raw`.
fn scan_scene(
    scene: &Scene,
    scorer: &dyn WindowScorer,
    settings: &ScanSettings,
    fault: &FaultConfig,
) -> SceneResult {
    let mut out = SceneResult {
        file: scene.file.clone(),
        dataset: scene.dataset.clone(),
        road_type: scene.road_type.clone(),
        vehicle_hours: 0.0,
        n_vehicles: 0,
        alerts: Vec::new(),
        collisions: 0,
        artefacts: 0,
        ends_close: 0,
        contacts: 0,
        error: None,
    };
    let log = match read_log(&scene.path, &ReadOptions::default()) {
        Ok(l) => l,
        Err(e) => {
            out.error = Some(e.to_string());
            return out;
        }
    };
    let raw: &TrajectoryFrame = &log.frame;
    let scan = condition_frame(raw, &settings.conditioning)
        .map_err(mlcp_scan::ScanError::from)
        .and_then(|c| scan_conditioned(&c, scorer, settings, fault));
    let scan = match scan {
        Ok(s) => s,
        Err(e) => {
            out.error = Some(format!("{}: {e}", scene.path.display()));
            return out;
        }
    };
    out.vehicle_hours = scan.driven_s / 3600.0;
    out.n_vehicles = scan.egos.len();
    let tracks = raw.tracks();
    let track = |id: u64| tracks.iter().find(|t| t.actor_id == id);
    let lead = scorer.timing().lead_s;
    for ev in &scan.events {
        match ev.kind {
            EventKind::Collision => out.collisions += 1,
            EventKind::Artefact => out.artefacts += 1,
            EventKind::EndsClose => out.ends_close += 1,
            EventKind::Contact => out.contacts += 1,
            EventKind::Alert => {
                let (Some(e), Some(o)) = (track(ev.ego_id), track(ev.other_id)) else {
                    continue;
                };
                // The alert's horizon: what a collision matched to it could be (its last window
                // + X + the merge gap).
                let to = ev.end_t + lead + settings.merge_gap_s;
                let (min_gap_m, min_ttc_s) = closest_approach(e, o, ev.start_t, to);
                out.alerts.push(JudgedAlert {
                    file: scene.file.clone(),
                    dataset: scene.dataset.clone(),
                    road_type: scene.road_type.clone(),
                    ego_id: ev.ego_id,
                    other_id: ev.other_id,
                    start_t: ev.start_t,
                    end_t: ev.end_t,
                    source: source_of(ev.source),
                    peak_score: ev.peak_score.unwrap_or(f64::NAN),
                    min_gap_m,
                    min_ttc_s,
                    serious: min_ttc_s < SERIOUS_TTC_S || min_gap_m < SERIOUS_GAP_M,
                    censored: censored(e, o, to),
                });
            }
        }
    }
    out
}

/// Scans every scene (in parallel, pairs in sequence) with each vehicle as the ego.
pub fn scan_scenes(
    scenes: &[Scene],
    scorer: &dyn WindowScorer,
    threshold: Option<f64>,
    fault: &FaultConfig,
    tick: &(dyn Fn() + Sync),
) -> Vec<SceneResult> {
    let settings = ScanSettings {
        ego: EgoChoice::EachVehicle,
        parallel_pairs: false,
        threshold,
        ..ScanSettings::default()
    };
    scenes
        .par_iter()
        .map(|s| {
            let r = scan_scene(s, scorer, &settings, fault);
            tick();
            r
        })
        .collect()
}

/// The counts and rates of one group of scenes.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// `all`, a dataset or a road type.
    pub group: String,
    pub scenes: usize,
    pub vehicle_hours: f64,
    pub alerts: usize,
    pub serious: usize,
    pub false_alerts: usize,
    pub false_per_vehicle_hour: Rate,
    pub false_model: usize,
    pub false_ttc: usize,
    pub false_both: usize,
    /// False alerts whose horizon the recording does not cover ([`JudgedAlert::censored`]).
    pub false_censored: usize,
    pub collisions: usize,
    pub artefacts: usize,
    pub ends_close: usize,
    pub contacts: usize,
}

/// Sums the scenes that `keep` admits into a row named `group`.
pub fn row(group: &str, results: &[SceneResult], keep: impl Fn(&SceneResult) -> bool) -> Row {
    let picked: Vec<&SceneResult> = results.iter().filter(|r| keep(r)).collect();
    let alerts: Vec<&JudgedAlert> = picked.iter().flat_map(|r| &r.alerts).collect();
    let false_of = |src: &str| {
        alerts
            .iter()
            .filter(|a| !a.serious && a.source == src)
            .count()
    };
    let vh: f64 = picked.iter().map(|r| r.vehicle_hours).sum();
    let n_false = alerts.iter().filter(|a| !a.serious).count();
    Row {
        group: group.into(),
        scenes: picked.len(),
        vehicle_hours: vh,
        alerts: alerts.len(),
        serious: alerts.len() - n_false,
        false_alerts: n_false,
        false_per_vehicle_hour: Rate::new(n_false as u64, vh, 1.0, 0.95),
        false_model: false_of("model"),
        false_ttc: false_of("ttc"),
        false_both: false_of("both"),
        false_censored: alerts.iter().filter(|a| !a.serious && a.censored).count(),
        collisions: picked.iter().map(|r| r.collisions).sum(),
        artefacts: picked.iter().map(|r| r.artefacts).sum(),
        ends_close: picked.iter().map(|r| r.ends_close).sum(),
        contacts: picked.iter().map(|r| r.contacts).sum(),
    }
}

/// `all`, then one row per dataset, then one per road type (in name order).
pub fn rows(results: &[SceneResult]) -> Vec<Row> {
    let mut out = vec![row("all", results, |_| true)];
    let mut datasets: Vec<&str> = results.iter().map(|r| r.dataset.as_str()).collect();
    datasets.sort_unstable();
    datasets.dedup();
    for d in datasets {
        out.push(row(d, results, |r| r.dataset == d));
    }
    let mut roads: Vec<&str> = results.iter().map(|r| r.road_type.as_str()).collect();
    roads.sort_unstable();
    roads.dedup();
    for t in roads {
        out.push(row(&format!("road: {t}"), results, |r| r.road_type == t));
    }
    out
}

/// One point of the threshold sweep: the model's threshold in the policy, false alerts per
/// vehicle-hour on the recorded part, and recall ≥ 1 s on the SUMO part.
#[derive(Clone, Debug, Serialize)]
pub struct SweepPoint {
    pub threshold: f64,
    pub false_per_vehicle_hour: f64,
    pub false_alerts: usize,
    pub vehicle_hours: f64,
    pub sumo_recall_1s: f64,
    pub sumo_collisions: usize,
}

/// The experiment's result.
#[derive(Clone, Debug, Serialize)]
pub struct RealTraffic {
    pub part: String,
    pub scorer: String,
    pub model: String,
    pub threshold: f64,
    pub rows: Vec<Row>,
    pub scenes: Vec<SceneResult>,
    pub sweep: Vec<SweepPoint>,
    pub sumo_part: String,
}

fn fmt_rate(r: &Rate) -> String {
    match (r.value, r.lo, r.hi) {
        (Some(v), Some(lo), Some(hi)) => format!("{v:.2} [{lo:.2}, {hi:.2}]"),
        _ => "–".into(),
    }
}

/// The report as Markdown.
pub fn markdown(r: &RealTraffic) -> String {
    let mut s = format!(
        "# Recorded traffic ({} part): false alerts per vehicle-hour\n\n\
         Scorer `{}` (model {}, threshold {:.2}), each vehicle as the ego. An alert is a \
         *serious conflict* when its pair came within {SERIOUS_TTC_S} s of contact at constant \
         velocity or within {SERIOUS_GAP_M} m (recorded boxes, over the alert's horizon), \
         else a *false alert*; *censored*: the pair's recording ends before the alert's horizon \
         does, so what followed is not seen (counted as false all the same). Intervals: exact \
         Poisson, 95 %.\n\n",
        r.part, r.scorer, r.model, r.threshold
    );
    s.push_str(
        "| group | scenes | vehicle-hours | alerts | serious | false | false / veh-h [95 %] \
         | false: model / ttc / both | false censored | collisions | artefacts | ends close | contacts |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for w in &r.rows {
        s.push_str(&format!(
            "| {} | {} | {:.3} | {} | {} | {} | {} | {} / {} / {} | {} | {} | {} | {} | {} |\n",
            w.group,
            w.scenes,
            w.vehicle_hours,
            w.alerts,
            w.serious,
            w.false_alerts,
            fmt_rate(&w.false_per_vehicle_hour),
            w.false_model,
            w.false_ttc,
            w.false_both,
            w.false_censored,
            w.collisions,
            w.artefacts,
            w.ends_close,
            w.contacts
        ));
    }
    let failed: Vec<&SceneResult> = r.scenes.iter().filter(|x| x.error.is_some()).collect();
    if !failed.is_empty() {
        s.push_str(&format!(
            "\n{} scene(s) could not be scanned:\n\n",
            failed.len()
        ));
        for f in failed {
            s.push_str(&format!(
                "- {}: {}\n",
                f.file,
                f.error.as_deref().unwrap_or("")
            ));
        }
    }
    if !r.sweep.is_empty() {
        s.push_str(&format!(
            "\n## The model's threshold in the policy: false alerts here against recall ≥ 1 s \
             on the SUMO {} part\n\n\
             | threshold | false / veh-h | false alerts | SUMO recall ≥ 1 s |\n|---|---|---|---|\n",
            r.sumo_part
        ));
        for p in &r.sweep {
            s.push_str(&format!(
                "| {:.2} | {:.2} | {} | {:.3} ({} collisions) |\n",
                p.threshold,
                p.false_per_vehicle_hour,
                p.false_alerts,
                p.sumo_recall_1s,
                p.sumo_collisions
            ));
        }
    }
    s
}

/// Every judged alert as CSV.
pub fn alerts_csv(r: &RealTraffic) -> String {
    let mut s = String::from(
        "file,dataset,road_type,ego_id,other_id,start_t,end_t,source,peak_score,min_gap_m,\
         min_ttc_s,verdict,censored\n",
    );
    for a in r.scenes.iter().flat_map(|x| &x.alerts) {
        s.push_str(&format!(
            "{},{},{},{},{},{:.3},{:.3},{},{:.4},{:.3},{:.3},{},{}\n",
            a.file,
            a.dataset,
            a.road_type,
            a.ego_id,
            a.other_id,
            a.start_t,
            a.end_t,
            a.source,
            a.peak_score,
            a.min_gap_m,
            a.min_ttc_s,
            if a.serious { "serious" } else { "false" },
            a.censored
        ));
    }
    s
}

/// The rows as CSV.
pub fn rows_csv(r: &RealTraffic) -> String {
    let mut s = String::from(
        "group,scenes,vehicle_hours,alerts,serious,false_alerts,false_per_vehicle_hour,lo,hi,\
         false_model,false_ttc,false_both,false_censored,collisions,artefacts,ends_close,contacts\n",
    );
    let num = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.4}"));
    for w in &r.rows {
        let q = &w.false_per_vehicle_hour;
        s.push_str(&format!(
            "{},{},{:.4},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            w.group,
            w.scenes,
            w.vehicle_hours,
            w.alerts,
            w.serious,
            w.false_alerts,
            num(q.value),
            num(q.lo),
            num(q.hi),
            w.false_model,
            w.false_ttc,
            w.false_both,
            w.false_censored,
            w.collisions,
            w.artefacts,
            w.ends_close,
            w.contacts
        ));
    }
    s
}

/// Writes `stem.png` and `stem.svg`: false alerts per vehicle-hour (recorded) against recall
/// ≥ 1 s (SUMO) over the sweep's thresholds.
pub fn plot_sweep(r: &RealTraffic, stem: &Path) -> Result<(), EvalError> {
    use plotters::prelude::*;
    if r.sweep.is_empty() {
        return Ok(());
    }
    fn draw<DB: DrawingBackend>(
        root: DrawingArea<DB, plotters::coord::Shift>,
        r: &RealTraffic,
    ) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let xmax = r
            .sweep
            .iter()
            .map(|p| p.false_per_vehicle_hour)
            .filter(|v| v.is_finite())
            .fold(1.0f64, f64::max)
            * 1.1;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "Recorded traffic ({}) vs SUMO ({}): the policy's model threshold",
                    r.part, r.sumo_part
                ),
                ("sans-serif", 22),
            )
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(60)
            .build_cartesian_2d(0f64..xmax, 0f64..1.02)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("false alerts per vehicle-hour, recorded traffic")
            .y_desc("SUMO collisions alerted >= 1 s ahead")
            .axis_desc_style(("sans-serif", 18))
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(e)?;
        let pts: Vec<(f64, f64)> = r
            .sweep
            .iter()
            .filter(|p| p.false_per_vehicle_hour.is_finite() && p.sumo_recall_1s.is_finite())
            .map(|p| (p.false_per_vehicle_hour, p.sumo_recall_1s))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), BLUE.stroke_width(3)))
            .map_err(e)?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 5, BLUE.filled())))
            .map_err(e)?;
        for p in &r.sweep {
            if p.false_per_vehicle_hour.is_finite() && p.sumo_recall_1s.is_finite() {
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{:.2}", p.threshold),
                        (
                            p.false_per_vehicle_hour + xmax * 0.01,
                            p.sumo_recall_1s + 0.01,
                        ),
                        ("sans-serif", 14),
                    )))
                    .map_err(e)?;
            }
        }
        root.present().map_err(e)?;
        Ok(())
    }
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    draw(mlcp_plot::bitmap(&png, (960, 640)).into_drawing_area(), r).map_err(|what| {
        EvalError::Plot {
            path: png.clone(),
            what,
        }
    })?;
    draw(mlcp_plot::svg(&svg, (960, 640)).into_drawing_area(), r).map_err(|what| {
        EvalError::Plot {
            path: svg.clone(),
            what,
        }
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_alert_whose_horizon_outlasts_either_track_is_censored() {
        use mlcp_testkit::scripted::{frame, Script};
        let long = frame(&[Script::new(0, 0.0, 0.0, 20.0)], 0.1, 10.0);
        let short = frame(&[Script::new(1, 30.0, 0.0, 15.0)], 0.1, 6.0);
        let (e, o) = (long.track(0).unwrap(), short.track(1).unwrap());
        assert!(!censored(&e, &o, 5.9));
        assert!(!censored(&e, &o, 6.0));
        assert!(censored(&e, &o, 6.1));
        assert!(censored(&o, &e, 6.1));
    }

    #[test]
    fn manifest_rows_and_bad_names() {
        let text = "file,part,dataset,road_type,group\n\
                    a.xml,validation,ngsim-us101,freeway,g1\n\
                    b.xml,reported,ngsim-lankershim,arterial,g2\n";
        let rows = parse_manifest(text, Path::new("manifest.csv")).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].0, "reported");
        assert_eq!(rows[1].1.dataset, "ngsim-lankershim");
        let bad = "file,part,dataset,road_type\n../x.xml,reported,d,r\n";
        let e = parse_manifest(bad, Path::new("m.csv")).unwrap_err();
        assert!(format!("{e:#}").contains("not a plain file name"), "{e:#}");
        let missing = "file,part,dataset\na.xml,reported,d\n";
        let e = parse_manifest(missing, Path::new("m.csv")).unwrap_err();
        assert!(format!("{e:#}").contains("road_type"), "{e:#}");
    }
}
