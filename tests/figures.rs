//! Every `--plot` of every subcommand looked at as a reader would, on its
//! SVG (issue 27): no text says NaN or inf; a legend names each label at
//! most once and sits over no data; no text covers another (boxes from the
//! font size and position: 0.6 x font size a character wide, one font size
//! high, rotated with the text); every panel (a pair of axis lines) holds at
//! least one data mark. On the docs' inputs and on clamp-only, ramp-only,
//! adhesion-only and no-rupture event sets, each made here from code.
//!
//! `BFP_FIGURES_BIN=/path/to/bfp` runs the same checks against another
//! build (the figures before issue 27 fail them: docs/testing.md).

use std::path::{Path, PathBuf};
use std::process::Command;

use bfp_force::fit::Curve;
use bfp_force::noise::Noise;

mod common;
use common::{event_json, noisy, truth_curve, write_events_json};

const PN: f64 = 1e-12;
const KT: f64 = 1.380_649e-23 * 298.15;

fn bin() -> String {
    std::env::var("BFP_FIGURES_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_bfp").to_string())
}

fn dir(name: &str) -> PathBuf {
    common::scratch_dir("figures", name)
}

fn bfp(args: &[&str]) {
    let out = Command::new(bin()).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "bfp {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn repo(path: &str) -> String {
    format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))
}

// ---------------------------------------------------------------------------
// The SVG as a reader sees it.

#[derive(Debug, Clone)]
struct Text {
    s: String,
    /// left, top, right, bottom (px)
    bbox: [f64; 4],
    start_anchored: bool,
}

#[derive(Debug)]
struct Mark {
    kind: String,
    points: Vec<(f64, f64)>,
    /// a black line, full opacity (an axis or a tick)
    black: bool,
    /// a grid line (opacity below 1)
    faint_grid: bool,
}

#[derive(Debug, Clone, Copy)]
struct PanelBox {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

struct Svg {
    texts: Vec<Text>,
    marks: Vec<Mark>,
    panels: Vec<PanelBox>,
}

fn num(n: &roxmltree::Node, a: &str) -> f64 {
    n.attribute(a)
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(0.0)
}

fn points_of(s: &str) -> Vec<(f64, f64)> {
    s.split_whitespace()
        .filter_map(|p| {
            let (x, y) = p.split_once(',')?;
            Some((x.parse().ok()?, y.parse().ok()?))
        })
        .collect()
}

/// The (x, y) pairs of a path's `d` (every coordinate pair of M/L/H-free paths).
fn path_points(d: &str) -> Vec<(f64, f64)> {
    let nums: Vec<f64> = d
        .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
        .filter_map(|t| t.parse().ok())
        .collect();
    nums.chunks(2)
        .filter(|c| c.len() == 2)
        .map(|c| (c[0], c[1]))
        .collect()
}

fn parse(path: &Path) -> Svg {
    let text = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let mut texts = Vec::new();
    let mut marks = Vec::new();
    for n in doc.descendants().filter(|n| n.is_element()) {
        let tag = n.tag_name().name();
        if tag == "text" {
            let s: String = n
                .descendants()
                .filter(|c| c.is_text())
                .filter_map(|c| c.text())
                .collect::<String>()
                .trim()
                .to_string();
            if s.is_empty() {
                continue;
            }
            let (x, y, fs) = (num(&n, "x"), num(&n, "y"), num(&n, "font-size"));
            let w = 0.6 * fs * s.chars().count() as f64;
            let dy = n.attribute("dy").unwrap_or("0");
            let dy_px = if let Some(v) = dy.strip_suffix("em") {
                v.parse::<f64>().unwrap_or(0.0) * fs
            } else if let Some(v) = dy.strip_suffix("ex") {
                v.parse::<f64>().unwrap_or(0.0) * 0.5 * fs
            } else {
                dy.parse().unwrap_or(0.0)
            };
            // The glyphs span about 0.76 em above the baseline.
            let top = y + dy_px - 0.76 * fs;
            let anchor = n.attribute("text-anchor").unwrap_or("start");
            let left = match anchor {
                "middle" => x - w / 2.0,
                "end" => x - w,
                _ => x,
            };
            let mut bbox = [left, top, left + w, top + fs];
            if let Some(t) = n.attribute("transform") {
                let args: Vec<f64> = t
                    .trim_start_matches("rotate(")
                    .trim_end_matches(')')
                    .split(',')
                    .filter_map(|v| v.trim().parse().ok())
                    .collect();
                if let [angle, cx, cy] = args[..] {
                    let (sin, cos) = angle.to_radians().sin_cos();
                    let corners = [
                        (bbox[0], bbox[1]),
                        (bbox[2], bbox[1]),
                        (bbox[0], bbox[3]),
                        (bbox[2], bbox[3]),
                    ]
                    .map(|(px, py)| {
                        let (a, b) = (px - cx, py - cy);
                        (cx + a * cos - b * sin, cy + a * sin + b * cos)
                    });
                    bbox = [
                        corners.iter().map(|c| c.0).fold(f64::INFINITY, f64::min),
                        corners.iter().map(|c| c.1).fold(f64::INFINITY, f64::min),
                        corners
                            .iter()
                            .map(|c| c.0)
                            .fold(f64::NEG_INFINITY, f64::max),
                        corners
                            .iter()
                            .map(|c| c.1)
                            .fold(f64::NEG_INFINITY, f64::max),
                    ];
                }
            }
            texts.push(Text {
                s,
                bbox,
                start_anchored: anchor == "start" && n.attribute("transform").is_none(),
            });
            continue;
        }
        let stroke = n.attribute("stroke").unwrap_or("none");
        let fill = n.attribute("fill").unwrap_or("none");
        let opacity = n
            .attribute("opacity")
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(1.0);
        let points = match tag {
            "polyline" | "polygon" => points_of(n.attribute("points").unwrap_or("")),
            "line" => vec![
                (num(&n, "x1"), num(&n, "y1")),
                (num(&n, "x2"), num(&n, "y2")),
            ],
            "circle" => vec![(num(&n, "cx"), num(&n, "cy"))],
            "rect" => {
                if fill == "none" || fill.eq_ignore_ascii_case("#FFFFFF") {
                    continue;
                }
                let (x, y) = (num(&n, "x"), num(&n, "y"));
                vec![
                    (x, y),
                    (x + num(&n, "width"), y + num(&n, "height")),
                    (x + 0.5 * num(&n, "width"), y + 0.5 * num(&n, "height")),
                ]
            }
            "path" => path_points(n.attribute("d").unwrap_or("")),
            _ => continue,
        };
        marks.push(Mark {
            kind: tag.to_string(),
            points,
            black: stroke == "#000000" && opacity >= 1.0 && tag == "polyline",
            faint_grid: opacity < 1.0 && stroke == "#000000" && tag == "line",
        });
    }
    // Panels: a vertical axis line whose lower end meets a horizontal one
    // at its left end, both longer than 40 px.
    let lines: Vec<&Mark> = marks
        .iter()
        .filter(|m| m.black && m.points.len() == 2)
        .collect();
    let mut panels = Vec::new();
    for v in &lines {
        let (a, b) = (v.points[0], v.points[1]);
        if (a.0 - b.0).abs() > 0.5 || (a.1 - b.1).abs() < 40.0 {
            continue;
        }
        let (vt, vb) = (a.1.min(b.1), a.1.max(b.1));
        for h in &lines {
            let (c, d) = (h.points[0], h.points[1]);
            if (c.1 - d.1).abs() > 0.5 || (c.0 - d.0).abs() < 40.0 {
                continue;
            }
            let (hl, hr) = (c.0.min(d.0), c.0.max(d.0));
            if (hl - a.0).abs() <= 2.0 && (c.1 - vb).abs() <= 2.0 {
                panels.push(PanelBox {
                    x0: hl,
                    x1: hr,
                    y0: vt,
                    y1: vb,
                });
            }
        }
    }
    Svg {
        texts,
        marks,
        panels,
    }
}

fn inside(p: &PanelBox, (x, y): (f64, f64)) -> bool {
    x > p.x0 + 1.0 && x < p.x1 - 1.0 && y > p.y0 + 1.0 && y < p.y1 - 1.0
}

fn is_data(m: &Mark) -> bool {
    // An axis or a tick is a black two-point polyline.
    let axis = m.black && m.points.len() == 2 && m.kind == "polyline";
    !(m.faint_grid || axis)
}

/// Everything a reader would trip over in the figure at `path`.
fn problems(path: &Path) -> Vec<String> {
    let svg = parse(path);
    let mut out = Vec::new();
    // No NaN, no inf.
    for t in &svg.texts {
        let bad =
            t.s.split(|c: char| !c.is_ascii_alphanumeric())
                .any(|w| matches!(w.to_ascii_lowercase().as_str(), "nan" | "inf" | "infinity"));
        if bad {
            out.push(format!("text {:?} says NaN or inf", t.s));
        }
    }
    if svg.panels.is_empty() {
        out.push("no panel (no pair of axis lines)".into());
    }
    // Every panel with a data mark.
    for p in &svg.panels {
        let n = svg
            .marks
            .iter()
            .filter(|m| is_data(m) && m.points.iter().any(|&q| inside(p, q)))
            .count();
        if n == 0 {
            out.push(format!(
                "the panel at x {:.0}..{:.0}, y {:.0}..{:.0} has no data mark",
                p.x0, p.x1, p.y0, p.y1
            ));
        }
    }
    // Legends: the start-anchored texts level with a panel, right of its
    // vertical axis and of no other panel's nearer (tick labels are
    // anchored at their end or middle).
    let level = |t: &Text, p: &PanelBox| t.bbox[1] >= p.y0 - 2.0 && t.bbox[3] <= p.y1 + 2.0;
    let owner = |t: &Text| {
        svg.panels
            .iter()
            .enumerate()
            .filter(|(_, p)| level(t, p) && t.bbox[0] > p.x0)
            .max_by(|a, b| a.1.x0.total_cmp(&b.1.x0))
            .map(|(i, _)| i)
    };
    for (k, p) in svg.panels.iter().enumerate() {
        let entries: Vec<&Text> = svg
            .texts
            .iter()
            .filter(|t| t.start_anchored && owner(t) == Some(k))
            .collect();
        for (i, a) in entries.iter().enumerate() {
            if entries[..i].iter().any(|b| b.s == a.s) {
                out.push(format!("legend entry {:?} more than once in a panel", a.s));
            }
        }
        // A legend over the data hides it.
        for t in &entries {
            let covered = svg
                .marks
                .iter()
                .filter(|m| is_data(m) && m.kind != "rect")
                .flat_map(|m| m.points.iter())
                .filter(|&&q| inside(p, q))
                .filter(|&&(x, y)| x > t.bbox[0] && x < t.bbox[2] && y > t.bbox[1] && y < t.bbox[3])
                .count();
            if covered > 0 {
                out.push(format!(
                    "legend entry {:?} lies over {covered} data point(s)",
                    t.s
                ));
            }
        }
    }
    // No text over another (1 px of slack for the estimate).
    for (i, a) in svg.texts.iter().enumerate() {
        for b in &svg.texts[..i] {
            let overlap_x = a.bbox[2].min(b.bbox[2]) - a.bbox[0].max(b.bbox[0]);
            let overlap_y = a.bbox[3].min(b.bbox[3]) - a.bbox[1].max(b.bbox[1]);
            if overlap_x > 1.0 && overlap_y > 1.0 {
                out.push(format!("text {:?} overlaps {:?}", a.s, b.s));
            }
        }
    }
    out
}

fn assert_readable(path: &Path) {
    let p = problems(path);
    assert!(p.is_empty(), "{}:\n  {}", path.display(), p.join("\n  "));
}

/// The texts of a figure, for checks of what it says.
fn texts(path: &Path) -> Vec<String> {
    parse(path).texts.into_iter().map(|t| t.s).collect()
}

fn panel_count(path: &Path) -> usize {
    parse(path).panels.len()
}

// ---------------------------------------------------------------------------
// The checker itself, on figures drawn by hand.

#[test]
fn the_checker_finds_nan_overlaps_empty_panels_and_repeated_legends() {
    let d = dir("checker");
    let axes = |x0: f64, y0: f64| {
        format!(
            r##"<polyline fill="none" opacity="1" stroke="#000000" stroke-width="1" points="{x0},{y0} {x0},{} "/>
<polyline fill="none" opacity="1" stroke="#000000" stroke-width="1" points="{x0},{} {},{} "/>"##,
            y0 + 200.0,
            y0 + 200.0,
            x0 + 300.0,
            y0 + 200.0
        )
    };
    let text = |x: f64, y: f64, anchor: &str, s: &str| {
        format!(
            r#"<text x="{x}" y="{y}" dy="0.76em" text-anchor="{anchor}" font-family="sans-serif" font-size="12">{s}</text>"#
        )
    };
    let write = |name: &str, body: String| {
        let p = d.join(name);
        std::fs::write(
            &p,
            format!(
                r#"<svg width="800" height="600" xmlns="http://www.w3.org/2000/svg">{body}</svg>"#
            ),
        )
        .unwrap();
        p
    };
    let circle = |x: f64, y: f64| format!(r##"<circle cx="{x}" cy="{y}" r="3" fill="#1E5AC8"/>"##);
    let good = write(
        "good.svg",
        format!(
            "{}{}{}{}",
            axes(50.0, 20.0),
            circle(100.0, 100.0),
            text(360.0, 30.0, "start", "data"),
            text(360.0, 50.0, "start", "model")
        ),
    );
    assert_eq!(problems(&good), Vec::<String>::new());
    let nan = write(
        "nan.svg",
        format!(
            "{}{}{}",
            axes(50.0, 20.0),
            circle(100.0, 100.0),
            text(400.0, 5.0, "middle", "median NaN pN")
        ),
    );
    assert!(problems(&nan)[0].contains("NaN"), "{:?}", problems(&nan));
    let empty = write("empty.svg", axes(50.0, 20.0));
    assert!(problems(&empty)[0].contains("no data mark"));
    let twice = write(
        "twice.svg",
        format!(
            "{}{}{}{}",
            axes(50.0, 20.0),
            circle(100.0, 100.0),
            text(360.0, 30.0, "start", "196.1 Pa"),
            text(360.0, 50.0, "start", "196.1 Pa")
        ),
    );
    assert!(problems(&twice)[0].contains("more than once"));
    let over = write(
        "over.svg",
        format!(
            "{}{}{}{}",
            axes(50.0, 20.0),
            circle(100.0, 100.0),
            text(300.0, 300.0, "middle", "500.0"),
            text(290.0, 305.0, "start", "model at 150 Pa")
        ),
    );
    assert!(problems(&over).iter().any(|p| p.contains("overlaps")));
    let covering = write(
        "covering.svg",
        format!(
            "{}{}{}",
            axes(50.0, 20.0),
            circle(100.0, 100.0),
            text(80.0, 95.0, "start", "data")
        ),
    );
    assert!(problems(&covering)[0].contains("over 1 data point"));
    // A rotated axis label is as tall as it is long: it covers the ticks
    // beside it only if it reaches them.
    let rotated = write(
        "rotated.svg",
        format!(
            r#"{}{}<text x="20" y="120" dy="0.76em" text-anchor="middle" font-size="12" transform="rotate(270, 20, 120)">force [pN]</text>{}"#,
            axes(50.0, 20.0),
            circle(100.0, 100.0),
            text(30.0, 110.0, "end", "10.0")
        ),
    );
    assert!(problems(&rotated)[0].contains("overlaps"));
}

// ---------------------------------------------------------------------------
// bfp curve and bfp bench.

#[test]
fn curve_figures_of_the_docs_read_at_a_glance() {
    let d = dir("curve");
    let pull = d.join("example-curve.svg");
    bfp(&[
        "curve",
        "--from",
        "0",
        "--to",
        "8.4e-10",
        "--points",
        "60",
        "--plot",
        pull.to_str().unwrap(),
    ]);
    assert_readable(&pull);
    assert_eq!(panel_count(&pull), 2);
    let push = d.join("cantilever-push.svg");
    bfp(&[
        "curve",
        "--params",
        &repo("launch_config/push_cantilever.yaml"),
        "--from",
        "0",
        "--to",
        "-2.5e-10",
        "--points",
        "60",
        "--plot",
        push.to_str().unwrap(),
    ]);
    assert_readable(&push);
    let png = d.join("example-curve.png");
    bfp(&["curve", "--points", "20", "--plot", png.to_str().unwrap()]);
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
}

#[test]
fn bench_figure_reads_at_a_glance() {
    let d = dir("bench");
    let svg = d.join("tier-tradeoff.svg");
    bfp(&["bench", "--samples", "40", "--plot", svg.to_str().unwrap()]);
    assert_readable(&svg);
}

// ---------------------------------------------------------------------------
// bfp fit-stiffness: nine curves at three suctions, as a lab measures them
// (each curve's suction a little off its set value), from the exact series
// solve (tests/fit_stiffness.rs's construction, in tests/common).

fn write_curves(path: &Path, curves: &[Curve]) {
    let mut out = String::from("curve,pressure,piezo,deflection\n");
    for c in curves {
        for (x, d) in c.piezo.iter().zip(&c.deflection) {
            out.push_str(&format!("{},{},{x:e},{d:e}\n", c.name, c.pressure));
        }
    }
    std::fs::write(path, out).unwrap();
}

#[test]
fn fit_stiffness_figure_of_nine_lab_curves_has_one_legend_entry_per_suction() {
    let d = dir("fit");
    let mut curves = Vec::new();
    for (i, p) in [196.1, 294.2, 392.3].into_iter().enumerate() {
        for j in 0..3 {
            let n = 3 * i + j;
            // The gauge reads each curve's suction a little differently.
            let pressure = p + 0.03 * (j as f64 - 1.0);
            curves.push(truth_curve(
                &format!("{}", n + 1),
                pressure,
                7.1e-3,
                1.3e-6 + 41.3e-9 * n as f64,
                1.0e-9,
                250e-12,
            ));
        }
    }
    // 0.3 nm of deflection noise.
    let curves = noisy(&curves, 27, 0.3e-9);
    let csv = d.join("lab.csv");
    write_curves(&csv, &curves);
    let svg = d.join("fit.svg");
    let png = d.join("fit.png");
    for out in [&svg, &png] {
        bfp(&[
            "fit-stiffness",
            csv.to_str().unwrap(),
            "--params",
            &repo("launch_config/push_cantilever.yaml"),
            "--plot",
            out.to_str().unwrap(),
        ]);
    }
    assert_readable(&svg);
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    let t = texts(&svg);
    // Three suctions: one entry each in the data's legend and in the
    // residuals', one for the model.
    for p in ["196.1 Pa", "294.2 Pa", "392.3 Pa"] {
        assert_eq!(t.iter().filter(|s| s.contains(p)).count(), 2, "{p}: {t:?}");
    }
    assert_eq!(t.iter().filter(|s| s.contains("model")).count(), 1, "{t:?}");
    assert_eq!(panel_count(&svg), 2);
}

// ---------------------------------------------------------------------------
// bfp kinetics: the docs' file, a lab's catch bond, and one kind of event
// at a time.

/// Bell ramps at 100, 300 and 1000 pN/s (x_beta 0.5 nm, k_off 0.5 /s).
fn ramps(rng: &mut Noise, count: usize) -> Vec<serde_json::Value> {
    let (x, k0) = (0.5e-9, 0.5);
    (0..count)
        .map(|i| {
            let r = [100.0, 300.0, 1000.0][i % 3] * PN * (0.3 * rng.gaussian()).exp();
            let f = (1.0 - x * r * rng.uniform().ln() / (k0 * KT)).ln() * KT / x;
            event_json(i + 1, true, f, r, f64::NAN, f64::NAN, 0.5)
        })
        .collect()
}

/// A catch-slip bond's lifetime at force f (k_catch 5 /s, x_catch 0.6 nm,
/// k_slip 0.05 /s, x_slip 0.4 nm), by inverse transform.
fn catch_slip_lifetime(rng: &mut Noise, f: f64) -> f64 {
    let k = 5.0 * (-f * 0.6e-9 / KT).exp() + 0.05 * (f * 0.4e-9 / KT).exp();
    -rng.uniform().ln() / k
}

/// Clamps at 5..40 pN, lifetimes of at least 0.02 s.
fn clamps(rng: &mut Noise, count: usize) -> Vec<serde_json::Value> {
    let mut out = Vec::new();
    while out.len() < count {
        let f = (5.0 + 35.0 * rng.uniform()) * PN;
        let t = catch_slip_lifetime(rng, f);
        if t >= 0.02 {
            out.push(event_json(out.len() + 1, true, f, 1e-9, f, t, 0.5));
        }
    }
    out
}

/// Contacts of 0.1 to 2 s, a bond with P = 1 - exp(-m_k A (1 - exp(-k t)))
/// (m_k 2 /um^2, k 1 /s); a bond's rupture not measured.
fn adhesion(rng: &mut Noise, count: usize) -> Vec<serde_json::Value> {
    (0..count)
        .map(|i| {
            let tc: f64 = [0.1, 0.25, 0.5, 1.0, 2.0][i % 5];
            let area = std::f64::consts::PI * 0.25e-12;
            let p = 1.0 - (-area * 2e12 * (1.0 - (-tc).exp())).exp();
            let bond = rng.uniform() < p;
            event_json(i + 1, bond, f64::NAN, f64::NAN, f64::NAN, f64::NAN, tc)
        })
        .collect()
}

fn kinetics_figure(d: &Path, name: &str, rows: &[serde_json::Value], extra: &[&str]) -> PathBuf {
    let json = d.join(format!("{name}.json"));
    write_events_json(&json, rows);
    let svg = d.join(format!("{name}.svg"));
    let mut args = vec!["kinetics", json.to_str().unwrap()];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--plot", svg.to_str().unwrap()]);
    bfp(&args);
    svg
}

#[test]
fn kinetics_figures_of_one_kind_of_event_read_at_a_glance() {
    let d = dir("kinetics-kinds");
    let mut rng = Noise::new(2027);
    let clamp_only = kinetics_figure(&d, "clamp-only", &clamps(&mut rng, 120), &[]);
    assert_readable(&clamp_only);
    let ramp_only = kinetics_figure(&d, "ramp-only", &ramps(&mut rng, 240), &[]);
    assert_readable(&ramp_only);
    let adhesion_only = kinetics_figure(&d, "adhesion-only", &adhesion(&mut rng, 400), &[]);
    assert_readable(&adhesion_only);
    assert_eq!(panel_count(&adhesion_only), 1);
}

#[test]
fn kinetics_figure_of_the_docs_file_reads_at_a_glance() {
    let d = dir("kinetics-docs");
    let out = Command::new("python3")
        .arg(repo("scripts/synthetic-events.py"))
        .output()
        .expect("python3 runs scripts/synthetic-events.py");
    assert!(out.status.success());
    let csv = d.join("events.csv");
    std::fs::write(&csv, &out.stdout).unwrap();
    for ext in ["svg", "png"] {
        let fig = d.join(format!("kinetics.{ext}"));
        bfp(&[
            "kinetics",
            csv.to_str().unwrap(),
            "--plot",
            fig.to_str().unwrap(),
        ]);
    }
    assert_readable(&d.join("kinetics.svg"));
    assert!(std::fs::read(d.join("kinetics.png"))
        .unwrap()
        .starts_with(b"\x89PNG"));
    // With the window scan too.
    let scan = d.join("scan.svg");
    bfp(&[
        "kinetics",
        csv.to_str().unwrap(),
        "--window-scan",
        "--plot",
        scan.to_str().unwrap(),
    ]);
    assert_readable(&scan);
}

/// A lab's catch bond: 301 lifetimes in an "F,t" file (pN, s), 71 of them at
/// zero force, the rest at clamps around 8, 15, 25 and 35 pN.
#[test]
fn kinetics_figure_of_a_lab_catch_bond_shows_every_bin_and_event() {
    let d = dir("kinetics-lab");
    let mut rng = Noise::new(301);
    let mut s = String::from("F,t\n");
    for i in 0..301 {
        let f = if i < 71 {
            0.0
        } else {
            [8.0, 15.0, 25.0, 35.0][i % 4] + 0.5 * rng.gaussian()
        };
        let t = loop {
            let t = catch_slip_lifetime(&mut rng, f * PN);
            if t >= 0.02 {
                break t;
            }
        };
        s.push_str(&format!("{f:.2},{t:.4}\n"));
    }
    let lab = d.join("lab.csv");
    std::fs::write(&lab, s).unwrap();
    let svg = d.join("lab.svg");
    bfp(&[
        "kinetics",
        lab.to_str().unwrap(),
        "--column",
        "clamp_force=F",
        "--column",
        "lifetime=t",
        "--unit",
        "force=pN",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert_readable(&svg);
    let svg_parsed = parse(&svg);
    // Every event a point: at least 301 circles.
    let circles = svg_parsed
        .marks
        .iter()
        .filter(|m| m.kind == "circle")
        .count();
    assert!(circles >= 301, "{circles} circles");
}

// ---------------------------------------------------------------------------
// bfp analyze --plot and --events --plot, on recordings made as the node
// records them (tests/events.rs's construction, in tests/common).

#[cfg(feature = "ros")]
mod recordings {
    use super::common::session::{record_session, Spec};
    use super::*;
    use bfp_force::scene::Params;

    fn figures(name: &str, specs: &[Spec]) -> (PathBuf, PathBuf) {
        let d = dir(name);
        let bag = d.join("session.mcap");
        record_session(&bag, &Params::default(), specs);
        let (forces, events) = (d.join("forces.svg"), d.join("events.svg"));
        bfp(&[
            "analyze",
            bag.to_str().unwrap(),
            "--plot",
            forces.to_str().unwrap(),
        ]);
        bfp(&[
            "analyze",
            bag.to_str().unwrap(),
            "--events",
            "--plot",
            events.to_str().unwrap(),
        ]);
        (forces, events)
    }

    #[test]
    fn analyze_figures_of_a_mixed_session_read_at_a_glance() {
        let (forces, events) = figures(
            "mixed",
            &[
                (true, 300.0, 25.0, None),
                (false, 300.0, 0.0, None),
                (true, 1000.0, 35.0, None),
                (true, 300.0, 100.0, Some((10.0, 0.25))),
                (false, 1000.0, 0.0, None),
                (true, 100.0, 18.0, None),
            ],
        );
        assert_readable(&forces);
        assert_readable(&events);
        assert_eq!(panel_count(&events), 2, "trace and rupture histogram");
    }

    #[test]
    fn analyze_figures_of_clamps_only_and_ramps_only_read_at_a_glance() {
        let (_, clamps) = figures(
            "clamps",
            &[
                (true, 300.0, 100.0, Some((10.0, 0.25))),
                (true, 300.0, 100.0, Some((15.0, 0.4))),
                (true, 300.0, 100.0, Some((20.0, 0.1))),
            ],
        );
        assert_readable(&clamps);
        let (_, ramps) = figures(
            "ramps",
            &[
                (true, 300.0, 25.0, None),
                (true, 1000.0, 35.0, None),
                (true, 100.0, 18.0, None),
            ],
        );
        assert_readable(&ramps);
    }

    /// The demo's case: cycles without a rupture. No NaN in the title, and
    /// no empty histogram.
    #[test]
    fn analyze_events_figure_without_ruptures_says_so_and_leaves_the_histogram_out() {
        let (forces, events) = figures(
            "no-ruptures",
            &[
                (false, 300.0, 0.0, None),
                (false, 1000.0, 0.0, None),
                (false, 300.0, 0.0, None),
            ],
        );
        assert_readable(&forces);
        assert_readable(&events);
        assert_eq!(panel_count(&events), 1);
        assert!(
            texts(&events).iter().any(|t| t.contains("no ruptures")),
            "{:?}",
            texts(&events)
        );
    }
}
