//! Plot styling shared by everything that draws (the generator's, the experiments', the
//! report's and `query`'s plots), so that they look alike, and the backends they draw on.
//!
//! Text is laid out with an embedded DejaVu Sans (`fonts/`, its licence beside it) through
//! plotters' `ab_glyph` feature: no system font library is needed to build or to run, and a
//! figure looks the same on every machine.

use plotters::coord::CoordTranslate;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::Path;
use std::sync::Once;

/// DejaVu Sans (Bitstream Vera licence, `fonts/LICENSE-DejaVu.txt`).
static DEJAVU_SANS: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// Registers the embedded font as plotters' `sans-serif` (every figure's family) once.
pub fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font (a test checks it), so this cannot fail.
        let _ = register_font("sans-serif", FontStyle::Normal, DEJAVU_SANS);
    });
}

/// A PNG backend for `path` with the fonts registered.
pub fn bitmap<P: AsRef<Path> + ?Sized>(path: &P, size: (u32, u32)) -> BitMapBackend<'_> {
    register_fonts();
    BitMapBackend::new(path, size)
}

/// An SVG backend for `path` with the fonts registered.
pub fn svg<P: AsRef<Path> + ?Sized>(path: &P, size: (u32, u32)) -> SVGBackend<'_> {
    register_fonts();
    SVGBackend::new(path, size)
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_font_registers_and_draws_text() {
        assert!(register_font("check", FontStyle::Normal, DEJAVU_SANS).is_ok());
        let dir = std::env::temp_dir().join(format!("mlcp-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let png = dir.join("t.png");
        {
            let root = bitmap(&png, (200, 60)).into_drawing_area();
            root.fill(&WHITE).unwrap();
            root.draw_text(
                "alert 1.2 s",
                &("sans-serif", 20).into_font().color(&BLACK),
                (5, 5),
            )
            .unwrap();
            root.present().unwrap();
        }
        let img = std::fs::read(&png).unwrap();
        assert!(img.starts_with(b"\x89PNG"), "not a PNG");
        std::fs::remove_dir_all(&dir).ok();
    }
}
