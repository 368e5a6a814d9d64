//! Plot styling shared by everything that draws (the generator's, the experiments', the
//! report's and `query`'s plots), so that they look alike.

use plotters::coord::CoordTranslate;
use plotters::prelude::*;

/// The legend every line plot draws: a translucent white box with a black border at `pos`,
/// labels in `font` (plotters' default text when None).
pub fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    pos: SeriesLabelPosition,
    font: Option<(&'static str, u32)>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let mut legend = chart.configure_series_labels();
    legend
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(pos);
    if let Some(f) = font {
        legend.label_font(f);
    }
    legend.draw()
}
