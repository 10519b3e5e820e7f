//! Plotting primitives (stacked panels, log-log scatter, a trace above a
//! histogram) as SVG or PNG; each figure of `bfp` is a module of its own.
//!
//! - [`curve`]: force against deflection with the linear springs overlaid
//!   (the paper's Fig. 3C and Fig. 6), contact radius beneath;
//! - [`bench`]: the tiers' error against cost;
//! - `analysis` (feature `ros`): a re-analysed recording's force;
//! - `events` (feature `ros`): the force trace with the contact events
//!   marked, above the rupture-force histogram;
//! - [`fit`]: the cantilever fit's curves and profile;
//! - [`kinetics`]: rupture-force spectra, most-probable force against
//!   ln(rate), lifetimes against clamp force, adhesion frequency.

#[cfg(feature = "ros")]
pub mod analysis;
pub mod bench;
pub mod curve;
#[cfg(feature = "ros")]
pub mod events;
pub mod fit;
pub mod kinetics;

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, bail, Context, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One line of a panel: its label, colour, dashed or not, and (x, y) points.
pub struct Series {
    pub label: String,
    pub color: RGBColor,
    pub dashed: bool,
    pub points: Vec<(f64, f64)>,
}

/// A panel: axes labels and its series.
pub struct Panel {
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// plotters draws text with a font it is given: DejaVu Sans from the system
/// (Debian: fonts-dejavu-core), or the file named by BFP_FONT.
fn register_font() -> Result<()> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let candidates: Vec<String> = std::env::var("BFP_FONT")
            .into_iter()
            .chain(FONT_PATHS.iter().map(|s| s.to_string()))
            .collect();
        for path in &candidates {
            if let Ok(bytes) = std::fs::read(path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                    .map_err(|_| format!("{path} is not a usable TrueType font"));
            }
        }
        Err(format!(
            "no font for plot labels: install DejaVu Sans (Debian: apt-get install fonts-dejavu-core) or set BFP_FONT; looked in {}",
            candidates.join(", ")
        ))
    })
    .clone()
    .map_err(|e| anyhow!(e))
}

/// Draws the panels stacked vertically into `path` (.svg or .png).
pub fn draw(path: &Path, title: &str, panels: &[Panel]) -> Result<()> {
    register_font()?;
    let size = (900, 360 * panels.len() as u32 + 40);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("svg") => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            render(&root, title, panels)?;
            root.present()
                .with_context(|| format!("writing {}", path.display()))?;
        }
        Some("png") => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            render(&root, title, panels)?;
            root.present()
                .with_context(|| format!("writing {}", path.display()))?;
        }
        _ => bail!("plot file {} must end in .svg or .png", path.display()),
    }
    Ok(())
}

fn render<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    panels: &[Panel],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(err)?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for s in &panel.series {
            for &(x, y) in &s.points {
                if x.is_finite() && y.is_finite() {
                    x0 = x0.min(x);
                    x1 = x1.max(x);
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
            }
        }
        if !(x0 < x1) {
            x1 = x0 + 1.0;
        }
        if !(y0 < y1) {
            y1 = y0 + 1.0;
        }
        let pad = 0.05 * (y1 - y0);
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(panel.x_label.as_str())
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(err)?;
        for s in &panel.series {
            let color = s.color;
            let style = ShapeStyle::from(&color).stroke_width(if s.dashed { 1 } else { 2 });
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            // A series without a label stays out of the legend (several
            // curves of one kind share the first one's entry).
            let drawn = if s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts, 8, 5, style))
                    .map_err(err)?
            } else {
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(err)?
            };
            if !s.label.is_empty() {
                drawn
                    .label(s.label.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            }
        }
        if panel.series.iter().any(|s| !s.label.is_empty()) {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::UpperLeft)
                .draw()
                .map_err(err)?;
        }
    }
    Ok(())
}

/// One group of labelled points of a log-log scatter plot.
pub struct Scatter {
    pub label: String,
    pub color: RGBColor,
    /// (x, y, point label)
    pub points: Vec<(f64, f64, String)>,
}

/// A log-log scatter plot (cost against error, say) into `path`.
pub fn draw_loglog(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    groups: &[Scatter],
) -> Result<()> {
    register_font()?;
    let pts = || {
        groups
            .iter()
            .flat_map(|g| g.points.iter())
            .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
    };
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
    for p in pts() {
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y0 = y0.min(p.1);
        y1 = y1.max(p.1);
    }
    if x1 <= 0.0 || y1 <= 0.0 {
        bail!("nothing to plot: no positive finite points");
    }
    let (x0, x1, y0, y1) = (x0 / 3.0, x1 * 3.0, y0 / 10.0, y1 * 10.0);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let size = (1000, 700);
    macro_rules! render {
        ($root:expr) => {{
            let root = $root.into_drawing_area();
            let err = |e| anyhow!("drawing the plot: {e:?}");
            root.fill(&WHITE).map_err(err)?;
            let mut chart = ChartBuilder::on(&root)
                .caption(title, ("sans-serif", 22))
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(80)
                .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(y_label)
                .x_label_formatter(&|v| format!("{v:.0e}"))
                .y_label_formatter(&|v| format!("{v:.0e}"))
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(err)?;
            for g in groups {
                let color = g.color;
                let points: Vec<(f64, f64, String)> = g
                    .points
                    .iter()
                    .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
                    .cloned()
                    .collect();
                chart
                    .draw_series(points.iter().map(|(x, y, label)| {
                        EmptyElement::at((*x, *y))
                            + Circle::new((0, 0), 5, ShapeStyle::from(&color).filled())
                            + Text::new(label.clone(), (8, -6), ("sans-serif", 12))
                    }))
                    .map_err(err)?
                    .label(g.label.as_str())
                    .legend(move |(x, y)| {
                        Circle::new((x + 8, y), 5, ShapeStyle::from(&color).filled())
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(err)?;
            root.present()
                .with_context(|| format!("writing {}", path.display()))?;
        }};
    }
    match ext.as_deref() {
        Some("svg") => render!(SVGBackend::new(path, size)),
        Some("png") => render!(BitMapBackend::new(path, size)),
        _ => bail!("plot file {} must end in .svg or .png", path.display()),
    }
    Ok(())
}

/// A horizontal stroke from x0 to x1 at y (a contact, a clamp plateau).
pub struct Span {
    pub x0: f64,
    pub x1: f64,
    pub y: f64,
}

/// Labelled marks on a trace: spans and points of one colour.
pub struct Marks {
    pub label: String,
    pub color: RGBColor,
    pub spans: Vec<Span>,
    pub points: Vec<(f64, f64)>,
    /// Filled circles, or crosses.
    pub filled: bool,
}

/// A trace (time, value) with marks on it, above a histogram of `values`
/// (`bins` equal bins over their range), into `path` (.svg or .png).
#[allow(clippy::too_many_arguments)]
pub fn draw_trace_and_histogram(
    path: &Path,
    title: &str,
    trace: &Series,
    marks: &[Marks],
    (x_label, y_label): (&str, &str),
    values: &[f64],
    bins: usize,
    (hist_x_label, hist_y_label): (&str, &str),
) -> Result<()> {
    register_font()?;
    let size = (1100, 820);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    macro_rules! render {
        ($root:expr) => {{
            let root = $root.into_drawing_area();
            let err = |e| anyhow!("drawing the plot: {e:?}");
            root.fill(&WHITE).map_err(err)?;
            let root = root.titled(title, ("sans-serif", 22)).map_err(err)?;
            let (top, bottom) = root.split_vertically(520);
            // The trace.
            let (mut x0, mut x1, mut y0, mut y1) = (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            );
            for &(x, y) in &trace.points {
                if x.is_finite() && y.is_finite() {
                    x0 = x0.min(x);
                    x1 = x1.max(x);
                    y0 = y0.min(y);
                    y1 = y1.max(y);
                }
            }
            if !(x0 < x1) {
                x1 = x0 + 1.0;
            }
            if !(y0 < y1) {
                y1 = y0 + 1.0;
            }
            // Room above the trace for the legend.
            let pad = 0.08 * (y1 - y0);
            let mut chart = ChartBuilder::on(&top)
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + 0.45 * (y1 - y0)))
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(y_label)
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(err)?;
            let color = trace.color;
            chart
                .draw_series(LineSeries::new(
                    trace
                        .points
                        .iter()
                        .copied()
                        .filter(|(x, y)| x.is_finite() && y.is_finite()),
                    ShapeStyle::from(&color).stroke_width(1),
                ))
                .map_err(err)?
                .label(trace.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
            for m in marks {
                let color = m.color;
                let style = ShapeStyle::from(&color).stroke_width(4);
                let spans: Vec<Vec<(f64, f64)>> = m
                    .spans
                    .iter()
                    .filter(|s| s.x0.is_finite() && s.x1.is_finite() && s.y.is_finite())
                    .map(|s| vec![(s.x0, s.y), (s.x1, s.y)])
                    .collect();
                let filled = m.filled;
                let points: Vec<(f64, f64)> = m
                    .points
                    .iter()
                    .copied()
                    .filter(|(x, y)| x.is_finite() && y.is_finite())
                    .collect();
                let anno = if !spans.is_empty() {
                    chart
                        .draw_series(spans.into_iter().map(move |p| PathElement::new(p, style)))
                        .map_err(err)?
                } else {
                    chart
                        .draw_series(points.iter().map(move |&(x, y)| {
                            if filled {
                                Circle::new((x, y), 5, ShapeStyle::from(&color).filled()).into_dyn()
                            } else {
                                Cross::new((x, y), 5, ShapeStyle::from(&color).stroke_width(2))
                                    .into_dyn()
                            }
                        }))
                        .map_err(err)?
                };
                anno.label(m.label.as_str()).legend(move |(x, y)| {
                    PathElement::new(
                        vec![(x, y), (x + 20, y)],
                        ShapeStyle::from(&color).stroke_width(4),
                    )
                });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(err)?;
            // The histogram.
            let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
            let (h0, h1) = finite
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            let (h0, h1) = if finite.is_empty() {
                (0.0, 1.0)
            } else if h0 < h1 {
                let w = h1 - h0;
                (h0 - 0.05 * w, h1 + 0.05 * w)
            } else {
                (h0 - 1.0, h1 + 1.0)
            };
            let bins = bins.max(1);
            let width = (h1 - h0) / bins as f64;
            let mut counts = vec![0u32; bins];
            for v in &finite {
                let i = (((v - h0) / width) as usize).min(bins - 1);
                counts[i] += 1;
            }
            let top_count = counts.iter().copied().max().unwrap_or(0).max(1);
            let mut hist = ChartBuilder::on(&bottom)
                .margin(12)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(h0..h1, 0.0..(top_count as f64 * 1.15))
                .map_err(err)?;
            hist.configure_mesh()
                .x_desc(hist_x_label)
                .y_desc(hist_y_label)
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(err)?;
            let bar = RGBColor(200, 30, 30);
            hist.draw_series(counts.iter().enumerate().map(|(i, &c)| {
                let a = h0 + i as f64 * width;
                Rectangle::new(
                    [(a + 0.05 * width, 0.0), (a + 0.95 * width, c as f64)],
                    ShapeStyle::from(&bar).filled(),
                )
            }))
            .map_err(err)?;
            root.present()
                .with_context(|| format!("writing {}", path.display()))?;
        }};
    }
    match ext.as_deref() {
        Some("svg") => render!(SVGBackend::new(path, size)),
        Some("png") => render!(BitMapBackend::new(path, size)),
        _ => bail!("plot file {} must end in .svg or .png", path.display()),
    }
    Ok(())
}
