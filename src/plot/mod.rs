//! The figures' shared style and its one renderer (SVG or PNG); each figure
//! of `bfp` is a module of its own that only says what to draw.
//!
//! - [`curve`]: force against deflection with the linear springs overlaid
//!   (the paper's Fig. 3C and Fig. 6), contact radius beneath;
//! - [`bench`]: the tiers' error against cost, a panel per scene;
//! - `analysis` (feature `ros`): a re-analysed recording's force;
//! - `events` (feature `ros`): the force trace with the contact events
//!   marked, above the rupture-force histogram when there are ruptures;
//! - [`fit`]: the cantilever fit's data, model and residuals;
//! - [`kinetics`]: rupture-force histograms per loading-rate bin, the
//!   most-probable force against the rate, lifetimes and survival per clamp
//!   force bin, adhesion frequency.
//!
//! The style, the same in every figure (issue 27): data are points,
//! residuals too; models are lines; intervals are error bars or bands;
//! every axis names its unit; an axis asked to be logarithmic is, when its
//! values are positive and span more than a decade; each panel's legend
//! stands to the right of its axes, outside the data, one entry per label
//! (a label given twice is one entry); a panel with nothing finite to draw
//! is left out, and a figure with none is an error; no text of a figure
//! says NaN or inf (the figures' titles say what is missing instead).
//! `tests/figures.rs` checks these on every `--plot`'s SVG.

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
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Colours for one kind of thing each (suctions, rate bins, models).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(30, 90, 200),
    RGBColor(200, 50, 30),
    RGBColor(20, 140, 60),
    RGBColor(150, 50, 170),
    RGBColor(210, 130, 0),
    RGBColor(0, 150, 160),
    RGBColor(120, 80, 40),
    RGBColor(90, 90, 90),
];
pub const GREY: RGBColor = RGBColor(140, 140, 140);

/// Font sizes as given to plotters (the SVG backend writes size / 1.24).
const TITLE_FONT: f64 = 25.0;
const PANEL_TITLE_FONT: f64 = 19.0;
const LABEL_FONT: f64 = 18.0;
const TICK_FONT: f64 = 17.0;
const LEGEND_FONT: f64 = 17.0;
/// The width of a character as a fraction of the font size (DejaVu Sans
/// runs about 0.55 em; a little more keeps the estimate safe).
const CHAR_WIDTH: f64 = 0.62;

/// An axis: its label (with the unit) and whether it is logarithmic where
/// the values allow.
#[derive(Clone, Debug)]
pub struct Axis {
    pub label: String,
    pub log: bool,
}

impl Axis {
    pub fn linear(label: impl Into<String>) -> Axis {
        Axis {
            label: label.into(),
            log: false,
        }
    }
    pub fn log(label: impl Into<String>) -> Axis {
        Axis {
            label: label.into(),
            log: true,
        }
    }
}

/// What a layer draws, in data coordinates.
#[derive(Clone, Debug)]
pub enum Mark {
    /// A model, a trace: a line through the points (broken at non-finite ones).
    Line {
        points: Vec<(f64, f64)>,
        dashed: bool,
        width: u32,
    },
    /// A line dashed `on` px, `off` px (one model of several drawn in one
    /// colour: each its own pattern).
    Pattern {
        points: Vec<(f64, f64)>,
        on: u32,
        off: u32,
    },
    /// Data: filled circles of `radius` px at `opacity`.
    Points {
        points: Vec<(f64, f64)>,
        radius: u32,
        opacity: f64,
    },
    /// Data that are an absence (a cycle without a bond): crosses.
    Crosses(Vec<(f64, f64)>),
    /// Points with labels placed where they cover no other label (a label
    /// with no free place is left out).
    Labelled(Vec<(f64, f64, String)>),
    /// (x, y, low, high): a point with its interval as a vertical bar.
    ErrorBars(Vec<[f64; 4]>),
    /// (x, low, high): an interval as a shaded band.
    Band(Vec<[f64; 3]>),
    /// (x0, x1, height): histogram bars from 0.
    Bars(Vec<[f64; 3]>),
    /// (x0, x1, y): horizontal strokes (a contact, a clamp plateau).
    Spans(Vec<[f64; 3]>),
}

/// One layer of a panel: a legend label ("" for none: several layers of
/// one kind share the first one's entry), its colour and its mark.
#[derive(Clone, Debug)]
pub struct Layer {
    pub label: String,
    pub color: RGBColor,
    pub mark: Mark,
}

impl Layer {
    pub fn new(label: impl Into<String>, color: RGBColor, mark: Mark) -> Layer {
        Layer {
            label: label.into(),
            color,
            mark,
        }
    }
    pub fn line(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Layer {
        Layer::new(
            label,
            color,
            Mark::Line {
                points,
                dashed: false,
                width: 2,
            },
        )
    }
    pub fn dashed(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Layer {
        Layer::new(
            label,
            color,
            Mark::Line {
                points,
                dashed: true,
                width: 2,
            },
        )
    }
    pub fn points(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Layer {
        Layer::new(
            label,
            color,
            Mark::Points {
                points,
                radius: 3,
                opacity: 0.8,
            },
        )
    }
}

/// A panel: an optional title above it, its axes and layers.
#[derive(Clone, Debug)]
pub struct Panel {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub layers: Vec<Layer>,
}

/// A figure: its title (lines split at '\n') and panels on a grid of
/// `columns` columns, in reading order.
pub struct Figure {
    pub title: String,
    pub columns: usize,
    pub panels: Vec<Panel>,
}

/// Every finite coordinate a mark needs to be seen whole.
fn extent(mark: &Mark) -> (Vec<f64>, Vec<f64>) {
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    match mark {
        Mark::Line { points, .. }
        | Mark::Pattern { points, .. }
        | Mark::Points { points, .. }
        | Mark::Crosses(points) => {
            for &(x, y) in points {
                xs.push(x);
                ys.push(y);
            }
        }
        Mark::Labelled(points) => {
            for (x, y, _) in points {
                xs.push(*x);
                ys.push(*y);
            }
        }
        Mark::ErrorBars(bars) => {
            for &[x, y, lo, hi] in bars {
                xs.push(x);
                ys.extend([y, lo, hi]);
            }
        }
        Mark::Band(band) => {
            for &[x, lo, hi] in band {
                xs.push(x);
                ys.extend([lo, hi]);
            }
        }
        Mark::Bars(bars) => {
            for &[x0, x1, h] in bars {
                xs.extend([x0, x1]);
                ys.extend([0.0, h]);
            }
        }
        Mark::Spans(spans) => {
            for &[x0, x1, y] in spans {
                xs.extend([x0, x1]);
                ys.push(y);
            }
        }
    }
    (xs, ys)
}

/// How one axis maps values: linear, or log10 (values at or below 0 are
/// off the axis).
#[derive(Clone, Copy, Debug)]
struct Scale {
    log: bool,
    lo: f64,
    hi: f64,
}

impl Scale {
    fn map(&self, v: f64) -> f64 {
        if !v.is_finite() {
            f64::NAN
        } else if self.log {
            if v > 0.0 {
                v.log10()
            } else {
                f64::NAN
            }
        } else {
            v
        }
    }
    /// A value mapped and held inside the axis (an interval's end at 0 on
    /// a log axis, say).
    fn clamp(&self, v: f64) -> f64 {
        let m = if self.log && v.is_finite() && v <= 0.0 {
            self.lo
        } else {
            self.map(v)
        };
        m.clamp(self.lo, self.hi)
    }
}

/// The axis's scale over `values`: log if asked and every value is
/// positive and they span more than a decade; 5 % of room each side.
fn scale(axis: &Axis, values: &[f64], from_zero: bool) -> Option<Scale> {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return None;
    }
    let positive: Vec<f64> = finite.iter().copied().filter(|&v| v > 0.0).collect();
    let (pmin, pmax) = positive
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    let log = axis.log && !positive.is_empty() && pmax / pmin > 10.0;
    let mapped: Vec<f64> = if log {
        positive.iter().map(|v| v.log10()).collect()
    } else {
        finite
    };
    let (mut lo, mut hi) = mapped
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    if from_zero && !log {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    if hi - lo <= 1e-12 * hi.abs().max(lo.abs()).max(1e-300) {
        let w = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        lo -= w;
        hi += w;
    }
    let pad = 0.05 * (hi - lo);
    let lo = if from_zero && !log && lo == 0.0 {
        0.0
    } else {
        lo - pad
    };
    Some(Scale {
        log,
        lo,
        hi: hi + pad,
    })
}

/// A tick label: a log axis's values as 0.01, 0.1, 1, 10 ... 1e5; a linear
/// axis's with the decimals its step needs.
fn tick_label(v: f64, scale: &Scale, step: f64) -> String {
    if scale.log {
        let x = 10f64.powf(v);
        let r = v.round();
        if (v - r).abs() < 1e-6 {
            if (-3.0..=4.0).contains(&r) {
                trim(format!("{:.*}", (-r).max(0.0) as usize, x))
            } else {
                format!("1e{}", r as i64)
            }
        } else {
            let digits = (1.0 - x.log10().floor()).max(0.0) as usize;
            trim(format!("{x:.digits$}"))
        }
    } else {
        let big = scale.lo.abs().max(scale.hi.abs());
        if big >= 1e5 || (big < 1e-3 && big > 0.0) {
            return format!("{v:.1e}");
        }
        let decimals = (-(step.log10().floor())).clamp(0.0, 6.0) as usize;
        let s = format!("{v:.decimals$}");
        if s.trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            "0".into()
        } else {
            s
        }
    }
}

fn trim(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The text's width in pixels as drawn (the SVG writes size / 1.24).
fn text_width(s: &str, font: f64) -> f64 {
    CHAR_WIDTH * font / 1.24 * s.chars().count() as f64
}

/// At most `n` nice steps (1, 2, 5 x 10^k) over the range, as plotters
/// chooses them: the step.
fn nice_step(lo: f64, hi: f64, n: usize) -> f64 {
    let raw = (hi - lo) / n.max(1) as f64;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
}

/// A log axis over two decades or more is labelled at whole decades.
fn decades(scale: &Scale, step: f64) -> f64 {
    if scale.log && scale.hi - scale.lo >= 2.0 {
        step.max(1.0).round()
    } else {
        step
    }
}

/// The legend's entries: the first layer of each label.
fn legend(panel: &Panel) -> Vec<&Layer> {
    let mut out: Vec<&Layer> = Vec::new();
    for l in &panel.layers {
        if !l.label.is_empty() && !out.iter().any(|o| o.label == l.label) {
            out.push(l);
        }
    }
    out
}

impl Panel {
    /// Whether anything finite would be drawn.
    pub fn has_data(&self) -> bool {
        self.layers.iter().any(|l| {
            let (xs, ys) = extent(&l.mark);
            xs.iter().any(|v| v.is_finite()) && ys.iter().any(|v| v.is_finite())
        })
    }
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

/// The figure's panels that have something to draw; an error if none has.
fn drawable(fig: &Figure) -> Result<Vec<&Panel>> {
    let panels: Vec<&Panel> = fig.panels.iter().filter(|p| p.has_data()).collect();
    if panels.is_empty() {
        bail!("nothing to plot: no finite data in any panel");
    }
    Ok(panels)
}

/// The title's lines, each shrunk to fit `width`.
fn title_lines(title: &str, width: f64) -> Vec<(String, f64)> {
    title
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let fit = 0.96 * width / text_width(l, 1.0);
            (l.to_string(), TITLE_FONT.min(fit))
        })
        .collect()
}

/// Draws `fig` into `path` (.svg or .png): panels on a grid, each cell
/// about 1000 x 400 px (two columns: 700 px each), readable on a laptop.
pub fn draw(path: &Path, fig: &Figure) -> Result<()> {
    register_font()?;
    let panels = drawable(fig)?;
    let columns = fig.columns.clamp(1, panels.len());
    let rows = panels.len().div_ceil(columns);
    let cell_w: u32 = if columns == 1 { 1100 } else { 720 };
    let cell_h: u32 = 400;
    let width = cell_w * columns as u32;
    let lines = title_lines(&fig.title, width as f64);
    let title_h: u32 = 14
        + lines
            .iter()
            .map(|(_, f)| (f / 1.24 * 1.35) as u32)
            .sum::<u32>();
    let size = (width, title_h + cell_h * rows as u32);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("svg") => {
            let root = SVGBackend::new(path, size).into_drawing_area();
            render(&root, &lines, title_h, &panels, columns)?;
            root.present()
                .with_context(|| format!("writing {}", path.display()))?;
        }
        Some("png") => {
            let root = BitMapBackend::new(path, size).into_drawing_area();
            render(&root, &lines, title_h, &panels, columns)?;
            root.present()
                .with_context(|| format!("writing {}", path.display()))?;
        }
        _ => bail!("plot file {} must end in .svg or .png", path.display()),
    }
    Ok(())
}

fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from(("sans-serif", size).into_font()).color(&BLACK)
}

fn render<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &[(String, f64)],
    title_h: u32,
    panels: &[&Panel],
    columns: usize,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let (w, _) = root.dim_in_pixel();
    let mut y = 8.0;
    for (line, size) in title {
        root.draw(&Text::new(
            line.clone(),
            ((w / 2) as i32, y as i32),
            font(*size).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(err)?;
        y += size / 1.24 * 1.35;
    }
    let (_, body) = root.split_vertically(title_h);
    let rows = panels.len().div_ceil(columns);
    let cells = body.split_evenly((rows, columns));
    // One legend width per column, so that the axes of a column line up.
    let mut widths = vec![0u32; columns];
    for (i, p) in panels.iter().enumerate() {
        widths[i % columns] = widths[i % columns].max(legend_width(p));
    }
    for (i, (cell, panel)) in cells.iter().zip(panels).enumerate() {
        render_panel(cell, panel, widths[i % columns])?;
    }
    Ok(())
}

/// The width of a panel's legend column (px).
fn legend_width(panel: &Panel) -> u32 {
    let entries = legend(panel);
    if entries.is_empty() {
        return 12;
    }
    let widest = entries
        .iter()
        .map(|l| text_width(&l.label, LEGEND_FONT))
        .fold(0.0, f64::max);
    (widest + 48.0) as u32
}

fn render_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    legend_w: u32,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the plot: {e:?}");
    let bars = panel.layers.iter().any(|l| matches!(l.mark, Mark::Bars(_)));
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for l in &panel.layers {
        let (x, y) = extent(&l.mark);
        xs.extend(x);
        ys.extend(y);
    }
    let (Some(sx), Some(sy)) = (scale(&panel.x, &xs, false), scale(&panel.y, &ys, bars)) else {
        return Ok(());
    };
    // The legend's column, right of the axes.
    let entries = legend(panel);
    let (w, h) = area.dim_in_pixel();
    let (chart_area, legend_area) = area.split_horizontally(w.saturating_sub(legend_w).max(200));
    // Ticks: as many as fit without touching.
    let y_step_n = ((h as f64 - 90.0) / (TICK_FONT / 1.24 * 2.2)).clamp(2.0, 10.0) as usize;
    let y_step = decades(&sy, nice_step(sy.lo, sy.hi, y_step_n));
    let y_labels: Vec<String> = [sy.lo, sy.hi, 0.5 * (sy.lo + sy.hi)]
        .iter()
        .map(|&v| tick_label((v / y_step).round() * y_step, &sy, y_step))
        .collect();
    let y_tick_w = y_labels
        .iter()
        .map(|s| text_width(s, TICK_FONT) + text_width("0", TICK_FONT))
        .fold(0.0, f64::max);
    let y_area = (y_tick_w + 14.0 + LABEL_FONT / 1.24 * 1.6) as u32;
    let plot_w = chart_area.dim_in_pixel().0 as f64 - y_area as f64 - 20.0;
    let mut x_step_n = 10usize;
    let x_step = loop {
        let step = decades(&sx, nice_step(sx.lo, sx.hi, x_step_n));
        let widest = [sx.lo, sx.hi, 0.5 * (sx.lo + sx.hi), sx.lo + step]
            .iter()
            .map(|&v| text_width(&tick_label((v / step).round() * step, &sx, step), TICK_FONT))
            .fold(0.0, f64::max);
        let count = ((sx.hi - sx.lo) / step).floor() + 1.0;
        if count * (widest + 16.0) <= plot_w || x_step_n <= 2 {
            break step;
        }
        x_step_n -= 1;
    };
    let mut builder = ChartBuilder::on(&chart_area);
    builder
        .margin_top(10)
        .margin_right(16)
        .margin_left(6)
        .margin_bottom(6)
        .x_label_area_size((TICK_FONT / 1.24 * 1.3 + LABEL_FONT / 1.24 * 1.6 + 10.0) as u32)
        .y_label_area_size(y_area);
    if !panel.title.is_empty() {
        builder.caption(panel.title.as_str(), font(PANEL_TITLE_FONT));
    }
    let mut chart = builder
        .build_cartesian_2d(sx.lo..sx.hi, sy.lo..sy.hi)
        .map_err(err)?;
    let x_fmt = |v: &f64| tick_label(*v, &sx, x_step);
    let y_fmt = |v: &f64| tick_label(*v, &sy, y_step);
    let x_n = (((sx.hi - sx.lo) / x_step).floor() as usize + 1).max(2);
    let y_n = (((sy.hi - sy.lo) / y_step).floor() as usize + 1).max(2);
    chart
        .configure_mesh()
        .x_desc(panel.x.label.as_str())
        .y_desc(panel.y.label.as_str())
        .x_labels(x_n)
        .y_labels(y_n)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .max_light_lines(1)
        .label_style(font(TICK_FONT))
        .axis_desc_style(font(LABEL_FONT))
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.04))
        .draw()
        .map_err(err)?;
    let mut placed: Vec<[f64; 4]> = Vec::new();
    for layer in &panel.layers {
        draw_mark(&mut chart, layer, &sx, &sy, &mut placed)?;
    }
    // The legend, beside the axes.
    let (lw, _) = legend_area.dim_in_pixel();
    if !entries.is_empty() && lw > 20 {
        let line_h = (LEGEND_FONT / 1.24 * 1.5) as i32;
        let top = 24;
        for (i, l) in entries.iter().enumerate() {
            let y = top + i as i32 * line_h;
            swatch(&legend_area, l, (8, y + line_h / 2 - 3))?;
            legend_area
                .draw(&Text::new(
                    l.label.clone(),
                    (38, y),
                    font(LEGEND_FONT).pos(Pos::new(HPos::Left, VPos::Top)),
                ))
                .map_err(err)?;
        }
    }
    Ok(())
}

/// The legend's sample of a layer at (x, y) (its left, its middle).
fn swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    l: &Layer,
    (x, y): (i32, i32),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the plot: {e:?}");
    let c = l.color;
    match &l.mark {
        Mark::Line { dashed, width, .. } => {
            if *dashed {
                for k in 0..3 {
                    area.draw(&PathElement::new(
                        vec![(x + 9 * k, y), (x + 9 * k + 5, y)],
                        ShapeStyle::from(&c).stroke_width(*width),
                    ))
                    .map_err(err)?;
                }
            } else {
                area.draw(&PathElement::new(
                    vec![(x, y), (x + 24, y)],
                    ShapeStyle::from(&c).stroke_width(*width),
                ))
                .map_err(err)?;
            }
        }
        Mark::Pattern { on, off, .. } => {
            let mut a = 0;
            while a < 24 {
                area.draw(&PathElement::new(
                    vec![(x + a, y), (x + (a + *on as i32).min(24), y)],
                    ShapeStyle::from(&c).stroke_width(2),
                ))
                .map_err(err)?;
                a += (*on + *off) as i32;
            }
        }
        Mark::Points { opacity, .. } => {
            area.draw(&Circle::new(
                (x + 12, y),
                4,
                ShapeStyle::from(&c.mix(opacity.max(0.6))).filled(),
            ))
            .map_err(err)?;
        }
        Mark::Labelled(_) => {
            area.draw(&Circle::new((x + 12, y), 5, ShapeStyle::from(&c).filled()))
                .map_err(err)?;
        }
        Mark::Crosses(_) => {
            area.draw(&Cross::new(
                (x + 12, y),
                5,
                ShapeStyle::from(&c).stroke_width(2),
            ))
            .map_err(err)?;
        }
        Mark::ErrorBars(_) => {
            area.draw(&PathElement::new(
                vec![(x + 12, y - 8), (x + 12, y + 8)],
                ShapeStyle::from(&c).stroke_width(2),
            ))
            .map_err(err)?;
            area.draw(&Circle::new((x + 12, y), 4, ShapeStyle::from(&c).filled()))
                .map_err(err)?;
        }
        Mark::Band(_) => {
            area.draw(&Rectangle::new(
                [(x, y - 6), (x + 24, y + 6)],
                ShapeStyle::from(&c.mix(0.25)).filled(),
            ))
            .map_err(err)?;
        }
        Mark::Bars(_) => {
            area.draw(&Rectangle::new(
                [(x + 4, y - 7), (x + 20, y + 7)],
                ShapeStyle::from(&c.mix(0.5)).filled(),
            ))
            .map_err(err)?;
        }
        Mark::Spans(_) => {
            area.draw(&PathElement::new(
                vec![(x, y), (x + 24, y)],
                ShapeStyle::from(&c).stroke_width(5),
            ))
            .map_err(err)?;
        }
    }
    Ok(())
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The finite runs of a line, mapped.
fn runs(points: &[(f64, f64)], sx: &Scale, sy: &Scale) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for &(x, y) in points {
        let p = (sx.map(x), sy.map(y));
        if p.0.is_finite() && p.1.is_finite() {
            out.last_mut().expect("one run at least").push(p);
        } else if !out.last().expect("one run at least").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

fn draw_mark<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    layer: &Layer,
    sx: &Scale,
    sy: &Scale,
    placed: &mut Vec<[f64; 4]>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing the plot: {e:?}");
    let c = layer.color;
    let map = |(x, y): (f64, f64)| {
        let p = (sx.map(x), sy.map(y));
        (p.0.is_finite() && p.1.is_finite()).then_some(p)
    };
    match &layer.mark {
        Mark::Line {
            points,
            dashed,
            width,
        } => {
            let style = ShapeStyle::from(&c).stroke_width(*width);
            for run in runs(points, sx, sy) {
                if *dashed {
                    chart
                        .draw_series(DashedLineSeries::new(run, 9, 6, style))
                        .map_err(err)?;
                } else {
                    chart
                        .draw_series(LineSeries::new(run, style))
                        .map_err(err)?;
                }
            }
        }
        Mark::Pattern { points, on, off } => {
            let style = ShapeStyle::from(&c).stroke_width(2);
            for run in runs(points, sx, sy) {
                chart
                    .draw_series(DashedLineSeries::new(run, *on, *off, style))
                    .map_err(err)?;
            }
        }
        Mark::Points {
            points,
            radius,
            opacity,
        } => {
            let style = ShapeStyle::from(&c.mix(*opacity)).filled();
            chart
                .draw_series(
                    points
                        .iter()
                        .filter_map(|&p| map(p))
                        .map(|p| Circle::new(p, *radius, style)),
                )
                .map_err(err)?;
        }
        Mark::Crosses(points) => {
            let style = ShapeStyle::from(&c).stroke_width(2);
            chart
                .draw_series(
                    points
                        .iter()
                        .filter_map(|&p| map(p))
                        .map(|p| Cross::new(p, 5, style)),
                )
                .map_err(err)?;
        }
        Mark::Labelled(points) => {
            let style = ShapeStyle::from(&c).filled();
            let pts: Vec<((f64, f64), &str)> = points
                .iter()
                .filter_map(|(x, y, s)| map((*x, *y)).map(|p| (p, s.as_str())))
                .collect();
            chart
                .draw_series(pts.iter().map(|(p, _)| Circle::new(*p, 5, style)))
                .map_err(err)?;
            // Every point's own circle is taken before any label goes down.
            for (p, _) in &pts {
                let (px, py) = chart.backend_coord(p);
                let (px, py) = (px as f64, py as f64);
                placed.push([px - 5.0, py - 5.0, px + 5.0, py + 5.0]);
            }
            let fs = TICK_FONT - 3.0;
            let h = fs / 1.24;
            let area = chart.plotting_area().get_pixel_range();
            for (p, s) in &pts {
                let (px, py) = chart.backend_coord(p);
                let (px, py) = (px as f64, py as f64);
                let w = text_width(s, fs);
                // Right, left, above, below the point (the label's centre).
                let spots = [
                    (px + 9.0 + w / 2.0, py),
                    (px - 9.0 - w / 2.0, py),
                    (px, py - 9.0 - h / 2.0),
                    (px, py + 9.0 + h / 2.0),
                ];
                let free = spots.into_iter().find(|&(cx, cy)| {
                    let b = [cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0];
                    b[0] >= area.0.start as f64
                        && b[2] <= area.0.end as f64
                        && b[1] >= area.1.start as f64
                        && b[3] <= area.1.end as f64
                        && !placed.iter().any(|q| {
                            b[0] < q[2] + 2.0
                                && q[0] < b[2] + 2.0
                                && b[1] < q[3] + 2.0
                                && q[1] < b[3] + 2.0
                        })
                });
                if let Some((cx, cy)) = free {
                    placed.push([cx - w / 2.0, cy - h / 2.0, cx + w / 2.0, cy + h / 2.0]);
                    let at = (cx - px) as i32;
                    let up = (cy - py) as i32;
                    chart
                        .draw_series(std::iter::once(
                            EmptyElement::at(*p)
                                + Text::new(
                                    s.to_string(),
                                    (at, up),
                                    font(fs).pos(Pos::new(HPos::Center, VPos::Center)),
                                ),
                        ))
                        .map_err(err)?;
                }
            }
        }
        Mark::ErrorBars(bars) => {
            let style = ShapeStyle::from(&c).stroke_width(2);
            for &[x, y, lo, hi] in bars {
                let (Some(p), true) = (map((x, y)), lo.is_finite() || hi.is_finite()) else {
                    continue;
                };
                let lo = if lo.is_finite() { sy.clamp(lo) } else { p.1 };
                let hi = if hi.is_finite() { sy.clamp(hi) } else { p.1 };
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(p.0, lo), (p.0, hi)],
                        style,
                    )))
                    .map_err(err)?;
                for end in [lo, hi] {
                    chart
                        .draw_series(std::iter::once(
                            EmptyElement::at((p.0, end))
                                + PathElement::new(vec![(-5, 0), (5, 0)], style),
                        ))
                        .map_err(err)?;
                }
                chart
                    .draw_series(std::iter::once(Circle::new(
                        p,
                        5,
                        ShapeStyle::from(&c).filled(),
                    )))
                    .map_err(err)?;
            }
        }
        Mark::Band(band) => {
            let pts: Vec<(f64, f64, f64)> = band
                .iter()
                .filter(|b| b.iter().all(|v| v.is_finite()))
                .map(|&[x, lo, hi]| (sx.map(x), sy.clamp(lo), sy.clamp(hi)))
                .filter(|p| p.0.is_finite())
                .collect();
            if pts.len() >= 2 {
                let mut poly: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, p.2)).collect();
                poly.extend(pts.iter().rev().map(|p| (p.0, p.1)));
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        poly,
                        ShapeStyle::from(&c.mix(0.2)).filled(),
                    )))
                    .map_err(err)?;
            }
        }
        Mark::Bars(bars) => {
            let fill = ShapeStyle::from(&c.mix(0.45)).filled();
            let edge = ShapeStyle::from(&c).stroke_width(1);
            for &[x0, x1, h] in bars {
                let (a, b) = (sx.map(x0), sx.map(x1));
                if !(a.is_finite() && b.is_finite() && h.is_finite()) || h <= 0.0 {
                    continue;
                }
                let base = sy.clamp(0.0);
                let top = sy.clamp(h);
                chart
                    .draw_series(std::iter::once(Rectangle::new([(a, base), (b, top)], fill)))
                    .map_err(err)?;
                chart
                    .draw_series(std::iter::once(Rectangle::new([(a, base), (b, top)], edge)))
                    .map_err(err)?;
            }
        }
        Mark::Spans(spans) => {
            let style = ShapeStyle::from(&c).stroke_width(4);
            chart
                .draw_series(spans.iter().filter_map(|&[x0, x1, y]| {
                    let (a, b) = (map((x0, y))?, map((x1, y))?);
                    Some(PathElement::new(vec![a, b], style))
                }))
                .map_err(err)?;
        }
    }
    Ok(())
}

/// Every `step`-th point, so that at most `max` remain (for drawing only).
pub fn thin<T: Clone>(points: &[T], max: usize) -> Vec<T> {
    if points.len() <= max || max == 0 {
        return points.to_vec();
    }
    let step = points.len().div_ceil(max);
    points.iter().step_by(step).cloned().collect()
}

/// A time trace drawn as the lowest and highest point of each of `columns`
/// columns (every excursion stays visible, thousands of samples draw as a
/// few thousand points).
pub fn envelope(trace: &[(f64, f64)], columns: usize) -> Vec<(f64, f64)> {
    let finite: Vec<(f64, f64)> = trace
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    if finite.len() <= 2 * columns {
        return finite;
    }
    let t0 = finite.first().map(|p| p.0).unwrap_or(0.0);
    let t1 = finite.last().map(|p| p.0).unwrap_or(1.0);
    let width = ((t1 - t0) / columns as f64).max(1e-12);
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(2 * columns + 2);
    // (column, its lowest point, its highest point)
    type Column = (usize, (f64, f64), (f64, f64));
    let mut column: Option<Column> = None;
    let flush = |c: Column, out: &mut Vec<(f64, f64)>| {
        let (_, lo, hi) = c;
        if lo.0 <= hi.0 {
            out.extend([lo, hi]);
        } else {
            out.extend([hi, lo]);
        }
    };
    for &(x, y) in &finite {
        let k = ((x - t0) / width) as usize;
        column = match column {
            Some((ck, lo, hi)) if ck == k => Some((
                ck,
                if y < lo.1 { (x, y) } else { lo },
                if y > hi.1 { (x, y) } else { hi },
            )),
            other => {
                if let Some(c) = other {
                    flush(c, &mut out);
                }
                Some((k, (x, y), (x, y)))
            }
        };
    }
    if let Some(c) = column {
        flush(c, &mut out);
    }
    out
}

/// Equal-width histogram bars (x0, x1, count) of `values` over their range.
pub fn histogram(values: &[f64], bins: usize) -> Vec<[f64; 3]> {
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if finite.is_empty() {
        return Vec::new();
    }
    let (lo, hi) = finite
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, hi + 0.5)
    };
    let bins = bins.max(1);
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0usize; bins];
    for v in &finite {
        counts[(((v - lo) / w) as usize).min(bins - 1)] += 1;
    }
    counts
        .iter()
        .enumerate()
        .map(|(i, &c)| [lo + i as f64 * w, lo + (i + 1) as f64 * w, c as f64])
        .collect()
}

/// A number for a title or legend: its value, or `none` where not finite.
pub fn finite_or(v: f64, digits: usize, none: &str) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        none.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_axes_only_where_values_span_a_decade() {
        let a = Axis::log("t [s]");
        assert!(scale(&a, &[0.01, 1.0, 10.0], false).unwrap().log);
        assert!(!scale(&a, &[1.0, 5.0], false).unwrap().log);
        assert!(!scale(&a, &[-1.0, 0.0], false).unwrap().log);
        assert!(scale(&a, &[f64::NAN], false).is_none());
    }

    #[test]
    fn tick_labels_say_decades_plainly() {
        let s = Scale {
            log: true,
            lo: -3.0,
            hi: 2.0,
        };
        assert_eq!(tick_label(-2.0, &s, 1.0), "0.01");
        assert_eq!(tick_label(1.0, &s, 1.0), "10");
        assert_eq!(tick_label(6.0, &s, 1.0), "1e6");
        let l = Scale {
            log: false,
            lo: 0.0,
            hi: 25.0,
        };
        assert_eq!(tick_label(5.0, &l, 5.0), "5");
        assert_eq!(tick_label(-0.0, &l, 0.5), "0");
        assert_eq!(tick_label(0.5, &l, 0.5), "0.5");
    }

    #[test]
    fn a_label_given_twice_is_one_legend_entry() {
        let p = Panel {
            title: String::new(),
            x: Axis::linear("x"),
            y: Axis::linear("y"),
            layers: vec![
                Layer::points("a", PALETTE[0], vec![(0.0, 1.0)]),
                Layer::points("a", PALETTE[0], vec![(1.0, 1.0)]),
                Layer::line("", PALETTE[1], vec![(1.0, 1.0)]),
            ],
        };
        assert_eq!(legend(&p).len(), 1);
    }

    #[test]
    fn thinning_keeps_at_most_max_points() {
        let v: Vec<usize> = (0..1001).collect();
        assert!(thin(&v, 300).len() <= 300);
        assert_eq!(thin(&v, 2000).len(), 1001);
    }
}
