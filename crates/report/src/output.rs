//! Writing a report folder: `plots/` (PNG + SVG), `report.json`, `report.md`, `report.html`.
//! Event plots are drawn in parallel (rayon), from the scans' `traces.parquet`.

use super::html::{self, Image, Images};
use super::load::ScanSet;
use super::metrics::Report;
use super::plots::{render, LeadTimePlot, RatePlot, TimelinePlot, TimelineRow, MAX_TIMELINE_LOGS};
use super::trace_plot::EventPlot;
use super::traces::{load_traces, Trace};
use super::{markdown, ReportError};
use rayon::prelude::*;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// Which files to write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Formats {
    pub html: bool,
    pub md: bool,
    pub json: bool,
}

/// The files written, relative to the report folder.
#[derive(Clone, Debug, Default)]
pub struct Written {
    pub files: Vec<PathBuf>,
}

fn io(path: &Path, e: std::io::Error) -> ReportError {
    ReportError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Events of one log on the timeline: (start, end, is collision).
type Spans = Vec<(f64, f64, bool)>;

fn timeline_rows(set: &ScanSet) -> (Vec<TimelineRow>, usize) {
    let mut by: HashMap<(usize, &str), Spans> = HashMap::new();
    for e in &set.events {
        let span = if e.collision {
            (e.collision_t.unwrap_or(e.start_t), e.end_t, true)
        } else {
            (e.start_t, e.end_t, false)
        };
        by.entry((e.scan, e.log.as_str())).or_default().push(span);
    }
    let total = by.len();
    let mut rows: Vec<((usize, &str), Spans)> = by.into_iter().collect();
    rows.sort_by(|a, b| b.1.len().cmp(&a.1.len()).then(a.0.cmp(&b.0)));
    rows.truncate(MAX_TIMELINE_LOGS);
    let multi = set.scans.len() > 1;
    let rows = rows
        .into_iter()
        .map(|((scan, log), ev)| {
            let name = if multi {
                format!("[{}] {log}", scan + 1)
            } else {
                log.to_string()
            };
            (name, ev)
        })
        .collect();
    (rows, total)
}

/// The traces of the worst events, by rank.
fn worst_traces(report: &Report, dirs: &[PathBuf]) -> Result<HashMap<usize, Trace>, ReportError> {
    let mut out = HashMap::new();
    for (scan, dir) in dirs.iter().enumerate() {
        let wanted: HashSet<(String, u64)> = report
            .worst_events
            .iter()
            .filter(|e| e.scan == scan)
            .map(|e| (e.log.clone(), e.event))
            .collect();
        let mut traces = load_traces(dir, &wanted)?;
        for e in report.worst_events.iter().filter(|e| e.scan == scan) {
            if let Some(t) = traces.remove(&(e.log.clone(), e.event)) {
                if !t.t.is_empty() {
                    out.insert(e.rank, t);
                }
            }
        }
    }
    Ok(out)
}

fn read_png(path: &Path, id: &str, caption: String) -> Result<Image, ReportError> {
    Ok(Image {
        id: id.into(),
        caption,
        png: std::fs::read(path).map_err(|e| io(path, e))?,
    })
}

/// Draws the plots into `out/plots`, filling in each worst event's `plot`.
fn draw_plots(
    report: &mut Report,
    set: &ScanSet,
    dirs: &[PathBuf],
    out: &Path,
) -> Result<(Images, Vec<(String, String)>), ReportError> {
    let plots = out.join("plots");
    std::fs::create_dir_all(&plots).map_err(|e| io(&plots, e))?;
    let mut images = Images::default();
    let mut list = Vec::new();
    render(&RatePlot::new(report), &plots, "rates")?;
    let cap = "Alert and collision rates with 95 % CI per group".to_string();
    images.rates = Some(read_png(
        &plots.join("rates.png"),
        "plot-rates",
        cap.clone(),
    )?);
    list.push((cap, "plots/rates.png".into()));
    let (rows, total) = timeline_rows(set);
    if !rows.is_empty() {
        let title = if total > rows.len() {
            format!(
                "Events per log ({} of {total} logs with events, most events)",
                rows.len()
            )
        } else {
            "Events per log".to_string()
        };
        render(
            &TimelinePlot {
                rows,
                title: title.clone(),
            },
            &plots,
            "timeline",
        )?;
        images.timeline = Some(read_png(
            &plots.join("timeline.png"),
            "plot-timeline",
            title.clone(),
        )?);
        list.push((title, "plots/timeline.png".into()));
    }
    render(&LeadTimePlot { report }, &plots, "lead_time")?;
    let cap = "Lead time of alerted collisions".to_string();
    images.lead_time = Some(read_png(
        &plots.join("lead_time.png"),
        "plot-lead-time",
        cap.clone(),
    )?);
    list.push((cap, "plots/lead_time.png".into()));
    let traces = worst_traces(report, dirs)?;
    let drawn: Vec<Result<(usize, Image), ReportError>> = report
        .worst_events
        .par_iter()
        .filter_map(|e| traces.get(&e.rank).map(|t| (e, t)))
        .map(|(e, trace)| {
            let stem = format!("event_{:02}", e.rank);
            let threshold = report.scans.get(e.scan).and_then(|s| s.threshold);
            render(
                &EventPlot {
                    event: e,
                    trace,
                    threshold,
                },
                &plots,
                &stem,
            )?;
            let cap = format!("#{} {} in {} (event {})", e.rank, e.kind, e.log, e.event);
            Ok((
                e.rank,
                read_png(
                    &plots.join(format!("{stem}.png")),
                    &format!("event-{}", e.rank),
                    cap,
                )?,
            ))
        })
        .collect();
    for d in drawn {
        let (rank, im) = d?;
        if let Some(e) = report.worst_events.iter_mut().find(|e| e.rank == rank) {
            e.plot = Some(format!("plots/event_{rank:02}.png"));
            list.push((im.caption.clone(), format!("plots/event_{rank:02}.png")));
        }
        images.events.push((rank, im));
    }
    images.events.sort_by_key(|(r, _)| *r);
    for e in &report.worst_events {
        let Some(plot) = e.pre_crash.as_ref().and_then(|p| p.plot.as_ref()) else {
            continue;
        };
        let cap = format!(
            "#{} pre-crash record: {} (event {})",
            e.rank, e.log, e.event
        );
        images.records.push((
            e.rank,
            read_png(
                &out.join(plot),
                &format!("precrash-plot-{}", e.rank),
                cap.clone(),
            )?,
        ));
        list.push((cap, plot.clone()));
    }
    Ok((images, list))
}

/// Writes the report folder `out`.
pub fn write_report(
    report: &mut Report,
    set: &ScanSet,
    dirs: &[PathBuf],
    out: &Path,
    formats: Formats,
    title: &str,
) -> Result<Written, ReportError> {
    std::fs::create_dir_all(out).map_err(|e| io(out, e))?;
    let mut written = Written::default();
    let (images, plots) = if formats.html || formats.md {
        draw_plots(report, set, dirs, out)?
    } else {
        (Images::default(), Vec::new())
    };
    // Each plot as PNG and, where drawn beside it, SVG; the pre-crash records' plots too.
    let pre_crash = report
        .worst_events
        .iter()
        .filter_map(|e| e.pre_crash.as_ref().and_then(|r| r.plot.clone()));
    for png in plots.iter().map(|(_, f)| f.clone()).chain(pre_crash) {
        let svg = Path::new(&png).with_extension("svg");
        written.files.push(PathBuf::from(&png));
        if out.join(&svg).is_file() {
            written.files.push(svg);
        }
    }
    let mut put = |name: &str, text: String| -> Result<(), ReportError> {
        let p = out.join(name);
        std::fs::write(&p, text).map_err(|e| io(&p, e))?;
        written.files.push(PathBuf::from(name));
        Ok(())
    };
    if formats.json {
        let json = serde_json::to_string_pretty(report).map_err(|e| ReportError::Io {
            path: out.join("report.json"),
            message: e.to_string(),
        })?;
        put("report.json", json)?;
    }
    if formats.md {
        put("report.md", markdown::render(report, title, &plots))?;
    }
    if formats.html {
        put("report.html", html::render(report, &images, title))?;
    }
    Ok(written)
}
