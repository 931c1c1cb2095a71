//! PNG figures with plotters' bitmap backend.
//!
//! Text needs no system font: plotters is built with its `ab_glyph` text backend, and the
//! Ubuntu Light TTF shipped inside the `epaint_default_fonts` crate is registered as
//! `sans-serif` once per process. A PNG is drawn into memory, encoded there (the `png` crate)
//! and written by the output rule (crate::output): atomically, beside the target.

mod panels;

pub use panels::{intervals, panels, sequential, Line, Panel, Panels, Scores};
use plotters::prelude::*;
use plotters::style::FontStyle;
pub use plotters::style::RGBColor;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// Family name the embedded font is registered under.
pub const FONT: &str = "sans-serif";

static FONT_INIT: Once = Once::new();

/// Registers the embedded font (idempotent).
pub fn init_font() {
    FONT_INIT.call_once(|| {
        // A bundled TTF that ab_glyph parses; failure would be a build defect.
        let _ = plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

/// A stacked bar series: label, one value per bar, colour.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// One value per bar.
    pub values: Vec<f64>,
    /// Fill colour.
    pub color: RGBColor,
}

/// Colours of the series, in order (blue, yellow, red, green, purple: the paper's figure
/// starts blue, yellow, red).
pub const PALETTE: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(230, 171, 2),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// A stacked bar chart: bar i spans [x0 + i·w, x0 + (i+1)·w), stacking every series' value i.
#[derive(Debug, Clone)]
pub struct StackedBars {
    /// Title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Left edge of the first bar.
    pub x0: f64,
    /// Bar width.
    pub width: f64,
    /// The series, stacked in order from the bottom.
    pub series: Vec<Series>,
    /// Put the legend in the upper left corner instead of the upper right.
    pub legend_left: bool,
}

/// Errors from drawing.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct PlotError {
    /// The target file.
    pub path: PathBuf,
    /// What failed.
    pub message: String,
}

impl StackedBars {
    /// Renders the chart as a `w` × `h` PNG at `path` (temp file + rename).
    pub fn render(&self, path: &Path, (w, h): (u32, u32)) -> Result<(), PlotError> {
        let bars = self
            .series
            .iter()
            .map(|s| s.values.len())
            .max()
            .unwrap_or(0);
        let top = (0..bars)
            .map(|i| {
                self.series
                    .iter()
                    .map(|s| s.values.get(i).copied().unwrap_or(0.0))
                    .sum::<f64>()
            })
            .fold(0.0f64, f64::max);
        let top = if top > 0.0 { top * 1.08 } else { 1.0 };
        let x1 = self.x0 + self.width * bars.max(1) as f64;
        render_png(path, (w, h), |root| {
            let mut chart = ChartBuilder::on(root)
                .caption(&self.title, (FONT, 22))
                .margin(12)
                .x_label_area_size(42)
                .y_label_area_size(64)
                .build_cartesian_2d(self.x0..x1, 0.0..top)?;
            chart
                .configure_mesh()
                .x_desc(self.x_label.as_str())
                .y_desc(self.y_label.as_str())
                .label_style((FONT, 14))
                .axis_desc_style((FONT, 16))
                .disable_x_mesh()
                .y_label_formatter(&|v| format!("{v:.0}"))
                .draw()?;
            let mut base = vec![0.0; bars];
            for s in &self.series {
                let mut rects = Vec::with_capacity(bars);
                for (i, b) in base.iter_mut().enumerate() {
                    let v = s.values.get(i).copied().unwrap_or(0.0);
                    if v > 0.0 {
                        let x = self.x0 + self.width * i as f64;
                        rects.push(Rectangle::new(
                            [(x, *b), (x + self.width * 0.9, *b + v)],
                            s.color.filled(),
                        ));
                    }
                    *b += v;
                }
                let color = s.color;
                chart
                    .draw_series(rects)?
                    .label(s.label.as_str())
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled())
                    });
            }
            chart
                .configure_series_labels()
                .position(if self.legend_left {
                    SeriesLabelPosition::UpperLeft
                } else {
                    SeriesLabelPosition::UpperRight
                })
                .label_font((FONT, 15))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
            Ok(())
        })
    }
}

/// Renders a `w` × `h` PNG at `path` with `draw`.
fn render_png(
    path: &Path,
    (w, h): (u32, u32),
    draw: impl FnOnce(
        &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    ) -> Result<(), Box<dyn std::error::Error>>,
) -> Result<(), PlotError> {
    init_font();
    let err = |m: String| PlotError {
        path: path.to_path_buf(),
        message: m,
    };
    // Drawn into an RGB buffer and encoded in memory, then written by the output rule
    // (crate::output): one temporary at most, and a device or a symlink given as the PNG path
    // is written, not replaced.
    let png = (|| -> Result<Vec<u8>, Box<dyn std::error::Error>> {
        let mut rgb = vec![0u8; w as usize * h as usize * 3];
        {
            let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
            root.fill(&WHITE)?;
            draw(&root)?;
            root.present()?;
        }
        let mut png = Vec::new();
        let mut encoder = png::Encoder::new(&mut png, w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.write_header()?.write_image_data(&rgb)?;
        Ok(png)
    })()
    .map_err(|e| err(e.to_string()))?;
    crate::output::write_atomically(path, |w| std::io::Write::write_all(w, &png))
        .map_err(|e| err(e.error.to_string()))
}

/// Learning curves: validation success ratio against environment steps, one line per run
/// (label, (step, success) points).
pub type Curve = (String, Vec<(u64, f64)>);

/// Draws [`Curve`]s into a PNG.
pub fn learning_curves(path: &Path, runs: &[Curve]) -> Result<(), PlotError> {
    let steps = runs.iter().flat_map(|(_, pts)| pts.iter().map(|p| p.0));
    let figure = StepsFigure {
        size: (900, 560),
        title: "Validation success during training",
        legend_font: 15,
    };
    figure.render(path, steps, |chart| {
        for (i, (label, rows)) in runs.iter().enumerate() {
            let color = series_color(i);
            chart
                .draw_series(LineSeries::new(
                    rows.iter().map(|&(s, v)| (s as f64, v)),
                    color.stroke_width(2),
                ))?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
                });
            chart.draw_series(
                rows.iter()
                    .map(|&(s, v)| Circle::new((s as f64, v), 3, color.filled())),
            )?;
        }
        Ok(())
    })
}

/// A chart of a success ratio (0 to 1) against environment steps (0 to the last step), what
/// [`learning_curves`] and [`learning_bands`] share: its size, title, axes and legend.
struct StepsFigure<'a> {
    /// Width, height in pixels.
    size: (u32, u32),
    /// The caption.
    title: &'a str,
    /// The legend's font size.
    legend_font: u32,
}

/// A step count as an axis label: whole below 10⁴ (`2500`), else in thousands or millions with
/// at most two decimals (`25k`, `2.5M`, `20M`), so that 2·10⁷ fits under its tick.
fn step_label(x: &f64) -> String {
    let (v, unit) = match x.abs() {
        a if a >= 1e6 => (x / 1e6, "M"),
        a if a >= 1e4 => (x / 1e3, "k"),
        _ => return format!("{x:.0}"),
    };
    let text = format!("{v:.2}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    format!("{text}{unit}")
}

/// The chart a [`StepsFigure`] draws its series on.
type StepsChart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

impl StepsFigure<'_> {
    /// Renders the PNG at `path`: the x axis up to the largest of `steps` (at least 1), the
    /// series by `draw`, then the legend (lower right).
    fn render(
        &self,
        path: &Path,
        steps: impl Iterator<Item = u64>,
        draw: impl FnOnce(&mut StepsChart<'_, '_>) -> Result<(), Box<dyn std::error::Error>>,
    ) -> Result<(), PlotError> {
        let x_max = steps.max().unwrap_or(1).max(1) as f64;
        render_png(path, self.size, |root| {
            let mut chart = ChartBuilder::on(root)
                .caption(self.title, (FONT, 22))
                .margin(12)
                .x_label_area_size(42)
                .y_label_area_size(56)
                .build_cartesian_2d(0.0..x_max, 0.0..1.0)?;
            let mut mesh = chart.configure_mesh();
            mesh.x_desc("environment steps")
                .y_desc("success ratio (validation set)")
                .label_style((FONT, 14))
                .axis_desc_style((FONT, 16));
            mesh.x_label_formatter(&step_label);
            mesh.draw()?;
            draw(&mut chart)?;
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::LowerRight)
                .label_font((FONT, self.legend_font))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()?;
            Ok(())
        })
    }
}

/// One scenario's trajectories for [`trajectories`]: title, collision radius, samples.
pub struct TrajectoryPlot<'a> {
    /// Panel title (scenario, outcome).
    pub title: String,
    /// The collision distance, m (`Preset::collision_distance`: R_coll under `authors`,
    /// 2·R_coll under `paper-text`). Agent and obstacles get disks of half that radius, so two
    /// disks overlap exactly when the centres are closer than the collision distance.
    pub collision_distance: f32,
    /// The samples, one per control step.
    pub trace: &'a [crate::eval::TraceRow],
}

/// The paper's scenario figure: agent (blue) and obstacles (grey) paths, with their disks at
/// four moments (start, ⅓, ⅔, end), darker with time; disks that overlap are a collision.
pub fn trajectories(path: &Path, plot: &TrajectoryPlot<'_>) -> Result<(), PlotError> {
    let t = plot.trace;
    let r = 0.5 * f64::from(plot.collision_distance);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for row in t {
        for (x, y) in std::iter::once((row.agent.pose.x, row.agent.pose.y))
            .chain(row.obstacles.iter().map(|o| (o.x, o.y)))
        {
            x0 = x0.min(f64::from(x) - r);
            x1 = x1.max(f64::from(x) + r);
            y0 = y0.min(f64::from(y) - r);
            y1 = y1.max(f64::from(y) + r);
        }
    }
    if t.is_empty() {
        (x0, x1, y0, y1) = (-1.0, 1.0, -1.0, 1.0);
    }
    // Equal axis scales: pad the shorter side.
    let (w, h) = (x1 - x0, y1 - y0);
    if w > h {
        y0 -= (w - h) / 2.0;
        y1 += (w - h) / 2.0;
    } else {
        x0 -= (h - w) / 2.0;
        x1 += (h - w) / 2.0;
    }
    render_png(path, (760, 760), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(&plot.title, (FONT, 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("x, m")
            .y_desc("y, m")
            .label_style((FONT, 13))
            .draw()?;
        let blue = PALETTE[0];
        let grey = RGBColor(110, 110, 110);
        let n_obst = t.first().map_or(0, |row| row.obstacles.len());
        for k in 0..n_obst {
            chart.draw_series(LineSeries::new(
                t.iter()
                    .filter_map(|row| row.obstacles.get(k))
                    .map(|o| (f64::from(o.x), f64::from(o.y))),
                grey.stroke_width(1),
            ))?;
        }
        chart.draw_series(LineSeries::new(
            t.iter()
                .map(|row| (f64::from(row.agent.pose.x), f64::from(row.agent.pose.y))),
            blue.stroke_width(2),
        ))?;
        let moments: Vec<usize> = if t.is_empty() {
            vec![]
        } else {
            (0..4).map(|q| q * (t.len() - 1) / 3).collect()
        };
        for (q, &i) in moments.iter().enumerate() {
            let alpha = 0.25 + 0.25 * q as f64;
            let row = &t[i];
            let disk = |x: f32, y: f32| {
                let pts: Vec<(f64, f64)> = (0..=48)
                    .map(|s| {
                        let a = s as f64 / 48.0 * std::f64::consts::TAU;
                        (f64::from(x) + r * a.cos(), f64::from(y) + r * a.sin())
                    })
                    .collect();
                pts
            };
            chart.draw_series(std::iter::once(Polygon::new(
                disk(row.agent.pose.x, row.agent.pose.y),
                blue.mix(alpha * 0.6),
            )))?;
            for o in &row.obstacles {
                chart.draw_series(std::iter::once(Polygon::new(
                    disk(o.x, o.y),
                    grey.mix(alpha * 0.6),
                )))?;
            }
            chart.draw_series(std::iter::once(Text::new(
                format!("{:.1} s", row.t),
                (f64::from(row.agent.pose.x), f64::from(row.agent.pose.y) + r),
                (FONT, 12),
            )))?;
        }
        Ok(())
    })
}

/// A line chart of success ratios: one (label, (x, success ratio) points) line per series, y in
/// [0, 1] (the paper's sensor-noise figure when x is the noise σ).
pub fn success_lines(
    path: &Path,
    title: &str,
    x_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<(), PlotError> {
    let xs = series.iter().flat_map(|(_, p)| p.iter().map(|q| q.0));
    let (x0, x1) = xs.fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
    let (x0, x1) = if x0 < x1 {
        (x0, x1)
    } else {
        (x0.min(0.0), x0.max(0.0) + 1.0)
    };
    render_png(path, (900, 560), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 22))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(56)
            .build_cartesian_2d(x0..x1, 0.0..1.0)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc("success ratio")
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .draw()?;
        for (i, (label, rows)) in series.iter().enumerate() {
            let color = series_color(i);
            chart
                .draw_series(LineSeries::new(rows.iter().copied(), color.stroke_width(2)))?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
                });
            chart.draw_series(rows.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .label_font((FONT, 15))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    })
}

/// Colour of series `i`: the [`PALETTE`], then hues spread by the golden angle.
pub fn series_color(i: usize) -> RGBColor {
    match PALETTE.get(i) {
        Some(&c) => c,
        None => {
            let hue = (i as f64 * 0.618_034).fract();
            let (r, g, b) = HSLColor(hue, 0.65, 0.42).rgb();
            RGBColor(r, g, b)
        }
    }
}

/// One configuration's learning curve over seeds: (step, mean, low, high) of the validation
/// success.
#[derive(Debug, Clone)]
pub struct Band {
    /// Legend label.
    pub label: String,
    /// (step, mean, band low, band high), by step.
    pub points: Vec<(u64, f64, f64, f64)>,
}

/// Learning curves with a shaded band each (the mean over seeds and its interval).
pub fn learning_bands(path: &Path, title: &str, bands: &[Band]) -> Result<(), PlotError> {
    let steps = bands.iter().flat_map(|b| b.points.iter().map(|p| p.0));
    let figure = StepsFigure {
        size: (1100, 700),
        title,
        legend_font: 12,
    };
    figure.render(path, steps, |chart| {
        for (i, b) in bands.iter().enumerate() {
            let color = series_color(i);
            let mut outline: Vec<(f64, f64)> = b.points.iter().map(|p| (p.0 as f64, p.3)).collect();
            outline.extend(b.points.iter().rev().map(|p| (p.0 as f64, p.2)));
            chart.draw_series(std::iter::once(Polygon::new(outline, color.mix(0.18))))?;
            chart
                .draw_series(LineSeries::new(
                    b.points.iter().map(|p| (p.0 as f64, p.1)),
                    color.stroke_width(2),
                ))?
                .label(b.label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
                });
        }
        Ok(())
    })
}

/// Boxplots, one box per group (label, colour, values) on a y axis fitted to the values: the
/// box spans the quartiles, the bar is the median, whiskers reach the extreme values, and every
/// value is a dot.
#[derive(Debug, Clone)]
pub struct Boxes {
    /// Title.
    pub title: String,
    /// y-axis label (values in [0, 1]).
    pub y_label: String,
    /// The groups: label, colour, values.
    pub groups: Vec<(String, RGBColor, Vec<f64>)>,
}

/// The label of a category axis at `x`: category i sits at x = i, between them nothing.
fn category(x: &f64, label: impl Fn(usize) -> Option<String>) -> String {
    let i = x.round();
    if (x - i).abs() < 1e-6 && i >= 0.0 {
        label(i as usize).unwrap_or_default()
    } else {
        String::new()
    }
}

/// The `q`-quantile of sorted `v` (linear interpolation, as numpy's default).
fn quantile(v: &[f64], q: f64) -> f64 {
    let pos = q * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (pos - lo as f64)
}

/// Draws [`Boxes`] into a PNG.
pub fn boxplots(path: &Path, b: &Boxes) -> Result<(), PlotError> {
    let n = b.groups.len().max(1);
    let (y0, y1) = panels::fitted(b.groups.iter().flat_map(|g| g.2.iter().copied()));
    render_png(path, ((120 + 110 * n as u32).max(600), 560), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(&b.title, (FONT, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(-0.5..n as f64 - 0.5, y0..y1)?;
        chart
            .configure_mesh()
            .y_desc(b.y_label.as_str())
            .x_labels(n)
            .x_label_formatter(&|x| category(x, |i| b.groups.get(i).map(|g| g.0.clone())))
            .x_label_style((FONT, 12))
            .label_style((FONT, 13))
            .axis_desc_style((FONT, 16))
            .disable_x_mesh()
            .draw()?;
        for (i, (_, color, values)) in b.groups.iter().enumerate() {
            let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
            if v.is_empty() {
                continue;
            }
            v.sort_by(f64::total_cmp);
            let x = i as f64;
            let color = *color;
            let (q1, med, q3) = (quantile(&v, 0.25), quantile(&v, 0.5), quantile(&v, 0.75));
            let (lo, hi) = (v[0], v[v.len() - 1]);
            chart.draw_series([
                PathElement::new(vec![(x, lo), (x, q1)], BLACK.stroke_width(1)),
                PathElement::new(vec![(x, q3), (x, hi)], BLACK.stroke_width(1)),
                PathElement::new(vec![(x - 0.15, lo), (x + 0.15, lo)], BLACK.stroke_width(1)),
                PathElement::new(vec![(x - 0.15, hi), (x + 0.15, hi)], BLACK.stroke_width(1)),
            ])?;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x - 0.3, q1), (x + 0.3, q3)],
                color.mix(0.45).filled(),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(x - 0.3, med), (x + 0.3, med)],
                BLACK.stroke_width(2),
            )))?;
            chart.draw_series(v.iter().map(|&y| Circle::new((x, y), 3, color.filled())))?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod quantile_tests {
    #[test]
    fn quantiles_interpolate_like_numpy() {
        // numpy.quantile([1, 2, 3, 4], [0.25, 0.5, 0.75]) = [1.75, 2.5, 3.25].
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(super::quantile(&v, 0.25), 1.75);
        assert_eq!(super::quantile(&v, 0.5), 2.5);
        assert_eq!(super::quantile(&v, 0.75), 3.25);
        assert_eq!(super::quantile(&[0.3], 0.5), 0.3);
    }
}

#[cfg(test)]
mod tests {
    use super::step_label;

    #[test]
    fn step_labels_are_short() {
        for (x, label) in [
            (0.0, "0"),
            (2500.0, "2500"),
            (25_000.0, "25k"),
            (125_000.0, "125k"),
            (2.5e6, "2.5M"),
            (1.25e6, "1.25M"),
            (2e7, "20M"),
        ] {
            assert_eq!(step_label(&x), label);
        }
    }
}
