//! The report's charts: lines over a numeric axis, box plots per category, and a
//! labelled scatter plot (t-SNE).

use crate::{colour, Figure, FAMILY};
use plotters::coord::Shift;
use plotters::data::Quartiles;
use plotters::prelude::*;

/// One line of a [`LineChart`].
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// `(x, y)` points; `y = None` leaves a gap.
    pub points: Vec<(f64, Option<f64>)>,
    /// Drawn dashed (a reference line).
    pub dashed: bool,
}

/// Lines over a numeric x axis.
#[derive(Debug, Clone, PartialEq)]
pub struct LineChart {
    /// Caption.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Range of the y axis.
    pub y_range: (f64, f64),
    /// Logarithmic x axis.
    pub log_x: bool,
}

fn x_bounds(xs: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in xs {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi <= lo {
        hi = lo + 1.0;
    }
    (lo, hi)
}

impl Figure for LineChart {
    fn size(&self) -> (u32, u32) {
        (720, 420)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (lo, hi) = x_bounds(
            self.series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.0)),
        );
        let (lo, hi) = if self.log_x {
            (lo.max(1e-9).ln(), hi.max(1e-9).ln())
        } else {
            (lo, hi)
        };
        let pad = (hi - lo) * 0.04;
        let fx = |x: f64| if self.log_x { x.max(1e-9).ln() } else { x };
        let log_x = self.log_x;
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, (FAMILY, 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(52)
            .build_cartesian_2d(lo - pad..hi + pad, self.y_range.0..self.y_range.1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(&|x| {
                if log_x {
                    format!("{:.0}", x.exp())
                } else {
                    format!("{x:.0}")
                }
            })
            .label_style((FAMILY, 12))
            .draw()
            .map_err(e)?;
        for (i, s) in self.series.iter().enumerate() {
            let c = colour(i);
            let style = ShapeStyle::from(&c).stroke_width(2);
            // Consecutive defined points form the segments.
            let mut segments: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
            for &(x, y) in &s.points {
                match y {
                    Some(y) => segments.last_mut().expect("one segment").push((fx(x), y)),
                    None => segments.push(Vec::new()),
                }
            }
            let mut first = true;
            for seg in segments.into_iter().filter(|s| !s.is_empty()) {
                let anno = if s.dashed {
                    chart
                        .draw_series(DashedLineSeries::new(seg.clone(), 8, 5, style))
                        .map_err(e)?
                } else {
                    chart
                        .draw_series(LineSeries::new(seg.clone(), style))
                        .map_err(e)?
                };
                if first {
                    anno.label(&s.name).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
                    first = false;
                }
                chart
                    .draw_series(seg.iter().map(|&p| Circle::new(p, 3, c.filled())))
                    .map_err(e)?;
            }
        }
        legend(&mut chart, SeriesLabelPosition::LowerRight)
    }
}

/// Box plots: for each category on the x axis, one box per series.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxPlot {
    /// Caption.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// Category names, left to right.
    pub categories: Vec<String>,
    /// Per series: its name and, per category, the values (may be empty).
    pub series: Vec<(String, Vec<Vec<f64>>)>,
}

impl Figure for BoxPlot {
    fn size(&self) -> (u32, u32) {
        (720, 420)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let n = self.categories.len().max(1);
        let y_max = self
            .series
            .iter()
            .flat_map(|(_, v)| v.iter().flatten())
            .fold(1.0f64, |m, &x| m.max(x))
            * 1.08;
        let cats = self.categories.clone();
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, (FAMILY, 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(52)
            .build_cartesian_2d(-0.5f64..n as f64 - 0.5, 0.0..y_max)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_labels(n)
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < cats.len() {
                    cats[i as usize].clone()
                } else {
                    String::new()
                }
            })
            .label_style((FAMILY, 12))
            .draw()
            .map_err(e)?;
        let m = self.series.len().max(1) as f64;
        let width = 0.7 / m;
        for (si, (name, per_cat)) in self.series.iter().enumerate() {
            let c = colour(si);
            let mut labelled = false;
            for (ci, values) in per_cat.iter().enumerate() {
                if values.is_empty() {
                    continue;
                }
                let q = Quartiles::new(values).values();
                let x0 = ci as f64 - 0.35 + si as f64 * width;
                let x1 = x0 + width * 0.85;
                let xm = (x0 + x1) / 2.0;
                // Whiskers end at the fences or at the data, whichever is nearer.
                let (min, max) = values
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                        (a.min(v), b.max(v))
                    });
                let (lo, q1, med, q3, hi) = (
                    f64::from(q[0]).max(min),
                    f64::from(q[1]),
                    f64::from(q[2]),
                    f64::from(q[3]),
                    f64::from(q[4]).min(max),
                );
                let anno = chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x0, q1), (x1, q3)],
                        c.mix(0.35).filled(),
                    )))
                    .map_err(e)?;
                if !labelled {
                    anno.label(name.as_str()).legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.mix(0.5).filled())
                    });
                    labelled = true;
                }
                let s = ShapeStyle::from(&c).stroke_width(2);
                for seg in [
                    vec![(x0, med), (x1, med)],
                    vec![(xm, q3), (xm, hi)],
                    vec![(xm, q1), (xm, lo)],
                    vec![(x0, q1), (x1, q1), (x1, q3), (x0, q3), (x0, q1)],
                ] {
                    chart
                        .draw_series(std::iter::once(PathElement::new(seg, s)))
                        .map_err(e)?;
                }
            }
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)
    }
}

/// Labelled points coloured by group.
#[derive(Debug, Clone, PartialEq)]
pub struct Scatter {
    /// Caption.
    pub title: String,
    /// `(x, y, group, label)`.
    pub points: Vec<(f64, f64, usize, String)>,
    /// Legend name of each group.
    pub groups: Vec<String>,
}

impl Figure for Scatter {
    fn size(&self) -> (u32, u32) {
        (520, 460)
    }

    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let (x0, x1) = x_bounds(self.points.iter().map(|p| p.0));
        let (y0, y1) = x_bounds(self.points.iter().map(|p| p.1));
        let (px, py) = ((x1 - x0) * 0.2, (y1 - y0) * 0.12);
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, (FAMILY, 16))
            .margin(12)
            .build_cartesian_2d(x0 - px..x1 + px, y0 - py..y1 + py)
            .map_err(e)?;
        for (g, name) in self.groups.iter().enumerate() {
            let c = colour(g);
            let pts: Vec<&(f64, f64, usize, String)> =
                self.points.iter().filter(|p| p.2 == g).collect();
            if pts.is_empty() {
                continue;
            }
            chart
                .draw_series(pts.iter().map(|p| Circle::new((p.0, p.1), 5, c.filled())))
                .map_err(e)?
                .label(name.as_str())
                .legend(move |(x, y)| Circle::new((x + 6, y), 5, c.filled()));
            chart
                .draw_series(pts.iter().map(|p| {
                    Text::new(
                        p.3.clone(),
                        (p.0, p.1),
                        TextStyle::from((FAMILY, 11).into_font()).color(&BLACK),
                    )
                }))
                .map_err(e)?;
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft)
    }
}

/// The legend box every chart uses.
fn legend<'a, DB: DrawingBackend + 'a, X: Ranged, Y: Ranged>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    position: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FAMILY, 12))
        .position(position)
        .draw()
        .map_err(|e| e.to_string())
}
