//! A picture of one trial of a run, top down: the arena and its walls, each box's path from
//! its start (outline) to its end (filled), and the robot's path from its start (grey disc) to
//! its end (black disc, with a heading tick). Drawn with plotters into a PNG, in metres at
//! equal scale on both axes, with the embedded DejaVu Sans.

use crate::ReportError;
use lida_core::Pose2;
use lida_core::config::WorldConfig;
use lida_experiment::figure::{FONT, PALETTE};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// The picture's width in pixels (its height follows the arena's aspect).
const WIDTH: u32 = 900;
/// The legend column's width in pixels.
const LEGEND: u32 = 190;

/// What one picture shows: the world, and the paths of one trial.
#[derive(Clone, Copy, Debug)]
pub struct ArenaPicture<'a> {
    /// The world (arena, walls, box sizes, robot radius).
    pub world: &'a WorldConfig,
    /// The robot's pose at each cycle.
    pub robot: &'a [Pose2],
    /// Per box (world order), its pose at each cycle.
    pub boxes: &'a [Vec<Pose2>],
    /// The title.
    pub title: &'a str,
}

/// The corners of a `w` × `h` rectangle centred at `pose`, turned by its heading.
fn rectangle(pose: &Pose2, w: f64, h: f64) -> Vec<(f64, f64)> {
    let (s, c) = pose.heading.sin_cos();
    [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .iter()
        .map(|(a, b)| {
            let (dx, dy) = (a * w / 2.0, b * h / 2.0);
            (pose.x + c * dx - s * dy, pose.y + s * dx + c * dy)
        })
        .collect()
}

/// A disc of radius `r` at `pose`, as a polygon.
fn disc(pose: &Pose2, r: f64) -> Vec<(f64, f64)> {
    (0..32)
        .map(|i| {
            let a = f64::from(i) * std::f64::consts::TAU / 32.0;
            (pose.x + r * a.cos(), pose.y + r * a.sin())
        })
        .collect()
}

/// Draws `picture` into the PNG `png`.
pub fn draw_arena(png: &Path, picture: &ArenaPicture<'_>) -> Result<(), ReportError> {
    let _ = lida_experiment::figure::ensure_font();
    let arena = &picture.world.arena;
    let plot_width = f64::from(WIDTH - LEGEND);
    let height = ((plot_width * arena.height / arena.width) as u32 + 60).clamp(200, 1400);
    let area = BitMapBackend::new(png, (WIDTH, height)).into_drawing_area();
    plot(area, picture).map_err(|e| ReportError::Figure(png.to_path_buf(), e.to_string()))
}

fn plot<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    picture: &ArenaPicture<'_>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (area, legend) = root.split_horizontally(WIDTH - LEGEND);
    let world = picture.world;
    let (w, h) = (world.arena.width, world.arena.height);
    let mut chart = ChartBuilder::on(&area)
        .caption(picture.title, (FONT, 20))
        .margin(10)
        .build_cartesian_2d(0.0..w, 0.0..h)?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(0.0, 0.0), (w, h)],
        BLACK.stroke_width(3),
    )))?;
    for wall in &world.walls {
        let pose = Pose2 {
            x: wall.x,
            y: wall.y,
            heading: wall.rotation_deg.to_radians(),
        };
        let corners = rectangle(&pose, wall.width, wall.height);
        chart.draw_series(std::iter::once(Polygon::new(corners, BLACK.filled())))?;
    }
    for (i, (path, config)) in picture.boxes.iter().zip(&world.boxes).enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        let (Some(first), Some(last)) = (path.first(), path.last()) else {
            continue;
        };
        let outline = rectangle(first, config.width, config.height);
        let closed = outline.iter().chain(outline.first()).copied();
        chart.draw_series(std::iter::once(PathElement::new(
            closed.collect::<Vec<_>>(),
            colour.stroke_width(1),
        )))?;
        let line = path.iter().map(|p| (p.x, p.y));
        chart.draw_series(LineSeries::new(line, colour.stroke_width(2)))?;
        let end = rectangle(last, config.width, config.height);
        chart.draw_series(std::iter::once(Polygon::new(end, colour.mix(0.7).filled())))?;
        let y = 40 + 22 * i as i32;
        legend.draw(&Rectangle::new([(8, y - 6), (28, y + 6)], colour.filled()))?;
        legend.draw(&Text::new(config.name.clone(), (34, y - 8), (FONT, 14)))?;
    }
    draw_robot(&mut chart, picture)?;
    let y = 40 + 22 * picture.boxes.len() as i32;
    legend.draw(&Rectangle::new([(8, y - 6), (28, y + 6)], BLACK.filled()))?;
    legend.draw(&Text::new("robot", (34, y - 8), (FONT, 14)))?;
    root.present()
}

/// The robot's path, its start as a grey disc, its end as a black one with a heading tick.
fn draw_robot<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    picture: &ArenaPicture<'_>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let r = picture.world.robot.radius;
    let (Some(first), Some(last)) = (picture.robot.first(), picture.robot.last()) else {
        return Ok(());
    };
    chart.draw_series(std::iter::once(Polygon::new(
        disc(first, r),
        BLACK.mix(0.25).filled(),
    )))?;
    let line = picture.robot.iter().map(|p| (p.x, p.y));
    chart.draw_series(LineSeries::new(line, BLACK.stroke_width(1)))?;
    chart.draw_series(std::iter::once(Polygon::new(disc(last, r), BLACK.filled())))?;
    let tip = (
        last.x + 1.6 * r * last.heading.cos(),
        last.y + 1.6 * r * last.heading.sin(),
    );
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(last.x, last.y), tip],
        BLACK.stroke_width(3),
    )))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rectangle_turned_a_quarter_swaps_its_sides() {
        let pose = Pose2 {
            x: 1.0,
            y: 2.0,
            heading: std::f64::consts::FRAC_PI_2,
        };
        let corners = rectangle(&pose, 0.4, 0.2);
        let xs: Vec<f64> = corners.iter().map(|c| c.0).collect();
        let ys: Vec<f64> = corners.iter().map(|c| c.1).collect();
        let span = |v: &[f64]| {
            v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
        };
        assert!((span(&xs) - 0.2).abs() < 1e-12, "{corners:?}");
        assert!((span(&ys) - 0.4).abs() < 1e-12, "{corners:?}");
    }
}
