//! The figures of `bfp kinetics --plot`: rupture-force histograms per
//! loading-rate bin with the fitted densities (each bin's density is the
//! mean of the model's density over the bin's own loading rates), the
//! most-probable force against ln(rate) with the classic line and the
//! Bell fit's, mean lifetime against clamp force with both models, and the
//! adhesion frequency against contact time with the fit; with a window
//! scan, every clamp model's distances and rates against t_min.

use std::path::Path;

use anyhow::{bail, Result};
use plotters::style::RGBColor;

use crate::kinetics::{adhesion, clamp, dfs, two_state, ModelResult, Report, BOLTZMANN};
use crate::plot::{self, Panel, Series};

const PALETTE: [RGBColor; 6] = [
    RGBColor(30, 90, 200),
    RGBColor(200, 60, 30),
    RGBColor(20, 150, 70),
    RGBColor(150, 40, 160),
    RGBColor(200, 140, 0),
    RGBColor(60, 60, 60),
];
const GREY: RGBColor = RGBColor(150, 150, 150);

fn series(
    label: impl Into<String>,
    color: RGBColor,
    dashed: bool,
    points: Vec<(f64, f64)>,
) -> Series {
    Series {
        label: label.into(),
        color,
        dashed,
        points,
    }
}

/// The best DFS model's density mixed over `rates`, at force f (1/pN).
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

fn spectra(r: &Report) -> Option<Panel> {
    let rup = &r.dfs.ruptures;
    if rup.is_empty() {
        return None;
    }
    let groups: Vec<Vec<usize>> = match &r.dfs.classic {
        Some(c) => c.bins.iter().map(|b| b.members.clone()).collect(),
        None => vec![(0..rup.len()).collect()],
    };
    let fmax = rup.iter().map(|p| p.0).fold(0.0, f64::max) * 1.1;
    let best = match r.dfs.best {
        Some("dhs_cusp") => Some(dfs::Shape::Cusp),
        Some("dhs_linear_cubic") => Some(dfs::Shape::LinearCubic),
        Some(_) => Some(dfs::Shape::Bell),
        None => None,
    };
    let mut out = Vec::new();
    for (k, g) in groups.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let rates: Vec<f64> = g.iter().map(|&i| rup[i].1).collect();
        let geo = (rates.iter().map(|v| v.ln()).sum::<f64>() / rates.len() as f64).exp();
        // The histogram as a step line, normalised to a density (1/pN).
        let bins = ((g.len() as f64).sqrt().ceil() as usize).clamp(5, 30);
        let w = fmax / bins as f64;
        let mut counts = vec![0usize; bins];
        for &i in g {
            counts[((rup[i].0 / w) as usize).min(bins - 1)] += 1;
        }
        let mut pts = Vec::new();
        for (b, &c) in counts.iter().enumerate() {
            let d = c as f64 / (g.len() as f64 * w * 1e12);
            pts.push((b as f64 * w * 1e12, d));
            pts.push(((b + 1) as f64 * w * 1e12, d));
        }
        out.push(series(
            format!("{:.0} pN/s (n {})", geo * 1e12, g.len()),
            color,
            false,
            pts,
        ));
        if let Some(shape) = best {
            let curve: Vec<(f64, f64)> = (0..=200)
                .map(|i| {
                    let f = fmax * i as f64 / 200.0;
                    (f * 1e12, mixed_density(r, shape, f, &rates))
                })
                .collect();
            out.push(series(format!("{} fit", shape.name()), color, true, curve));
        }
    }
    Some(Panel {
        x_label: "rupture force [pN]".into(),
        y_label: "density [1/pN]".into(),
        series: out,
    })
}

fn most_probable(r: &Report) -> Option<Panel> {
    let c = r.dfs.classic.as_ref()?;
    let kt = BOLTZMANN * r.temperature;
    let lo = c.bins.first()?.ln_rate - 0.3;
    let hi = c.bins.last()?.ln_rate + 0.3;
    let mut s = vec![
        series(
            "most-probable force per rate bin",
            PALETTE[0],
            false,
            c.bins
                .iter()
                .map(|b| (b.ln_rate, b.most_probable_force * 1e12))
                .collect(),
        ),
        series(
            format!("classic line: x_beta {:.3} nm", c.x_beta * 1e9),
            PALETTE[1],
            true,
            vec![
                (lo, (c.intercept + c.slope * lo) * 1e12),
                (hi, (c.intercept + c.slope * hi) * 1e12),
            ],
        ),
    ];
    if let Some(f) = r.dfs.bell.fit() {
        // Bell's mode F* = (kT/x) ln(r x / (k0 kT)).
        let (x, k0) = (f.value("x_beta"), f.value("k_off"));
        let line = |lr: f64| (lr, kt / x * (lr.exp() * x / (k0 * kt)).ln() * 1e12);
        s.push(series(
            format!("Bell MLE: x_beta {:.3} nm", x * 1e9),
            PALETTE[2],
            true,
            vec![line(lo), line(hi)],
        ));
    }
    Some(Panel {
        x_label: "ln(loading rate / (1 N/s))".into(),
        y_label: "most-probable rupture force [pN]".into(),
        series: s,
    })
}

fn lifetimes(r: &Report) -> Option<Panel> {
    let bins = &r.clamp.bins;
    if bins.is_empty() {
        return None;
    }
    let kt = BOLTZMANN * r.temperature;
    let (f0, f1) = r.clamp.data.iter().fold((f64::MAX, f64::MIN), |(a, b), d| {
        (a.min(d.force), b.max(d.force))
    });
    let mut s = vec![
        series(
            "mean lifetime 1/k per force bin",
            PALETTE[0],
            false,
            bins.iter()
                .map(|b| (b.force * 1e12, b.lifetime_mean))
                .collect(),
        ),
        series(
            "exact 95 % interval",
            GREY,
            true,
            bins.iter()
                .map(|b| (b.force * 1e12, b.lifetime_ci95[0]))
                .collect(),
        ),
        series(
            "",
            GREY,
            true,
            bins.iter()
                .map(|b| (b.force * 1e12, b.lifetime_ci95[1]))
                .collect(),
        ),
    ];
    for (k, bond) in [clamp::Bond::Slip, clamp::Bond::CatchSlip]
        .into_iter()
        .enumerate()
    {
        if let ModelResult::Fitted(f) = r.clamp.model(bond) {
            let p: Vec<f64> = f.parameters.iter().map(|e| e.value).collect();
            s.push(series(
                format!("{} (AIC {:.1})", bond.name(), f.aic),
                PALETTE[1 + k],
                false,
                (0..=100)
                    .map(|i| {
                        let ff = f0 + (f1 - f0) * i as f64 / 100.0;
                        (ff * 1e12, 1.0 / clamp::rate(bond, ff, &p, kt))
                    })
                    .collect(),
            ));
        }
    }
    if let ModelResult::Fitted(f) = &r.clamp.two_state {
        let p: Vec<f64> = f.parameters.iter().map(|e| e.value).collect();
        s.push(series(
            format!("two_state (AIC {:.1})", f.aic),
            PALETTE[3],
            false,
            (0..=100)
                .map(|i| {
                    let ff = f0 + (f1 - f0) * i as f64 / 100.0;
                    (ff * 1e12, two_state::mean_lifetime(ff, &p, kt))
                })
                .collect(),
        ));
    }
    Some(Panel {
        x_label: "clamp force [pN]".into(),
        y_label: "mean lifetime [s]".into(),
        series: s,
    })
}

fn adhesion_panel(r: &Report) -> Option<Panel> {
    let bins = &r.adhesion.bins;
    if bins.is_empty() {
        return None;
    }
    let mut s = vec![
        series(
            "adhesion frequency",
            PALETTE[0],
            false,
            bins.iter()
                .map(|b| (b.contact_duration, b.frequency))
                .collect(),
        ),
        series(
            "Wilson 95 %",
            GREY,
            true,
            bins.iter()
                .map(|b| (b.contact_duration, b.ci95[0]))
                .collect(),
        ),
        series(
            "",
            GREY,
            true,
            bins.iter()
                .map(|b| (b.contact_duration, b.ci95[1]))
                .collect(),
        ),
    ];
    if let Some(f) = r.adhesion.fit.fit() {
        let area = r
            .adhesion
            .trials
            .iter()
            .map(|t| t.contact_area)
            .sum::<f64>()
            / r.adhesion.trials.len() as f64;
        let t1 = bins.iter().map(|b| b.contact_duration).fold(0.0, f64::max) * 1.1;
        s.push(series(
            format!(
                "fit at the mean area: m_k {:.3} 1/um^2, k_off {:.3} 1/s",
                f.value("m_k") * 1e-12,
                f.value("k_off")
            ),
            PALETTE[1],
            false,
            (0..=100)
                .map(|i| {
                    let t = t1 * i as f64 / 100.0;
                    (
                        t,
                        adhesion::probability(area, t, f.value("m_k"), f.value("k_off")),
                    )
                })
                .collect(),
        ));
    }
    Some(Panel {
        x_label: "contact duration [s]".into(),
        y_label: "adhesion frequency".into(),
        series: s,
    })
}

/// The window scan: each clamp model's distances (nm) and, on a log scale
/// since they span decades, its rates against t_min; a model left out at a
/// t_min has no point there.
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
    let points = |model: &str, param: &str, f: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
        scan.iter()
            .filter_map(|row| {
                row.models
                    .iter()
                    .find(|(m, _)| *m == model)
                    .and_then(|(_, fit)| match fit {
                        clamp::ScanFit::Fitted { parameters, .. } => parameters
                            .iter()
                            .find(|(p, _)| *p == param)
                            .map(|(_, v)| (row.min_lifetime, f(*v))),
                        clamp::ScanFit::LeftOut(_) => None,
                    })
            })
            .collect()
    };
    let mut distances = Vec::new();
    let mut rates = Vec::new();
    for (k, (model, param)) in names.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        if param.starts_with('x') {
            distances.push(series(
                format!("{model} {param}"),
                color,
                false,
                points(model, param, &|v| v * 1e9),
            ));
        } else {
            // A rate at its bound 0 has no logarithm: that t_min has no point.
            rates.push(series(
                format!("{model} {param}"),
                color,
                false,
                points(model, param, &|v| {
                    if v > 0.0 {
                        v.log10()
                    } else {
                        f64::NAN
                    }
                }),
            ));
        }
    }
    vec![
        Panel {
            x_label: "window's lower end t_min [s]".into(),
            y_label: "distance [nm]".into(),
            series: distances,
        },
        Panel {
            x_label: "window's lower end t_min [s]".into(),
            y_label: "log10 rate [log10(1/s)]".into(),
            series: rates,
        },
    ]
}

/// Every panel the report has data for, stacked, into `path` (.svg/.png).
pub fn draw(path: &Path, report: &Report) -> Result<()> {
    let panels: Vec<Panel> = [
        spectra(report),
        most_probable(report),
        lifetimes(report),
        adhesion_panel(report),
    ]
    .into_iter()
    .flatten()
    .chain(window_scan_panels(report))
    .collect();
    if panels.is_empty() {
        bail!("nothing to plot: no ruptures, clamps or cycles");
    }
    plot::draw(
        path,
        &format!(
            "kinetics from {} events, T = {} K",
            report.events, report.temperature
        ),
        &panels,
    )
}
