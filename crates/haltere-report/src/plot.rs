//! SVG figures: x-y plots of lines and point clouds (pole maps, root loci, ellipsoid
//! sections, load curves), drawn with plotters' SVG backend.

use plotters::prelude::*;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// A polyline through the points.
    Line,
    /// Small filled dots (clouds).
    Dot,
    /// Crosses (poles).
    Cross,
    /// Open circles.
    Circle,
}

/// One series of a plot.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points `(x, y)`.
    pub points: Vec<(f64, f64)>,
    /// How to draw it.
    pub mark: Mark,
}

impl Series {
    /// A series.
    pub fn new(label: &str, points: Vec<(f64, f64)>, mark: Mark) -> Self {
        Self {
            label: label.into(),
            points,
            mark,
        }
    }
}

/// An x-y plot with labelled axes (label strings carry the unit, e.g. `"Re (rad/s)"`).
#[derive(Debug, Clone)]
pub struct Plot {
    /// Title.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// The series, drawn in order.
    pub series: Vec<Series>,
}

/// A colour per series index (a colour-blind-safe palette, Wong 2011, Nature Methods 8:441).
fn colour(i: usize) -> RGBColor {
    const P: [RGBColor; 7] = [
        RGBColor(0, 114, 178),
        RGBColor(213, 94, 0),
        RGBColor(0, 158, 115),
        RGBColor(204, 121, 167),
        RGBColor(230, 159, 0),
        RGBColor(86, 180, 233),
        RGBColor(0, 0, 0),
    ];
    P[i % P.len()]
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = if hi > lo {
        0.06 * (hi - lo)
    } else {
        0.5 * lo.abs().max(1.0)
    };
    (lo - pad, hi + pad)
}

impl Plot {
    /// A plot with no series yet.
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
        }
    }

    /// Adds a series.
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// The figure as an SVG document, `width` x `height` pixels.
    ///
    /// # Errors
    /// A plotters drawing error, as text.
    pub fn to_svg(&self, width: u32, height: u32) -> Result<String, String> {
        let mut buf = String::new();
        {
            let root = SVGBackend::with_string(&mut buf, (width, height)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| e.to_string())?;
            let all = || self.series.iter().flat_map(|s| s.points.iter());
            let (x0, x1) = range(all().map(|p| p.0));
            let (y0, y1) = range(all().map(|p| p.1));
            let mut chart = ChartBuilder::on(&root)
                .caption(&self.title, ("sans-serif", 16))
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(64)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc(&self.x_label)
                .y_desc(&self.y_label)
                .draw()
                .map_err(|e| e.to_string())?;
            for (i, s) in self.series.iter().enumerate() {
                let c = colour(i);
                let pts = s
                    .points
                    .iter()
                    .copied()
                    .filter(|p| p.0.is_finite() && p.1.is_finite());
                let anno = match s.mark {
                    Mark::Line => chart
                        .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                        .map_err(|e| e.to_string())?,
                    Mark::Dot => chart
                        .draw_series(pts.map(|p| Circle::new(p, 1, c.mix(0.35).filled())))
                        .map_err(|e| e.to_string())?,
                    Mark::Cross => chart
                        .draw_series(pts.map(|p| Cross::new(p, 5, c.stroke_width(2))))
                        .map_err(|e| e.to_string())?,
                    Mark::Circle => chart
                        .draw_series(pts.map(|p| Circle::new(p, 5, c.stroke_width(2))))
                        .map_err(|e| e.to_string())?,
                };
                anno.label(s.label.clone()).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(3))
                });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(|e| e.to_string())?;
            root.present().map_err(|e| e.to_string())?;
        }
        Ok(buf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svg_has_axis_labels_and_every_series() {
        let p = Plot::new("poles", "Re (rad/s)", "Im (rad/s)")
            .with(Series::new(
                "ours",
                vec![(-1.0, 2.0), (-1.0, -2.0)],
                Mark::Cross,
            ))
            .with(Series::new(
                "line",
                vec![(0.0, 0.0), (1.0, 1.0)],
                Mark::Line,
            ));
        let svg = p.to_svg(400, 300).expect("draws");
        assert!(svg.starts_with("<svg"));
        for t in ["Re (rad/s)", "Im (rad/s)", "ours", "line", "poles"] {
            assert!(svg.contains(t), "{t} missing");
        }
    }
}
