//! The figure of `bfp kinetics --plot`, a panel for each part the report
//! has data for (issue 27's style: data as points, intervals as bars,
//! models as lines):
//!
//! - one panel per loading-rate bin of the spectrum: its rupture forces as
//!   a histogram (a density, 1/pN) with each fitted model's density, mixed
//!   over the bin's own loading rates;
//! - the most-probable force of each rate bin against the loading rate
//!   (log), with the classic line and Bell's MLE;
//! - clamp lifetimes against force: every event a faint point, each force
//!   bin's mean lifetime with its exact 95 % interval as an error bar at
//!   the bin's mean force, each fitted model's mean lifetime as a line
//!   (lifetimes on a log axis where they span decades);
//! - survival per force bin: the events' empirical survival of t - t_min
//!   as steps and every fitted model's survival at the bin's mean force as
//!   lines (at most five bins, spread over the forces);
//! - adhesion frequency per contact duration with its Wilson interval as
//!   an error bar, and the fitted curve at the mean contact area;
//! - with a window scan, every clamp model's distances and rates against
//!   the window's lower end t_min.

use std::path::Path;

use anyhow::{bail, Result};
use plotters::style::RGBColor;

use crate::kinetics::clamp::{self, Bond, ForceBin, Lifetime};
use crate::kinetics::{adhesion, dfs, two_state, ModelResult, Report, BOLTZMANN};
use crate::plot::{self, Axis, Figure, Layer, Mark, Panel, GREY, PALETTE};

/// One colour per model, the same in every panel.
fn model_color(name: &str) -> RGBColor {
    match name {
        "bell" | "slip" => RGBColor(200, 50, 30),
        "dhs_cusp" | "catch_slip" => RGBColor(20, 140, 60),
        "dhs_linear_cubic" | "two_state" => RGBColor(150, 50, 170),
        _ => RGBColor(90, 90, 90),
    }
}

const DATA: RGBColor = RGBColor(30, 90, 200);

/// Each clamp model's dash pattern (on, off px) in the survival panel.
fn pattern(name: &str) -> (u32, u32) {
    match name {
        "slip" => (3, 4),
        "catch_slip" => (10, 5),
        _ => (18, 4),
    }
}

/// A DFS model's density mixed over `rates`, at force f (1/pN).
fn mixed_density(r: &Report, shape: dfs::Shape, f: f64, rates: &[f64]) -> f64 {
    let Some(fit) = r.dfs.model(shape).fit() else {
        return f64::NAN;
    };
    let kt = BOLTZMANN * r.temperature;
    let (x, k0) = (fit.value("x_beta"), fit.value("k_off"));
    let barrier = if shape == dfs::Shape::Bell {
        f64::INFINITY
    } else {
        fit.value("barrier")
    };
    rates
        .iter()
        .map(|&rate| dfs::log_density(shape, f, rate, x, k0, barrier, kt).exp())
        .sum::<f64>()
        / rates.len() as f64
        * 1e-12
}

fn spectra(r: &Report) -> Vec<Panel> {
    let rup = &r.dfs.ruptures;
    if rup.is_empty() {
        return Vec::new();
    }
    let groups: Vec<Vec<usize>> = match &r.dfs.classic {
        Some(c) => c.bins.iter().map(|b| b.members.clone()).collect(),
        None => vec![(0..rup.len()).collect()],
    };
    let fmax = rup.iter().map(|p| p.0).fold(0.0, f64::max) * 1.1;
    let many = groups.len() > 1;
    groups
        .iter()
        .enumerate()
        .filter(|(_, g)| !g.is_empty())
        .map(|(k, g)| {
            let rates: Vec<f64> = g.iter().map(|&i| rup[i].1).collect();
            let geo = (rates.iter().map(|v| v.ln()).sum::<f64>() / rates.len() as f64).exp();
            let bins = ((g.len() as f64).sqrt().ceil() as usize).clamp(5, 30);
            let w = fmax / bins as f64;
            let mut counts = vec![0usize; bins];
            for &i in g {
                counts[((rup[i].0 / w) as usize).min(bins - 1)] += 1;
            }
            let bars: Vec<[f64; 3]> = counts
                .iter()
                .enumerate()
                .map(|(b, &c)| {
                    [
                        b as f64 * w * 1e12,
                        (b + 1) as f64 * w * 1e12,
                        c as f64 / (g.len() as f64 * w * 1e12),
                    ]
                })
                .collect();
            let mut layers = vec![Layer::new(
                format!("ruptures (n {})", g.len()),
                DATA,
                Mark::Bars(bars),
            )];
            for shape in dfs::Shape::ALL {
                if r.dfs.model(shape).fit().is_none() {
                    continue;
                }
                let curve: Vec<(f64, f64)> = (0..=200)
                    .map(|i| {
                        let f = fmax * i as f64 / 200.0;
                        (f * 1e12, mixed_density(r, shape, f, &rates))
                    })
                    .collect();
                layers.push(Layer::line(shape.name(), model_color(shape.name()), curve));
            }
            Panel {
                title: if many {
                    format!("rate bin {}: {:.0} pN/s", k + 1, geo * 1e12)
                } else {
                    format!("all ruptures: {:.0} pN/s (geometric mean)", geo * 1e12)
                },
                x: Axis::linear("rupture force [pN]"),
                y: Axis::linear("density [1/pN]"),
                layers,
            }
        })
        .collect()
}

fn most_probable(r: &Report) -> Option<Panel> {
    let c = r.dfs.classic.as_ref()?;
    let kt = BOLTZMANN * r.temperature;
    let lo = c.bins.first()?.ln_rate - 0.3;
    let hi = c.bins.last()?.ln_rate + 0.3;
    let rate = |lr: f64| lr.exp() * 1e12;
    let mut layers = vec![
        Layer::new(
            "most-probable force per rate bin",
            DATA,
            Mark::Points {
                points: c
                    .bins
                    .iter()
                    .map(|b| (b.rate * 1e12, b.most_probable_force * 1e12))
                    .collect(),
                radius: 5,
                opacity: 1.0,
            },
        ),
        Layer::dashed(
            format!("classic line: x_beta {:.3} nm", c.x_beta * 1e9),
            GREY,
            vec![
                (rate(lo), (c.intercept + c.slope * lo) * 1e12),
                (rate(hi), (c.intercept + c.slope * hi) * 1e12),
            ],
        ),
    ];
    if let Some(f) = r.dfs.bell.fit() {
        // Bell's mode F* = (kT/x) ln(r x / (k0 kT)).
        let (x, k0) = (f.value("x_beta"), f.value("k_off"));
        let line = |lr: f64| (rate(lr), kt / x * (lr.exp() * x / (k0 * kt)).ln() * 1e12);
        layers.push(Layer::line(
            format!("Bell MLE: x_beta {:.3} nm", x * 1e9),
            model_color("bell"),
            vec![line(lo), line(hi)],
        ));
    }
    Some(Panel {
        title: "most-probable rupture force".into(),
        x: Axis::log("loading rate [pN/s]"),
        y: Axis::linear("most-probable force [pN]"),
        layers,
    })
}

/// The clamp models fitted: (name, the model's rate at force f, SI), with
/// the two-state bond's survival for its survival lines.
struct ClampModels {
    slip_like: Vec<(Bond, Vec<f64>)>,
    two_state: Option<Vec<f64>>,
}

fn clamp_models(r: &Report) -> ClampModels {
    let params = |m: &ModelResult| {
        m.fit()
            .map(|f| f.parameters.iter().map(|e| e.value).collect::<Vec<f64>>())
    };
    ClampModels {
        slip_like: [Bond::Slip, Bond::CatchSlip]
            .into_iter()
            .filter_map(|b| params(r.clamp.model(b)).map(|p| (b, p)))
            .collect(),
        two_state: params(&r.clamp.two_state),
    }
}

fn lifetimes(r: &Report) -> Option<Panel> {
    let data = &r.clamp.data;
    if data.is_empty() {
        return None;
    }
    let kt = BOLTZMANN * r.temperature;
    let (f0, f1) = data.iter().fold((f64::MAX, f64::MIN), |(a, b), d| {
        (a.min(d.force), b.max(d.force))
    });
    let mut layers = vec![Layer::new(
        format!("event (n {})", data.len()),
        GREY,
        Mark::Points {
            points: data.iter().map(|d| (d.force * 1e12, d.lifetime)).collect(),
            radius: 3,
            opacity: 0.45,
        },
    )];
    let bins = &r.clamp.bins;
    if !bins.is_empty() {
        layers.push(Layer::new(
            "bin: mean 1/k, exact 95 %",
            DATA,
            Mark::ErrorBars(
                bins.iter()
                    .map(|b| {
                        [
                            b.force * 1e12,
                            b.lifetime_mean,
                            b.lifetime_ci95[0],
                            b.lifetime_ci95[1],
                        ]
                    })
                    .collect(),
            ),
        ));
    }
    let forces: Vec<f64> = (0..=120)
        .map(|i| f0 + (f1 - f0) * i as f64 / 120.0)
        .collect();
    let models = clamp_models(r);
    for (bond, p) in &models.slip_like {
        layers.push(Layer::line(
            bond.name(),
            model_color(bond.name()),
            forces
                .iter()
                .map(|&f| (f * 1e12, 1.0 / clamp::rate(*bond, f, p, kt)))
                .collect(),
        ));
    }
    if let Some(p) = &models.two_state {
        // The bins hold the mean of t - t_min: the two-state bond's mean
        // lifetime past the window, not from t = 0 (its fast state may be
        // gone by t_min).
        let t_min = data
            .iter()
            .map(|d| d.min_lifetime)
            .fold(f64::INFINITY, f64::min);
        layers.push(Layer::line(
            "two_state",
            model_color("two_state"),
            forces
                .iter()
                .map(|&f| (f * 1e12, mean_past(f, p, kt, t_min)))
                .collect(),
        ));
    }
    Some(Panel {
        title: "clamp lifetimes".into(),
        x: Axis::linear("clamp force [pN]"),
        y: Axis::log("lifetime [s]"),
        layers,
    })
}

/// The two-state bond's mean lifetime past t_min, the integral of
/// S(t) / S(t_min) over t > t_min (trapezoids on a grid growing 2 % a
/// step from 1 us, until the survival is below 1e-9).
fn mean_past(f: f64, p: &[f64], kt: f64, t_min: f64) -> f64 {
    let t_min = if t_min.is_finite() {
        t_min.max(0.0)
    } else {
        0.0
    };
    if t_min == 0.0 {
        return two_state::mean_lifetime(f, p, kt);
    }
    let s0 = two_state::survival(f, p, kt, t_min);
    if !(s0 > 0.0 && s0.is_finite()) {
        return f64::NAN;
    }
    let (mut t, mut dt, mut sum, mut prev) = (0.0, 1e-6, 0.0, 1.0);
    for _ in 0..5000 {
        let next = two_state::survival(f, p, kt, t_min + t + dt) / s0;
        if !next.is_finite() {
            return f64::NAN;
        }
        sum += 0.5 * (prev + next) * dt;
        t += dt;
        prev = next;
        if prev < 1e-9 {
            return sum;
        }
        dt *= 1.02;
    }
    f64::NAN
}

/// Each bin's events: the bins partition the events sorted by force in
/// order (equal-count bins, ties kept together); when their counts do not
/// add up to the events, each event goes to the bin of the nearest mean
/// force.
fn bin_members<'a>(bins: &[ForceBin], data: &'a [Lifetime]) -> Vec<Vec<&'a Lifetime>> {
    let mut sorted: Vec<&Lifetime> = data.iter().collect();
    sorted.sort_by(|a, b| a.force.total_cmp(&b.force));
    if bins.iter().map(|b| b.n).sum::<usize>() == sorted.len() {
        let mut out = Vec::new();
        let mut at = 0;
        for b in bins {
            out.push(sorted[at..at + b.n].to_vec());
            at += b.n;
        }
        return out;
    }
    let mut out = vec![Vec::new(); bins.len()];
    for d in sorted {
        let nearest = bins
            .iter()
            .enumerate()
            .min_by(|a, b| {
                (a.1.force - d.force)
                    .abs()
                    .total_cmp(&(b.1.force - d.force).abs())
            })
            .map(|(i, _)| i);
        if let Some(i) = nearest {
            out[i].push(d);
        }
    }
    out
}

fn survival(r: &Report) -> Option<Panel> {
    let bins = &r.clamp.bins;
    if bins.is_empty() || r.clamp.data.is_empty() {
        return None;
    }
    let kt = BOLTZMANN * r.temperature;
    let members = bin_members(bins, &r.clamp.data);
    // At most five bins, spread over the forces.
    let shown: Vec<usize> = if bins.len() <= 5 {
        (0..bins.len()).collect()
    } else {
        let mut v: Vec<usize> = (0..5)
            .map(|i| (i as f64 * (bins.len() - 1) as f64 / 4.0).round() as usize)
            .collect();
        v.dedup();
        v
    };
    let models = clamp_models(r);
    let mut layers = Vec::new();
    let mut model_layers = Vec::new();
    for (k, &b) in shown.iter().enumerate() {
        let ev = &members[b];
        if ev.is_empty() {
            continue;
        }
        let color = PALETTE[k % PALETTE.len()];
        let mut t: Vec<f64> = ev.iter().map(|d| d.lifetime - d.min_lifetime).collect();
        t.sort_by(f64::total_cmp);
        let n = t.len() as f64;
        let mut steps = vec![(0.0, 1.0)];
        for (i, &ti) in t.iter().enumerate() {
            steps.push((ti, 1.0 - i as f64 / n));
            steps.push((ti, 1.0 - (i + 1) as f64 / n));
        }
        layers.push(Layer::line(
            format!("{:.1} pN (n {})", bins[b].force * 1e12, ev.len()),
            color,
            steps,
        ));
        let f = bins[b].force;
        let t_max = t.last().copied().unwrap_or(1.0);
        let t_min = ev[0].min_lifetime;
        let grid: Vec<f64> = (0..=100).map(|i| t_max * i as f64 / 100.0).collect();
        // Each model in the bin's colour, in a pattern of its own.
        for (bond, p) in &models.slip_like {
            let k_f = clamp::rate(*bond, f, p, kt);
            let (on, off) = pattern(bond.name());
            model_layers.push(Layer::new(
                "",
                color,
                Mark::Pattern {
                    points: grid.iter().map(|&s| (s, (-k_f * s).exp())).collect(),
                    on,
                    off,
                },
            ));
        }
        if let Some(p) = &models.two_state {
            let s0 = two_state::survival(f, p, kt, t_min);
            let (on, off) = pattern("two_state");
            model_layers.push(Layer::new(
                "",
                color,
                Mark::Pattern {
                    points: grid
                        .iter()
                        .map(|&s| (s, two_state::survival(f, p, kt, t_min + s) / s0))
                        .collect(),
                    on,
                    off,
                },
            ));
        }
    }
    // The models' patterns in the legend, in black.
    let names: Vec<&str> = models
        .slip_like
        .iter()
        .map(|(b, _)| b.name())
        .chain(models.two_state.as_ref().map(|_| "two_state"))
        .collect();
    for name in names {
        let (on, off) = pattern(name);
        layers.push(Layer::new(
            format!("{name} at the bin's force"),
            RGBColor(0, 0, 0),
            Mark::Pattern {
                points: Vec::new(),
                on,
                off,
            },
        ));
    }
    layers.extend(model_layers);
    Some(Panel {
        title: if shown.len() < bins.len() {
            format!("survival: {} of {} force bins", shown.len(), bins.len())
        } else {
            "survival per force bin".into()
        },
        x: Axis::linear("lifetime past the window t - t_min [s]"),
        y: Axis::log("surviving fraction [1]"),
        layers,
    })
}

fn adhesion_panel(r: &Report) -> Option<Panel> {
    let bins = &r.adhesion.bins;
    if bins.is_empty() {
        return None;
    }
    let mut layers = vec![Layer::new(
        format!("frequency, Wilson 95 % (n {})", r.adhesion.n),
        DATA,
        Mark::ErrorBars(
            bins.iter()
                .map(|b| [b.contact_duration, b.frequency, b.ci95[0], b.ci95[1]])
                .collect(),
        ),
    )];
    if let Some(f) = r.adhesion.fit.fit() {
        let trials = &r.adhesion.trials;
        let area = trials.iter().map(|t| t.contact_area).sum::<f64>() / trials.len() as f64;
        let t1 = bins.iter().map(|b| b.contact_duration).fold(0.0, f64::max) * 1.1;
        let curve: Vec<(f64, f64)> = (0..=100)
            .map(|i| {
                let t = t1 * i as f64 / 100.0;
                (
                    t,
                    adhesion::probability(area, t, f.value("m_k"), f.value("k_off")),
                )
            })
            .collect();
        if curve.iter().all(|p| p.1.is_finite()) {
            layers.push(Layer::line(
                format!(
                    "fit: m_k {:.3} 1/um^2, k_off {:.3} 1/s",
                    f.value("m_k") * 1e-12,
                    f.value("k_off")
                ),
                model_color("bell"),
                curve,
            ));
        }
    }
    Some(Panel {
        title: "adhesion frequency".into(),
        x: Axis::linear("contact duration [s]"),
        y: Axis::linear("adhesion frequency [1]"),
        layers,
    })
}

/// The window scan: each clamp model's distances (nm) and rates (log)
/// against t_min; a model left out at a t_min has no point there.
fn window_scan_panels(r: &Report) -> Vec<Panel> {
    let Some(scan) = r.clamp.window_scan.as_ref().filter(|s| !s.is_empty()) else {
        return Vec::new();
    };
    let mut names: Vec<(&'static str, &'static str)> = Vec::new();
    for row in scan {
        for (model, fit) in &row.models {
            if let clamp::ScanFit::Fitted { parameters, .. } = fit {
                for (p, _) in parameters {
                    if !names.contains(&(*model, *p)) {
                        names.push((*model, *p));
                    }
                }
            }
        }
    }
    let points = |model: &str, param: &str, scale: f64| -> Vec<(f64, f64)> {
        scan.iter()
            .filter_map(|row| {
                row.models
                    .iter()
                    .find(|(m, _)| *m == model)
                    .and_then(|(_, fit)| match fit {
                        clamp::ScanFit::Fitted { parameters, .. } => parameters
                            .iter()
                            .find(|(p, _)| *p == param)
                            .map(|(_, v)| (row.min_lifetime, v * scale)),
                        clamp::ScanFit::LeftOut(_) => None,
                    })
            })
            .collect()
    };
    let (mut distances, mut rates) = (Vec::new(), Vec::new());
    for (k, (model, param)) in names.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let label = format!("{model} {param}");
        let (target, pts) = if param.starts_with('x') {
            (&mut distances, points(model, param, 1e9))
        } else {
            (&mut rates, points(model, param, 1.0))
        };
        target.push(Layer::line(label.clone(), color, pts.clone()));
        target.push(Layer::new(
            label,
            color,
            Mark::Points {
                points: pts,
                radius: 4,
                opacity: 1.0,
            },
        ));
    }
    vec![
        Panel {
            title: "window scan: distances".into(),
            x: Axis::linear("window's lower end t_min [s]"),
            y: Axis::linear("distance [nm]"),
            layers: distances,
        },
        Panel {
            title: "window scan: rates".into(),
            x: Axis::linear("window's lower end t_min [s]"),
            y: Axis::log("rate [1/s]"),
            layers: rates,
        },
    ]
}

/// Every panel the report has data for, on a grid of two columns, into
/// `path` (.svg/.png).
pub fn draw(path: &Path, report: &Report) -> Result<()> {
    let mut panels = spectra(report);
    panels.extend(most_probable(report));
    panels.extend(lifetimes(report));
    panels.extend(survival(report));
    panels.extend(adhesion_panel(report));
    panels.extend(window_scan_panels(report));
    panels.retain(Panel::has_data);
    if panels.is_empty() {
        bail!("nothing to plot: no ruptures, clamps or cycles");
    }
    let mut parts = Vec::new();
    if report.dfs.n > 0 {
        parts.push(format!("{} ruptures", report.dfs.n));
    }
    if report.clamp.n > 0 {
        parts.push(format!("{} clamp lifetimes", report.clamp.n));
    }
    if report.adhesion.n > 0 {
        parts.push(format!("{} adhesion cycles", report.adhesion.n));
    }
    let mut best = Vec::new();
    if let Some(b) = report.dfs.best {
        best.push(format!("spectrum {b}"));
    }
    if let Some(b) = report.clamp.best {
        best.push(format!("clamp {b}"));
    }
    let best = if best.is_empty() {
        String::new()
    } else {
        format!("; best by AIC: {}", best.join(", "))
    };
    plot::draw(
        path,
        &Figure {
            title: format!(
                "kinetics from {} events at T = {} K: {}{best}",
                report.events,
                report.temperature,
                parts.join(", ")
            ),
            columns: 2,
            panels,
        },
    )
}
