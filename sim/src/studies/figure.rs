//! How every figure of `cdsim plot` and `cdsim report` looks, in one place: the bundled font
//! (no system font lookup), the palette, the text sizes of a full figure and of a report's
//! panel, the legend, and the pair of PNG and SVG that each figure is written as.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};

/// The font of every figure's text, bundled so that a figure looks the same on every machine.
const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Okabe–Ito: distinguishable with every common colour-vision deficiency.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
];

/// The neutral grey of reference levels.
pub const GREY: RGBColor = RGBColor(90, 90, 90);

/// Text sizes (px) of a figure's title, axis labels and legend.
#[derive(Clone, Copy, Debug)]
pub struct Style {
    pub title: u32,
    pub label: u32,
    pub legend: u32,
}

impl Style {
    /// A figure of its own (`cdsim plot`).
    pub const FIGURE: Style = Style {
        title: 22,
        label: 14,
        legend: 14,
    };
    /// One panel of several (`cdsim report`).
    pub const PANEL: Style = Style {
        title: 18,
        label: 13,
        legend: 12,
    };

    /// The font of a text of `size` px.
    pub fn font(size: u32) -> (&'static str, u32) {
        ("sans-serif", size)
    }

    /// The legend of `chart`'s labelled series at `position`, on a light box.
    pub fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
        self,
        chart: &mut ChartContext<'a, DB, CT>,
        position: SeriesLabelPosition,
    ) -> Drawn {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(Style::font(self.legend))
            .position(position)
            .draw()
            .map_err(|e| e.to_string())
    }
}

/// What drawing a figure gives: nothing, or why not.
pub type Drawn = std::result::Result<(), String>;

/// Makes the bundled font the figures' `sans-serif` (once per process is enough; again is
/// harmless).
pub fn register_font() {
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
}

/// A colour-blind-safe sequential scale (light yellow at 0 to dark blue at 1, viridis-like).
pub fn sequential(r: f64) -> RGBColor {
    let stops = [
        (253.0, 231.0, 37.0),
        (94.0, 201.0, 98.0),
        (33.0, 145.0, 140.0),
        (59.0, 82.0, 139.0),
        (68.0, 1.0, 84.0),
    ];
    let x = r.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f64;
    let (a, b) = (stops[i], stops[i + 1]);
    let mix = |u: f64, v: f64| (u + (v - u) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn fail(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Plot {
        path: path.to_owned(),
        message: format!("cannot draw: {e}"),
    }
}

/// The same picture as `stem`.png and `stem`.svg; the files written.
pub fn both(
    stem: &Path,
    size: (u32, u32),
    png: impl Fn(DrawingArea<BitMapBackend<'_>, Shift>) -> Drawn,
    svg: impl Fn(DrawingArea<SVGBackend<'_>, Shift>) -> Drawn,
) -> Result<Vec<PathBuf>> {
    let p = stem.with_extension("png");
    let root = BitMapBackend::new(&p, size).into_drawing_area();
    png(root).map_err(|e| fail(&p, e))?;
    let s = stem.with_extension("svg");
    let root = SVGBackend::new(&s, size).into_drawing_area();
    svg(root).map_err(|e| fail(&s, e))?;
    Ok(vec![p, s])
}
