//! One kind of figure, drawn with plotters into a PNG and an SVG: lines with translucent
//! bands (an estimate and its interval at each x), a legend column on the right, and an
//! optional log₁₀ x axis (x = 0 is drawn one decade left of the smallest positive x and
//! labelled 0). Text uses the embedded DejaVu Sans, so no system fonts are needed.

use crate::ReportError;
use lida_experiment::figure::{FONT, PALETTE};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Both files' size in pixels.
const SIZE: (u32, u32) = (1000, 600);
/// The legend column's width.
const LEGEND: u32 = 230;
/// A point of a band: (x, estimate, low, high).
pub type Point = (f64, f64, f64, f64);

/// One line with its band.
#[derive(Clone, Debug)]
pub struct Band {
    /// Its legend.
    pub name: String,
    /// Its points, in x order.
    pub points: Vec<Point>,
}

/// A figure's texts and axis.
#[derive(Clone, Debug)]
pub struct Figure<'a> {
    /// Title.
    pub title: &'a str,
    /// x axis label.
    pub x_label: &'a str,
    /// y axis label.
    pub y_label: &'a str,
    /// Whether x is drawn on a log₁₀ scale.
    pub log_x: bool,
}

fn ensure_font() {
    // The figures of `lida experiment` and of the report share the embedded font and colours;
    // a font that cannot be registered leaves plotters' default.
    let _ = lida_experiment::figure::ensure_font();
}

/// Whether positive `xs` span at least two decades (then a log axis reads better).
pub fn spans_decades(xs: &[f64]) -> bool {
    let positive: Vec<f64> = xs.iter().copied().filter(|x| *x > 0.0).collect();
    let (lo, hi) = positive
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(lo, hi), x| {
            (lo.min(*x), hi.max(*x))
        });
    positive.len() >= 2 && hi / lo >= 100.0
}

/// Draws `bands` as `stem.png` and `stem.svg`; returns the PNG's path.
pub fn draw(stem: &Path, figure: &Figure<'_>, bands: &[Band]) -> Result<PathBuf, ReportError> {
    ensure_font();
    let bands = if figure.log_x {
        to_log(bands)
    } else {
        bands.to_vec()
    };
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let fail = |e: String| ReportError::Figure(png.clone(), e);
    plot(
        BitMapBackend::new(&png, SIZE).into_drawing_area(),
        figure,
        &bands,
    )
    .map_err(|e| fail(e.to_string()))?;
    plot(
        SVGBackend::new(&svg, SIZE).into_drawing_area(),
        figure,
        &bands,
    )
    .map_err(|e| fail(e.to_string()))?;
    Ok(png)
}

/// The smallest positive x, for where 0 goes on a log axis.
fn min_positive(bands: &[Band]) -> f64 {
    bands
        .iter()
        .flat_map(|b| b.points.iter().map(|p| p.0))
        .filter(|x| *x > 0.0)
        .fold(f64::INFINITY, f64::min)
}

fn to_log(bands: &[Band]) -> Vec<Band> {
    let zero_at = min_positive(bands).log10() - 1.0;
    let map = |x: f64| if x > 0.0 { x.log10() } else { zero_at };
    bands
        .iter()
        .map(|b| Band {
            name: b.name.clone(),
            points: b
                .points
                .iter()
                .map(|&(x, y, lo, hi)| (map(x), y, lo, hi))
                .collect(),
        })
        .collect()
}

fn ranges(bands: &[Band]) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let all = || bands.iter().flat_map(|b| b.points.iter());
    let fold = |f: fn(&Point) -> (f64, f64)| {
        all()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (a, b)| {
                (lo.min(a), hi.max(b))
            })
    };
    let pad = |(lo, hi): (f64, f64)| {
        if lo > hi {
            0.0..1.0
        } else {
            let p = ((hi - lo) * 0.05).max(1e-9);
            (lo - p)..(hi + p)
        }
    };
    (
        pad(fold(|p| (p.0, p.0))),
        pad(fold(|p| (p.2.min(p.1), p.3.max(p.1)))),
    )
}

fn plot<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    figure: &Figure<'_>,
    bands: &[Band],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (area, legend) = root.split_horizontally(SIZE.0 - LEGEND);
    let (x, y) = ranges(bands);
    let log_x = figure.log_x;
    let mut chart = ChartBuilder::on(&area)
        .caption(figure.title, (FONT, 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc(figure.x_label)
        .y_desc(figure.y_label)
        .label_style((FONT, 14))
        .x_label_formatter(&|v| {
            if log_x {
                format!("{:.0e}", 10f64.powf(*v))
            } else {
                format!("{v}")
            }
        })
        .draw()?;
    for (i, band) in bands.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        let area: Vec<(f64, f64)> = band
            .points
            .iter()
            .map(|p| (p.0, p.3))
            .chain(band.points.iter().rev().map(|p| (p.0, p.2)))
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(
            area,
            colour.mix(0.18).filled(),
        )))?;
        let line = band.points.iter().map(|p| (p.0, p.1));
        chart.draw_series(LineSeries::new(line, colour.stroke_width(2)))?;
        let y = 40 + 22 * i as i32;
        legend.draw(&Rectangle::new([(8, y - 6), (28, y + 6)], colour.filled()))?;
        legend.draw(&Text::new(band.name.clone(), (34, y - 8), (FONT, 14)))?;
    }
    root.present()
}
