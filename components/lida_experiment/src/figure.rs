//! The paper's Fig. 5: the pusher's average reward so far against the
//! completed proportion of all steps, one line per condition (mean across
//! seeds) with a translucent 95 % confidence band, drawn with plotters into
//! a PNG and an SVG. Text uses the embedded DejaVu Sans font, so no system
//! fonts or fontconfig are needed.

use crate::stats::{MeanCi, mean_curve};
use crate::{ConditionResult, ExperimentError, Protocol};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{FontStyle, register_font};
use std::path::Path;
use std::sync::OnceLock;

/// Size of both figure files in pixels.
pub(crate) const FIGURE_SIZE: (u32, u32) = (1000, 600);

/// Title of the figure.
const TITLE: &str = "Pusher's average reward (paper Fig. 5)";

/// Font family all text is drawn in; the embedded font is registered under it.
pub const FONT: &str = "sans-serif";

/// Line colours (Tableau 10), cycled through by condition.
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// One condition's curve: x = completed proportion of all steps.
pub(crate) struct Series {
    /// Condition name, shown in the legend.
    name: String,
    /// `(x, mean and CI of the pusher's average reward)` per sample.
    points: Vec<(f64, MeanCi)>,
}

/// Registers the embedded DejaVu Sans with plotters, once per process.
pub fn ensure_font() -> Result<(), ExperimentError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(ExperimentError::Font)
    }
}

/// The figure's curves: per condition the point-wise mean across seeds,
/// sample i placed at x = (i + 1) · sample_every / total steps.
///
/// Errors if the runs of a condition have curves of different lengths, a
/// condition has no runs, or the protocol has no steps or `sample_every` 0
/// while there are samples to place.
pub(crate) fn figure_series(
    protocol: &Protocol,
    conditions: &[ConditionResult],
) -> Result<Vec<Series>, ExperimentError> {
    let total = protocol.total_steps() as f64;
    let every = f64::from(protocol.sample_every);
    conditions
        .iter()
        .map(|c| {
            if c.runs.is_empty() {
                return Err(ExperimentError::NoRuns {
                    condition: c.name.clone(),
                });
            }
            let curve = mean_curve(&c.runs)?;
            if !curve.is_empty() && (total == 0.0 || every == 0.0) {
                return Err(ExperimentError::InvalidProtocol(format!(
                    "condition `{}` has reward samples, but the protocol has {} total steps \
                     sampled every {} steps",
                    c.name,
                    protocol.total_steps(),
                    protocol.sample_every
                )));
            }
            let points = curve
                .into_iter()
                .enumerate()
                .map(|(i, m)| ((i + 1) as f64 * every / total, m))
                .collect();
            Ok(Series {
                name: c.name.clone(),
                points,
            })
        })
        .collect()
}

/// Axis ranges: x from 0 to max(1, last x); y spanning every band, padded.
fn ranges(series: &[Series]) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let x_max = series
        .iter()
        .flat_map(|s| s.points.iter().map(|(x, _)| *x))
        .fold(1.0_f64, f64::max);
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.points.iter())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (_, m)| {
            (lo.min(m.ci95[0]), hi.max(m.ci95[1]))
        });
    let y = if lo > hi {
        0.0..1.0
    } else if hi - lo < 1e-12 {
        let pad = (lo.abs() * 0.1).max(0.1);
        (lo - pad)..(hi + pad)
    } else {
        let pad = (hi - lo) * 0.05;
        (lo - pad)..(hi + pad)
    };
    (0.0..x_max, y)
}

/// Width of the legend column right of the plot, in pixels.
const LEGEND_WIDTH: u32 = 190;

/// Draws the figure onto `root` (any plotters backend): the plot on the
/// left, the legend in a column on the right, where it cannot hide a curve.
fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    series: &[Series],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (plot, legend) = root.split_horizontally(FIGURE_SIZE.0 - LEGEND_WIDTH);
    let (x_range, y_range) = ranges(series);
    let mut chart = ChartBuilder::on(&plot)
        .caption(TITLE, (FONT, 26))
        .margin(20)
        .x_label_area_size(55)
        .y_label_area_size(75)
        .build_cartesian_2d(x_range, y_range)?;
    chart
        .configure_mesh()
        .x_desc("Completed proportion of all steps")
        .y_desc("Pusher's average reward so far")
        .axis_desc_style((FONT, 18))
        .label_style((FONT, 14))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;

    // Bands first, so that every line is drawn over every band.
    for (i, s) in series.iter().enumerate() {
        if s.points.is_empty() {
            continue;
        }
        let color = PALETTE[i % PALETTE.len()];
        let band: Vec<(f64, f64)> = s
            .points
            .iter()
            .map(|(x, m)| (*x, m.ci95[1]))
            .chain(s.points.iter().rev().map(|(x, m)| (*x, m.ci95[0])))
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(band, color.mix(0.2).filled())))?;
    }
    for (i, s) in series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        chart.draw_series(LineSeries::new(
            s.points.iter().map(|(x, m)| (*x, m.mean)),
            color.stroke_width(2),
        ))?;
    }

    let label = TextStyle::from((FONT, 15).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    legend.draw(&Text::new(
        "mean ± 95% CI",
        (0, 62),
        label.color(&RGBColor(90, 90, 90)),
    ))?;
    for (i, s) in series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let y = 90 + 26 * i as i32;
        legend.draw(&Rectangle::new(
            [(0, y - 7), (26, y + 7)],
            color.mix(0.2).filled(),
        ))?;
        legend.draw(&PathElement::new([(0, y), (26, y)], color.stroke_width(3)))?;
        legend.draw(&Text::new(s.name.as_str(), (34, y), label.clone()))?;
    }
    root.present()
}

/// Renders the figure as SVG text; `path` only names the file in errors.
pub(crate) fn render_svg(series: &[Series], path: &Path) -> Result<String, ExperimentError> {
    ensure_font()?;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, FIGURE_SIZE).into_drawing_area();
        draw(root, series).map_err(|e| ExperimentError::Plot {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    }
    Ok(svg)
}

/// Renders the figure into the PNG file `path`.
pub(crate) fn write_png(series: &[Series], path: &Path) -> Result<(), ExperimentError> {
    ensure_font()?;
    let root = BitMapBackend::new(path, FIGURE_SIZE).into_drawing_area();
    draw(root, series).map_err(|e| ExperimentError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support;

    #[test]
    fn x_is_the_completed_proportion() {
        let series = figure_series(&test_support::protocol(), &test_support::conditions())
            .expect("valid records");
        assert_eq!(series.len(), 2);
        let xs: Vec<f64> = series[0].points.iter().map(|(x, _)| *x).collect();
        // 2 trials × 10 steps sampled every 5 steps.
        assert_eq!(xs, [0.25, 0.5, 0.75, 1.0]);
    }

    #[test]
    fn samples_without_steps_are_an_error() {
        let mut protocol = test_support::protocol();
        protocol.sample_every = 0;
        assert!(matches!(
            figure_series(&protocol, &test_support::conditions()),
            Err(ExperimentError::InvalidProtocol(_))
        ));
    }

    #[test]
    fn ranges_cover_every_band() {
        let series = figure_series(&test_support::protocol(), &test_support::conditions())
            .expect("valid records");
        let (x, y) = ranges(&series);
        assert_eq!(x, 0.0..1.0);
        for (_, m) in series.iter().flat_map(|s| &s.points) {
            assert!(y.start < m.ci95[0] && m.ci95[1] < y.end, "{y:?} vs {m:?}");
        }
        assert_eq!(ranges(&[]), (0.0..1.0, 0.0..1.0));
    }

    #[test]
    fn svg_names_every_condition() {
        let series = figure_series(&test_support::protocol(), &test_support::conditions())
            .expect("valid records");
        let svg = render_svg(&series, Path::new("figure5.svg")).expect("drawable");
        assert!(svg.contains("<svg"));
        assert!(svg.contains("Pusher&apos;s average reward") || svg.contains("Pusher's"));
        assert!(svg.contains("dynamic") && svg.contains("my_condition"));
    }
}
