//! SVG figures of the campaign (plotters, SVG backend only): error curves on a logarithmic
//! y axis with the requirement lines drawn dashed.
//!
//! Points that cannot be drawn on a log axis (non-positive, NaN: no estimate yet) are left
//! out, and a curve is broken there rather than bridged.

use std::path::Path;

use anyhow::{Context as _, bail};
use plotters::prelude::*;

/// One curve: legend label and (x, y) points in plot units.
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// Points in x order.
    pub points: Vec<(f64, f64)>,
}

/// A horizontal reference line (a requirement), drawn dashed in black.
pub struct Line {
    /// Legend text.
    pub label: String,
    /// Height in y units.
    pub y: f64,
}

/// A figure: a title, axis names, curves and requirement lines.
pub struct Figure {
    /// Caption.
    pub title: String,
    /// x-axis name with its unit.
    pub x_label: String,
    /// y-axis name with its unit (the axis is logarithmic).
    pub y_label: String,
    /// Curves.
    pub curves: Vec<Curve>,
    /// Requirement lines.
    pub lines: Vec<Line>,
}

/// Curve colours, in order (distinguishable in print and for red-green colour blindness:
/// the Okabe-Ito palette).
const COLOURS: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(240, 228, 66),
];

/// A log-axis tick: plain below 10^4 and above 10^-3 (trailing zeros dropped), else
/// scientific.
fn tick_label(y: f64) -> String {
    if (1e-3..1e4).contains(&y.abs()) {
        let text = format!("{y:.4}");
        text.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        format!("{y:.0e}")
    }
}

fn drawable(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite() && p.1 > 0.0
}

/// The runs of consecutive drawable points of a curve.
fn segments(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut open = false;
    for p in points {
        if drawable(p) {
            if !open {
                out.push(Vec::new());
                open = true;
            }
            if let Some(segment) = out.last_mut() {
                segment.push(*p);
            }
        } else {
            open = false;
        }
    }
    out
}

impl Figure {
    /// Draws the figure into `path` (900 x 500 px SVG).
    ///
    /// # Errors
    /// A message naming the file if there is nothing to draw or the backend fails.
    pub fn write_svg(&self, path: &Path) -> anyhow::Result<()> {
        self.draw(path)
            .with_context(|| format!("plot {}", path.display()))
    }

    fn draw(&self, path: &Path) -> anyhow::Result<()> {
        let all: Vec<(f64, f64)> = self
            .curves
            .iter()
            .flat_map(|c| c.points.iter().copied())
            .filter(drawable)
            .chain(self.lines.iter().map(|l| (f64::NAN, l.y)))
            .collect();
        let x = all.iter().map(|p| p.0).filter(|x| x.is_finite());
        let (x_min, x_max) = x.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
        let (y_min, y_max) = all
            .iter()
            .map(|p| p.1)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
                (lo.min(y), hi.max(y))
            });
        if !(x_min.is_finite() && y_min.is_finite()) {
            bail!("no drawable point");
        }
        // Half a decade of room on the log axis; a single x gets a unit of room each side.
        let (x_min, x_max) = if x_max > x_min {
            (x_min, x_max)
        } else {
            (x_min - 1.0, x_max + 1.0)
        };
        let (y_min, y_max) = (y_min / 3.0, y_max * 3.0);
        let root = SVGBackend::new(path, (900, 500)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x_min..x_max, (y_min..y_max).log_scale())?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .y_label_formatter(&|y| tick_label(*y))
            .draw()?;
        for (i, curve) in self.curves.iter().enumerate() {
            let colour = COLOURS[i % COLOURS.len()];
            let style = colour.stroke_width(2);
            for (j, segment) in segments(&curve.points).into_iter().enumerate() {
                let series = chart.draw_series(LineSeries::new(segment, style))?;
                if j == 0 {
                    series.label(curve.label.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                    });
                }
            }
        }
        for line in &self.lines {
            let series = chart.draw_series(DashedLineSeries::new(
                [(x_min, line.y), (x_max, line.y)],
                8,
                6,
                BLACK.stroke_width(1),
            ))?;
            series
                .label(line.label.as_str())
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(100.0), "100");
        assert_eq!(tick_label(0.05), "0.05");
        assert_eq!(tick_label(2e5), "2e5");
    }

    #[test]
    fn curves_break_at_points_a_log_axis_cannot_show() {
        let points = [
            (0.0, f64::NAN),
            (1.0, 2.0),
            (2.0, 3.0),
            (3.0, 0.0),
            (4.0, 5.0),
        ];
        assert_eq!(
            segments(&points),
            vec![vec![(1.0, 2.0), (2.0, 3.0)], vec![(4.0, 5.0)]]
        );
    }
}
