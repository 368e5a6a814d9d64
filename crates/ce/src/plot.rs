//! Plots of a run (PNG and SVG): one vanilla/perturbed pair on the lane grid (the paper's
//! Fig. 5) and gamma_t per CE iteration for every batch.

use super::error::OutputError;
use mlcp_frame::geom::Obb;
use mlcp_frame::TrajectoryFrame;
use mlcp_plot::draw_legend;
use mlcp_sim::Road;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

type Res = Result<(), String>;

fn plot_err(path: &Path, message: String) -> OutputError {
    OutputError::Plot {
        path: path.to_path_buf(),
        message,
    }
}

/// Draws the pair on the grid: ego (perturbed world), adversary vanilla and perturbed paths, the
/// independent adversary, and the bounding boxes at the collision.
pub fn plot_pair(
    dir: &Path,
    road: &Road,
    vanilla: &TrajectoryFrame,
    perturbed: &TrajectoryFrame,
) -> Result<(), OutputError> {
    let png = dir.join("pair_on_grid.png");
    let svg = dir.join("pair_on_grid.svg");
    draw_pair(
        mlcp_plot::bitmap(&png, (1400, 420)).into_drawing_area(),
        road,
        vanilla,
        perturbed,
    )
    .map_err(|m| plot_err(&png, m))?;
    draw_pair(
        mlcp_plot::svg(&svg, (1400, 420)).into_drawing_area(),
        road,
        vanilla,
        perturbed,
    )
    .map_err(|m| plot_err(&svg, m))?;
    Ok(())
}

fn xy(frame: &TrajectoryFrame, id: u64) -> Vec<(f64, f64)> {
    frame
        .track(id)
        .map(|t| t.x.iter().zip(t.y).map(|(&x, &y)| (x, y)).collect())
        .unwrap_or_default()
}

fn draw_pair<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    road: &Road,
    vanilla: &TrajectoryFrame,
    perturbed: &TrajectoryFrame,
) -> Res {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let series = [
        (xy(perturbed, 0), BLACK, "ego (perturbed world)"),
        (xy(vanilla, 1), BLUE, "adversary, vanilla"),
        (xy(perturbed, 1), RED, "adversary, perturbed"),
        (
            xy(perturbed, 2),
            RGBColor(120, 120, 120),
            "independent adversary (perturbed world)",
        ),
    ];
    let xs = series.iter().flat_map(|s| s.0.iter().map(|p| p.0));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let (x0, x1) = (
        (x0 / road.cell_length).floor() * road.cell_length - road.cell_length,
        (x1 / road.cell_length).ceil() * road.cell_length + road.cell_length,
    );
    let (y0, y1) = road.edges();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Vanilla/perturbed pair on the lane grid",
            ("sans-serif", 22),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("longitudinal position x (m); grid cells are one vehicle length")
        .y_desc("lateral y (m)")
        .draw()
        .map_err(e)?;
    // Grid: cells half a lane wide, centred on lane centres and lane lines.
    let grey = RGBColor(225, 225, 225);
    let mut x = x0;
    while x <= x1 {
        chart
            .draw_series(LineSeries::new([(x, y0), (x, y1)], grey))
            .map_err(e)?;
        x += road.cell_length;
    }
    for j in 0..=2 * road.lanes {
        let y = y0 + j as f64 * 0.5 * road.lane_width - 0.25 * road.lane_width;
        if y > y0 && y < y1 {
            chart
                .draw_series(LineSeries::new([(x0, y), (x1, y)], grey))
                .map_err(e)?;
        }
    }
    for k in 0..=road.lanes {
        let y = y0 + k as f64 * road.lane_width;
        chart
            .draw_series(LineSeries::new(
                [(x0, y), (x1, y)],
                BLACK.mix(0.6).stroke_width(2),
            ))
            .map_err(e)?;
    }
    for (pts, color, label) in &series {
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(e)?
            .label(*label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    // Bounding boxes at the perturbed path's last sample (the collision).
    for (id, color) in [(0u64, BLACK), (1, RED)] {
        if let Some(t) = perturbed.track(id) {
            let i = t.len() - 1;
            let b = Obb::new(t.x[i], t.y[i], t.yaw[i], t.length[i], t.width[i]);
            let mut c: Vec<(f64, f64)> = b.corners().to_vec();
            c.push(c[0]);
            chart
                .draw_series(LineSeries::new(c, color.stroke_width(2)))
                .map_err(e)?;
        }
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, None).map_err(e)?;
    root.present().map_err(e)
}

/// gamma_t per iteration, one line per batch, on a signed log scale.
pub fn plot_gamma(dir: &Path, batches: &[(u64, Vec<f64>)]) -> Result<(), OutputError> {
    let png = dir.join("gamma_per_iteration.png");
    let svg = dir.join("gamma_per_iteration.svg");
    draw_gamma(
        mlcp_plot::bitmap(&png, (1000, 600)).into_drawing_area(),
        batches,
    )
    .map_err(|m| plot_err(&png, m))?;
    draw_gamma(
        mlcp_plot::svg(&svg, (1000, 600)).into_drawing_area(),
        batches,
    )
    .map_err(|m| plot_err(&svg, m))?;
    Ok(())
}

fn slog(g: f64) -> f64 {
    g.signum() * (1.0 + g.abs()).log10()
}

fn draw_gamma<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    batches: &[(u64, Vec<f64>)],
) -> Res {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let max_it = batches.iter().map(|b| b.1.len()).max().unwrap_or(1).max(2);
    let vals = batches.iter().flat_map(|b| b.1.iter().map(|&g| slog(g)));
    let (lo, hi) = vals.fold((-1.0f64, 1.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "CE elite threshold gamma_t per iteration (one line per batch)",
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(1f64..max_it as f64, (lo - 0.2)..(hi + 0.2))
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("CE iteration t")
        .y_desc("sign(gamma) * log10(1 + |gamma|)  (cost units)")
        .draw()
        .map_err(e)?;
    chart
        .draw_series(LineSeries::new(
            [(1.0, 0.0), (max_it as f64, 0.0)],
            BLACK.stroke_width(2),
        ))
        .map_err(e)?
        .label("gamma = 0: batch ends below this line")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    for (i, (_, g)) in batches.iter().enumerate() {
        let color = Palette99::pick(i).mix(0.7);
        let pts: Vec<(f64, f64)> = g
            .iter()
            .enumerate()
            .map(|(t, &v)| ((t + 1) as f64, slog(v)))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color))
            .map_err(e)?;
        chart
            .draw_series(pts.into_iter().map(|p| Circle::new(p, 2, color.filled())))
            .map_err(e)?;
    }
    draw_legend(&mut chart, SeriesLabelPosition::MiddleRight, None).map_err(e)?;
    root.present().map_err(e)
}
