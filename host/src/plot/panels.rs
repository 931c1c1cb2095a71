//! The study's figures laid out like the paper's: side-by-side panels sharing one y axis fitted
//! to the data, lines with their 95 % bands, a sequential palette for an ordered factor (the
//! CR skew: darker = more high-CR scenarios), the baseline dashed, and the legend in its own
//! column right of the panels, never over the data ([`panels`]); and final scores as points with
//! their intervals, each seed a dot ([`intervals`]).

use super::{category, render_png, PlotError, FONT};
use plotters::prelude::*;
use std::path::Path;

/// One line of a panel: (x, mean, band low, band high) points.
#[derive(Debug, Clone)]
pub struct Line {
    /// Legend entry (lines of one label share it across panels).
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Drawn dashed (the baseline).
    pub dashed: bool,
    /// (x, mean, low, high), by x.
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// One panel: a title and its lines.
#[derive(Debug, Clone)]
pub struct Panel {
    /// The panel's caption (e.g. `obstacles 1/2/4`).
    pub title: String,
    /// Its lines.
    pub lines: Vec<Line>,
}

/// A figure of [`Panel`]s.
#[derive(Debug, Clone)]
pub struct Panels {
    /// Caption over all panels.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// The panels, left to right.
    pub panels: Vec<Panel>,
}

/// The colour at `t` ∈ [0, 1] of a sequential light-to-dark ramp (ColorBrewer's YlOrRd
/// stops): light yellow for t = 0, dark red for t = 1.
pub fn sequential(t: f64) -> RGBColor {
    const STOPS: [(f64, f64, f64); 4] = [
        (254.0, 204.0, 92.0),
        (253.0, 141.0, 60.0),
        (227.0, 26.0, 28.0),
        (110.0, 0.0, 38.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let pos = t * (STOPS.len() - 1) as f64;
    let i = (pos.floor() as usize).min(STOPS.len() - 2);
    let f = pos - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A y range fitted to `values` with a margin of 8 % of their span (at least 0.02), within
/// [0, 1].
pub(super) fn fitted(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(0.02);
    ((lo - pad).max(0.0), (hi + pad).min(1.0))
}

/// Width of the legend column, in pixels.
const LEGEND: u32 = 230;

/// Draws the legend entries (label, colour, dashed) in `area`, top to bottom.
fn legend(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    entries: &[(String, RGBColor, bool)],
) -> Result<(), Box<dyn std::error::Error>> {
    let style = TextStyle::from((FONT, 14)).color(&BLACK);
    for (k, (label, color, dashed)) in entries.iter().enumerate() {
        let y = 60 + 22 * k as i32;
        if *dashed {
            for s in 0..3 {
                let x = 8 + 10 * s;
                area.draw(&PathElement::new(
                    vec![(x, y), (x + 6, y)],
                    color.stroke_width(3),
                ))?;
            }
        } else {
            area.draw(&PathElement::new(
                vec![(8, y), (34, y)],
                color.stroke_width(3),
            ))?;
        }
        area.draw(&Text::new(label.clone(), (42, y - 8), style.clone()))?;
    }
    Ok(())
}

/// Draws [`Panels`] into a PNG: panels of equal width, one y axis fitted to every band.
pub fn panels(path: &Path, fig: &Panels) -> Result<(), PlotError> {
    let n = fig.panels.len().max(1) as u32;
    let panel_w = if n == 1 { 760 } else { 520 };
    let (w, h) = (panel_w * n + LEGEND, 600);
    let all = fig
        .panels
        .iter()
        .flat_map(|p| p.lines.iter())
        .flat_map(|l| l.points.iter());
    let (y0, y1) = fitted(all.clone().flat_map(|p| [p.2, p.3, p.1]));
    let (x0, x1) = all.fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
    let mut entries: Vec<(String, RGBColor, bool)> = Vec::new();
    for l in fig.panels.iter().flat_map(|p| p.lines.iter()) {
        if !entries.iter().any(|e| e.0 == l.label) {
            entries.push((l.label.clone(), l.color, l.dashed));
        }
    }
    let steps = x1 >= 1000.0;
    render_png(path, (w, h), |root| {
        let root = root.titled(&fig.title, (FONT, 22))?;
        let (plots, side) = root.split_horizontally(panel_w * n);
        for (area, p) in plots.split_evenly((1, n as usize)).iter().zip(&fig.panels) {
            let mut chart = ChartBuilder::on(area)
                .caption(&p.title, (FONT, 17))
                .margin(10)
                .x_label_area_size(42)
                .y_label_area_size(58)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            let millions = |x: &f64| format!("{}", x / 1e6);
            let mut mesh = chart.configure_mesh();
            mesh.x_desc(if steps {
                format!("{} (10⁶)", fig.x_label)
            } else {
                fig.x_label.clone()
            })
            .y_desc(fig.y_label.as_str())
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 15));
            if steps {
                mesh.x_label_formatter(&millions);
            }
            mesh.draw()?;
            for l in &p.lines {
                let mut outline: Vec<(f64, f64)> = l.points.iter().map(|q| (q.0, q.3)).collect();
                outline.extend(l.points.iter().rev().map(|q| (q.0, q.2)));
                chart.draw_series(std::iter::once(Polygon::new(outline, l.color.mix(0.16))))?;
                let pts = l.points.iter().map(|q| (q.0, q.1));
                if l.dashed {
                    chart.draw_series(DashedLineSeries::new(pts, 7, 5, l.color.stroke_width(2)))?;
                } else {
                    chart.draw_series(LineSeries::new(pts, l.color.stroke_width(2)))?;
                }
            }
        }
        legend(&side, &entries)
    })
}

/// One configuration's final scores for [`intervals`]: label, colour, every run's value and
/// the interval (mean, low, high) over them.
#[derive(Debug, Clone)]
pub struct Scores {
    /// The configuration.
    pub label: String,
    /// Its colour.
    pub color: RGBColor,
    /// One value per run (seed).
    pub values: Vec<f64>,
    /// (mean, low, high).
    pub interval: (f64, f64, f64),
}

/// Final scores as points with intervals, one column per configuration in side-by-side panels
/// (title, groups) sharing a y axis fitted to the data; each run is a small dot beside its
/// configuration's interval.
pub fn intervals(
    path: &Path,
    title: &str,
    y_label: &str,
    panels: &[(String, Vec<Scores>)],
) -> Result<(), PlotError> {
    let (y0, y1) = fitted(
        panels
            .iter()
            .flat_map(|p| p.1.iter())
            .flat_map(|g| g.values.iter().copied().chain([g.interval.1, g.interval.2])),
    );
    let widths: Vec<u32> = panels
        .iter()
        .map(|p| (90 + 78 * p.1.len() as u32).max(300))
        .collect();
    let w: u32 = widths.iter().sum::<u32>().max(640);
    render_png(path, (w, 560), |root| {
        let root = root.titled(title, (FONT, 20))?;
        let mut rest = root.clone();
        for ((caption, groups), pw) in panels.iter().zip(&widths) {
            let (area, right) = rest.split_horizontally(*pw);
            rest = right;
            let n = groups.len().max(1);
            let mut chart = ChartBuilder::on(&area)
                .caption(caption, (FONT, 16))
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(58)
                .build_cartesian_2d(-0.5..n as f64 - 0.5, y0..y1)?;
            chart
                .configure_mesh()
                .y_desc(y_label)
                .x_labels(n)
                .x_label_formatter(&|x| category(x, |i| groups.get(i).map(|g| g.label.clone())))
                .x_label_style((FONT, 12))
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 15))
                .disable_x_mesh()
                .draw()?;
            for (i, g) in groups.iter().enumerate() {
                let x = i as f64;
                let (m, lo, hi) = g.interval;
                let pen = g.color.stroke_width(2);
                if lo.is_finite() && hi.is_finite() {
                    chart.draw_series([
                        PathElement::new(vec![(x, lo), (x, hi)], pen),
                        PathElement::new(vec![(x - 0.12, lo), (x + 0.12, lo)], pen),
                        PathElement::new(vec![(x - 0.12, hi), (x + 0.12, hi)], pen),
                    ])?;
                }
                if m.is_finite() {
                    chart.draw_series(std::iter::once(Circle::new((x, m), 6, g.color.filled())))?;
                }
                chart.draw_series(
                    g.values
                        .iter()
                        .filter(|v| v.is_finite())
                        .map(|&v| Circle::new((x + 0.22, v), 3, BLACK.mix(0.55).filled())),
                )?;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sequential_ramp_darkens_monotonically() {
        // Luminance (Rec. 709 weights) falls from t = 0 to t = 1: darker = more high-CR.
        let lum = |c: RGBColor| {
            0.2126 * f64::from(c.0) + 0.7152 * f64::from(c.1) + 0.0722 * f64::from(c.2)
        };
        let l: Vec<f64> = (0..=20)
            .map(|i| lum(sequential(f64::from(i) / 20.0)))
            .collect();
        assert!(l.windows(2).all(|w| w[1] < w[0]), "{l:?}");
        assert_eq!(sequential(-1.0), sequential(0.0));
        assert_eq!(sequential(f64::NAN), sequential(0.0));
    }

    #[test]
    fn the_y_range_fits_the_data() {
        assert_eq!(fitted([0.72, 0.81].into_iter()), (0.72 - 0.02, 0.81 + 0.02));
        let (lo, hi) = fitted([0.2, 0.7].into_iter());
        assert!((lo - 0.16).abs() < 1e-12 && (hi - 0.74).abs() < 1e-12);
        assert_eq!(fitted([0.0, 1.0].into_iter()), (0.0, 1.0));
        assert_eq!(fitted(std::iter::empty()), (0.0, 1.0));
    }
}
