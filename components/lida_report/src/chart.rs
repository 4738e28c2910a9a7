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
    /// Whether x counts trials (from 0): ticks only at whole trials.
    pub trials: bool,
    /// The x values to mark with a vertical line: a world's events and regime switches, by
    /// trial.
    pub marks: &'a [Mark],
}

/// A vertical line on a per-trial figure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Mark {
    /// The trial (from 0).
    pub trial: u64,
    /// What happened there.
    pub what: MarkKind,
}

/// What a [`Mark`] marks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum MarkKind {
    /// A world's `[[event]]` took effect in the trial: a grey line labelled `event` at the top.
    Event,
    /// A `[[regime]]` switched in the trial (in some run): a blue line, the first one labelled
    /// `regime switch` at the bottom (in a switching world nearly every trial has one).
    RegimeSwitch,
}

/// How many ticks a trial axis `span` wide asks for: at most one a trial, so that plotters
/// steps by whole trials (2 trials gave ticks at 1.1, 1.2, ...).
pub fn trial_ticks(span: f64) -> usize {
    (span.round().max(1.0) as usize + 1).min(12)
}

/// `v` with as many decimals as a tick on an axis `span` wide needs (no float noise such as
/// `1.7999999999999998`).
pub fn tick_label(v: f64, span: f64) -> String {
    let decimals = if span > 0.0 && span.is_finite() {
        (2.0 - span.log10().floor()).clamp(0.0, 6.0) as usize
    } else {
        2
    };
    let text = format!("{v:.decimals$}");
    // `-0.00` is 0.
    if text
        .trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        return text.trim_start_matches('-').to_owned();
    }
    text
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
    let (x_span, y_span) = (x.end - x.start, y.end - y.start);
    let (y_low, y_high) = (y.start, y.end);
    let x_ticks = match figure.trials {
        true => trial_ticks(x_span),
        false => 10,
    };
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
        .x_labels(x_ticks)
        .x_label_formatter(&|v| {
            if log_x {
                format!("{:.0e}", 10f64.powf(*v))
            } else if figure.trials {
                match (v - v.round()).abs() < 1e-9 {
                    true => format!("{}", v.round() as i64),
                    false => String::new(),
                }
            } else {
                tick_label(*v, x_span)
            }
        })
        .y_label_formatter(&|v| tick_label(*v, y_span))
        .draw()?;
    let mut labelled_switch = false;
    for mark in figure.marks {
        let x = mark.trial as f64;
        let (colour, label, at) = match mark.what {
            MarkKind::Event => (RGBColor(120, 120, 120), Some("event"), y_high),
            MarkKind::RegimeSwitch => {
                let label = (!labelled_switch).then_some("regime switch");
                labelled_switch = true;
                (RGBColor(70, 130, 180), label, y_low)
            }
        };
        chart.draw_series(LineSeries::new(
            [(x, y_low), (x, y_high)],
            colour.stroke_width(1),
        ))?;
        if let Some(label) = label {
            chart.draw_series(std::iter::once(Text::new(label, (x, at), (FONT, 12))))?;
        }
    }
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

#[cfg(test)]
mod tests {
    use super::{tick_label, trial_ticks};

    #[test]
    fn a_trial_axis_asks_for_no_more_ticks_than_trials() {
        // Two trials, 0 and 1, padded by 5%: two ticks, at 0 and 1.
        assert_eq!(trial_ticks(1.1), 2);
        assert_eq!(trial_ticks(9.9), 11);
        assert_eq!(trial_ticks(99.0), 12);
        assert_eq!(trial_ticks(0.0), 2);
    }

    /// Figure axes showed `1.7999999999999998`.
    #[test]
    fn tick_labels_are_rounded_to_the_axis() {
        assert_eq!(tick_label(1.7999999999999998, 2.0), "1.80");
        assert_eq!(tick_label(0.30000000000000004, 0.5), "0.300");
        assert_eq!(tick_label(1250.0, 3000.0), "1250");
        assert_eq!(tick_label(-0.0000001, 1.0), "0.00");
    }
}
