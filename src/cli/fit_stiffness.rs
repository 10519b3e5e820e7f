//! `bfp fit-stiffness`: the cantilever's stiffness k and every curve's
//! contact point from push curves (CSV files or the node's MCAP
//! recordings), with k's 95 % interval; see docs/fit-stiffness.md.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use serde_json::json;

use crate::fit::{self, Curve, Fit, Perturbation};
use crate::scene::{Params, Reader};

#[derive(clap::Args, Clone, Debug)]
pub struct FitStiffnessArgs {
    /// CSV files (header with the columns curve,pressure,piezo,deflection, SI)
    /// or MCAP recordings of the node (.mcap)
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// The scene (ROS 2 params YAML): geometry, free contact, K_A; its
    /// series_stiffness is only a start value. Default for MCAP: the scene
    /// the node stored in the recording
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Print JSON (SI units)
    #[arg(long)]
    pub json: bool,
    /// Draw Fig. 4B (force k x deflection against the cell's compression,
    /// the model per pressure, residuals) into FILE.svg or FILE.png
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
    /// Cantilever length L (m), with --contact-distance: report k_tip = k (X/L)^3
    #[arg(long, value_name = "M", requires = "contact_distance")]
    pub beam_length: Option<f64>,
    /// Distance X of the contact from the cantilever's clamped base (m)
    #[arg(long, value_name = "M", requires = "beam_length")]
    pub contact_distance: Option<f64>,
    /// MCAP: the JointState entry of piezo/position with the cantilever
    /// deflection (default: the scene's deflection_joint, "deflection")
    #[arg(long, value_name = "NAME")]
    pub deflection_joint: Option<String>,
    /// An input's standard uncertainty, NAME=SIGMA (SI; repeatable, e.g.
    /// --sigma pipette_radius=0.05e-6; `pressure` an offset common to every
    /// suction, `length_scale` relative, common to the video's lengths): k
    /// refitted at +- sigma, the interval widened by it reported as
    /// series_stiffness_calibration_ci95. Also taken from the scene's
    /// `<NAME>_sigma` keys where it has them
    #[arg(long = "sigma", value_name = "NAME=SIGMA")]
    pub sigmas: Vec<String>,
    /// Relative force error of the cell's curve (a table of the exact model per suction)
    #[arg(long, default_value_t = 1e-9, value_name = "REL")]
    pub table_target: f64,
}

/// A curve the fit leaves out, and why.
struct LeftOut {
    curve: String,
    reason: String,
}

/// `bfp fit-stiffness`: the fit, its figure, and the table or JSON.
pub fn run(args: FitStiffnessArgs) -> Result<()> {
    let outcome = fit(&args)?;
    if let Some(path) = &args.plot {
        crate::plot::fit::draw(
            path,
            &outcome.result,
            &outcome.curves,
            &fit::cells_for(&outcome.curves, &outcome.cells),
        )?;
        eprintln!("bfp: wrote {}", path.display());
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&outcome.json()?)?);
    } else {
        print_fit(&outcome.result, outcome.k_tip, outcome.calibration.as_ref());
    }
    Ok(())
}

/// What `bfp fit-stiffness` found: the fit, k at the tip, the calibration
/// interval, the curves left out, and the curves and cells it was made of
/// (for the figure).
pub struct Outcome {
    pub result: Fit,
    pub k_tip: Option<f64>,
    pub calibration: Option<(Vec<fit::Sensitivity>, [f64; 2])>,
    left_out: Vec<LeftOut>,
    pub curves: Vec<Curve>,
    pub cells: Vec<fit::CellCurve>,
}

/// The fit of `bfp fit-stiffness` (`args.plot` and `args.json` aside:
/// [`run`] draws and prints).
pub fn fit(args: &FitStiffnessArgs) -> Result<Outcome> {
    if !(args.table_target.is_finite() && args.table_target > 0.0 && args.table_target < 1e-3) {
        bail!("--table-target {} must be in (0, 1e-3)", args.table_target);
    }
    let given = parse_sigmas(&args.sigmas)?;
    let mut params = match &args.params {
        Some(p) => Some(Params::load(p, Reader::Cli)?),
        None => None,
    };
    let several = args.inputs.len() > 1;
    let mut curves: Vec<Curve> = Vec::new();
    let mut left_out: Vec<LeftOut> = Vec::new();
    for path in &args.inputs {
        let prefix = if several {
            format!("{}:", path.display())
        } else {
            String::new()
        };
        let is_mcap = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("mcap"));
        let mut found = if is_mcap {
            read_mcap(
                path,
                &mut params,
                args.deflection_joint.as_deref(),
                &mut left_out,
            )?
        } else {
            read_csv(path)?
        };
        for c in &mut found {
            c.name = format!("{prefix}{}", c.name);
        }
        curves.extend(found);
    }
    let Some(params) = params else {
        bail!("no scene: give --params FILE (the cell's geometry, free contact, K_A)");
    };
    // A curve that never touches tells nothing of k: named and left out.
    let (touching, idle): (Vec<Curve>, Vec<Curve>) = curves.into_iter().partition(fit::touches);
    for c in idle {
        left_out.push(LeftOut {
            reason: format!(
                "never touches ({} samples, none clearly above the noise)",
                c.piezo.len()
            ),
            curve: c.name,
        });
    }
    for l in &left_out {
        eprintln!(
            "bfp fit-stiffness: curve {} {}; left out",
            l.curve, l.reason
        );
    }
    if touching.len() < 2 {
        bail!(
            "{} curve(s) with contact: k and the contact points need at least two",
            touching.len()
        );
    }
    let curves = touching;
    // The scene's `*_sigma` keys, each replaced by a --sigma of the same input.
    let mut perturbations: Vec<Perturbation> = fit::scene_perturbations(&params)
        .into_iter()
        .filter(|p| !given.iter().any(|g| g.input == p.input))
        .collect();
    perturbations.extend(given);
    let pressures: Vec<f64> = curves.iter().map(|c| c.pressure).collect();
    let cells = fit::cell_curves(&params.model_scene(), &pressures, args.table_target)?;
    let problem = fit::Problem::new(&curves, fit::cells_for(&curves, &cells))?;
    let result = problem.fit(fit::FitOptions {
        start: (params.series_stiffness > 0.0).then_some(params.series_stiffness),
        scan: true,
    })?;
    let k_tip = match (args.beam_length, args.contact_distance) {
        (Some(l), Some(x)) => Some(fit::tip_stiffness(result.series_stiffness, l, x)?),
        _ => None,
    };
    let calibration = if perturbations.is_empty() {
        None
    } else {
        let s = fit::calibration(&params, &curves, &result, &perturbations, args.table_target)?;
        let ci = fit::calibration_interval(&result, &s);
        Some((s, ci))
    };
    Ok(Outcome {
        result,
        k_tip,
        calibration,
        left_out,
        curves,
        cells,
    })
}

impl Outcome {
    /// The JSON of `bfp fit-stiffness --json` (SI units).
    pub fn json(&self) -> Result<serde_json::Value> {
        let mut v = serde_json::to_value(&self.result)?;
        let o = v.as_object_mut().expect("a fit is an object");
        o.insert(
            "series_stiffness_ci95_method".into(),
            json!("profile likelihood"),
        );
        if let Some(k) = self.k_tip {
            o.insert("k_tip".into(), json!(k));
        }
        if let Some((s, ci)) = &self.calibration {
            o.insert("series_stiffness_calibration_ci95".into(), json!(ci));
            o.insert("calibration".into(), serde_json::to_value(s)?);
        }
        o.insert(
            "left_out".into(),
            json!(self
                .left_out
                .iter()
                .map(|l| json!({"curve": l.curve, "reason": l.reason}))
                .collect::<Vec<_>>()),
        );
        Ok(v)
    }
}

fn print_fit(
    fit: &Fit,
    k_tip: Option<f64>,
    calibration: Option<&(Vec<fit::Sensitivity>, [f64; 2])>,
) {
    let pn = |k: f64| k * 1e3;
    println!(
        "series stiffness k   {:10.4} pN/nm   95 % interval [{:.4}, {:.4}] (profile likelihood; curvature [{:.4}, {:.4}])",
        pn(fit.series_stiffness),
        pn(fit.series_stiffness_ci95[0]),
        pn(fit.series_stiffness_ci95[1]),
        pn(fit.series_stiffness_ci95_curvature[0]),
        pn(fit.series_stiffness_ci95_curvature[1]),
    );
    if let Some((s, ci)) = calibration {
        println!(
            "with the inputs' uncertainty        [{:.4}, {:.4}] pN/nm",
            pn(ci[0]),
            pn(ci[1])
        );
        for x in s {
            println!(
                "  {:<20} +- {:.3e}: k {:.4} .. {:.4} pN/nm",
                x.input,
                x.sigma,
                pn(x.series_stiffness_minus),
                pn(x.series_stiffness_plus)
            );
        }
    }
    if let Some(k) = k_tip {
        println!("k at the tip          {:10.4} pN/nm", pn(k));
    }
    println!(
        "{} curves, {} points, rms residual {:.3} nm, {} iterations",
        fit.curves.len(),
        fit.points,
        fit.rms * 1e9,
        fit.iterations
    );
    println!(
        "{:<24} {:>12} {:>16} {:>8} {:>8} {:>10}",
        "curve", "pressure Pa", "contact um", "points", "contact", "rms nm"
    );
    for c in &fit.curves {
        println!(
            "{:<24} {:>12.3} {:>16.6} {:>8} {:>8} {:>10.3}",
            c.curve,
            c.pressure,
            c.piezo_contact * 1e6,
            c.points,
            c.contact_points,
            c.rms * 1e9
        );
    }
}

fn parse_sigmas(items: &[String]) -> Result<Vec<Perturbation>> {
    items
        .iter()
        .map(|s| {
            let (name, value) = s
                .split_once('=')
                .with_context(|| format!("--sigma {s:?}: expected NAME=SIGMA"))?;
            let sigma: f64 = value
                .trim()
                .parse()
                .with_context(|| format!("--sigma {s:?}: {value:?} is not a number"))?;
            if !(sigma.is_finite() && sigma >= 0.0) {
                bail!("--sigma {s:?}: sigma must be finite and >= 0");
            }
            Ok(Perturbation {
                input: name.trim().to_string(),
                sigma,
            })
        })
        .collect()
}

/// The columns a CSV must have.
const COLUMNS: [&str; 4] = ["curve", "pressure", "piezo", "deflection"];
/// Largest relative spread of the suction within one curve: beyond it the
/// curve is no push at one pressure.
const PRESSURE_SPREAD: f64 = 0.02;

/// A CSV of samples: a header naming (at least) curve, pressure, piezo and
/// deflection in any order; rows of any curve in any order; blank lines
/// and lines starting with '#' skipped.
pub fn read_csv(path: &Path) -> Result<Vec<Curve>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    parse_csv(&text).with_context(|| path.display().to_string())
}

/// [`read_csv`] on text.
pub fn parse_csv(text: &str) -> Result<Vec<Curve>> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((_, header)) = lines.next() else {
        bail!("empty: a header line curve,pressure,piezo,deflection is required");
    };
    let names: Vec<&str> = header.split(',').map(|s| s.trim()).collect();
    let mut at = [0usize; 4];
    for (slot, col) in at.iter_mut().zip(COLUMNS) {
        *slot = names.iter().position(|n| *n == col).with_context(|| {
            format!(
                "no column {col:?} in the header {header:?} (need curve,pressure,piezo,deflection)"
            )
        })?;
    }
    // Curves in order of first appearance.
    let mut order: Vec<String> = Vec::new();
    // Per curve: suction, piezo and deflection columns.
    type Columns = (Vec<f64>, Vec<f64>, Vec<f64>);
    let mut rows: BTreeMap<String, Columns> = BTreeMap::new();
    for (i, line) in lines {
        let cells: Vec<&str> = line.split(',').map(|s| s.trim()).collect();
        if cells.len() != names.len() {
            bail!(
                "line {}: {} fields, the header has {}",
                i + 1,
                cells.len(),
                names.len()
            );
        }
        let number = |j: usize| -> Result<f64> {
            let v: f64 = cells[at[j]].parse().with_context(|| {
                format!(
                    "line {}: {} {:?} is not a number",
                    i + 1,
                    COLUMNS[j],
                    cells[at[j]]
                )
            })?;
            if !v.is_finite() {
                bail!("line {}: {} is {v}", i + 1, COLUMNS[j]);
            }
            Ok(v)
        };
        let (pressure, piezo, deflection) = (number(1)?, number(2)?, number(3)?);
        let name = cells[at[0]].to_string();
        if name.is_empty() {
            bail!("line {}: empty curve name", i + 1);
        }
        let entry = rows.entry(name.clone()).or_insert_with(|| {
            order.push(name.clone());
            Default::default()
        });
        entry.0.push(pressure);
        entry.1.push(piezo);
        entry.2.push(deflection);
    }
    if order.is_empty() {
        bail!("no samples after the header");
    }
    order
        .into_iter()
        .map(|name| {
            let (p, piezo, deflection) = rows.remove(&name).expect("listed");
            Ok(Curve {
                pressure: curve_pressure(&name, &p)?,
                name,
                piezo,
                deflection,
            })
        })
        .collect()
}

/// One suction for a curve: the mean of its samples', which must agree
/// within [`PRESSURE_SPREAD`].
fn curve_pressure(name: &str, p: &[f64]) -> Result<f64> {
    let mean = mean_of(p);
    let (lo, hi) = p
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if !(mean > 0.0) {
        bail!("curve {name}: suction {mean} Pa must be > 0");
    }
    if hi - lo > PRESSURE_SPREAD * mean {
        bail!(
            "curve {name}: the suction goes from {lo} to {hi} Pa within the curve (more than {} %); give each pressure its own curve",
            PRESSURE_SPREAD * 100.0
        );
    }
    Ok(mean)
}

/// The mean, exactly the value itself when all are equal (a sum's rounding
/// would give each curve of one suction a cell curve of its own).
fn mean_of(p: &[f64]) -> f64 {
    if p.iter().all(|&x| x == p[0]) {
        p[0]
    } else {
        p.iter().sum::<f64>() / p.len() as f64
    }
}

/// How far (m) the piezo must come back from its furthest point before a
/// turn counts: a new curve begins where the piezo, having retracted,
/// advances by more than this from its lowest point.
pub const REVERSAL: f64 = 2e-9;

/// One sample of a recording: piezo (towards the cantilever), deflection, suction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordedSample {
    pub piezo: f64,
    pub deflection: f64,
    pub pressure: f64,
}

/// Splits a recording's samples (in time order) into approach curves: a
/// curve is the samples while the piezo advances towards the cantilever;
/// it ends where the piezo turns back by more than [`REVERSAL`] (the
/// retraction is not fitted), and a new one begins where it advances again
/// by more than that, or where the suction steps by more than 2 % within
/// an approach.
pub fn split_approaches(samples: &[RecordedSample]) -> Vec<Curve> {
    let mut curves: Vec<Curve> = Vec::new();
    let mut current: Option<(Curve, Vec<f64>)> = None;
    let mut approaching = true;
    let mut extreme = samples.first().map(|s| s.piezo).unwrap_or(0.0);
    let close = |current: &mut Option<(Curve, Vec<f64>)>, curves: &mut Vec<Curve>| {
        if let Some((mut c, p)) = current.take() {
            c.pressure = mean_of(&p);
            curves.push(c);
        }
    };
    for s in samples {
        if approaching {
            if s.piezo > extreme {
                extreme = s.piezo;
            } else if s.piezo < extreme - REVERSAL {
                approaching = false;
                extreme = s.piezo;
                close(&mut current, &mut curves);
                continue;
            }
        } else {
            if s.piezo < extreme {
                extreme = s.piezo;
            }
            if s.piezo > extreme + REVERSAL {
                approaching = true;
                extreme = s.piezo;
            } else {
                continue;
            }
        }
        let stepped = current
            .as_ref()
            .is_some_and(|(_, p)| (s.pressure - p[0]).abs() > PRESSURE_SPREAD * p[0]);
        if stepped {
            close(&mut current, &mut curves);
        }
        let (c, p) = current.get_or_insert_with(|| {
            (
                Curve {
                    name: String::new(),
                    pressure: 0.0,
                    piezo: Vec::new(),
                    deflection: Vec::new(),
                },
                Vec::new(),
            )
        });
        c.piezo.push(s.piezo);
        c.deflection.push(s.deflection);
        p.push(s.pressure);
    }
    close(&mut current, &mut curves);
    for (i, c) in curves.iter_mut().enumerate() {
        c.name = format!("approach {}", i + 1);
    }
    curves
}

#[cfg(feature = "ros")]
fn read_mcap(
    path: &Path,
    params: &mut Option<Params>,
    deflection_joint: Option<&str>,
    left_out: &mut Vec<LeftOut>,
) -> Result<Vec<Curve>> {
    use crate::record::Bag;
    use crate::ros::msgs::{from_cdr, FluidPressure, JointState, RosMessage};

    let bag = Bag::read(path)?;
    if params.is_none() {
        *params = Some(crate::tools::analyze::scene_params(&bag, None)?);
    }
    let scene = params.as_ref().expect("set above");
    let deflection_joint = deflection_joint.unwrap_or(&scene.deflection_joint);
    let matches =
        |topic: &str, suffix: &str| topic == suffix || topic.ends_with(&format!("/{suffix}"));
    // Ordered by the header stamps (the time of measurement): a reliable
    // reader can receive a writer's first samples late, and a curve is an
    // order in time. Ties put the pressure first (the fake instrument stamps a
    // suction step with the next sample's stamp).
    enum Event {
        Pressure(f64),
        Sample(f64, f64),
    }
    let mut events: Vec<(i64, u8, Event)> = Vec::new();
    let mut saw_joint = false;
    let stamp = |t: crate::ros::msgs::Time| i64::from(t.sec) * 1_000_000_000 + i64::from(t.nanosec);
    for m in &bag.messages {
        let piezo_topic = matches(&m.topic, "piezo/position");
        if !piezo_topic && !matches(&m.topic, "pipette/pressure") {
            continue;
        }
        if !piezo_topic && m.type_name == FluidPressure::TYPE_NAME {
            let p: FluidPressure = from_cdr(&m.data).with_context(|| {
                format!("{}: a pressure message does not decode", path.display())
            })?;
            events.push((
                stamp(p.header.stamp),
                0,
                Event::Pressure(p.fluid_pressure - scene.pressure_offset),
            ));
            continue;
        }
        if m.type_name != JointState::TYPE_NAME || !piezo_topic {
            bail!(
                "{}: topic {} has type {:?}, expected {}",
                path.display(),
                m.topic,
                m.type_name,
                if piezo_topic {
                    JointState::TYPE_NAME
                } else {
                    FluidPressure::TYPE_NAME
                }
            );
        }
        let j: JointState = from_cdr(&m.data)
            .with_context(|| format!("{}: a JointState does not decode", path.display()))?;
        let piezo_at = if scene.piezo_joint.is_empty() {
            (!j.position.is_empty()).then_some(0)
        } else {
            j.name.iter().position(|n| *n == scene.piezo_joint)
        };
        let deflection_at = j.name.iter().position(|n| n == deflection_joint);
        let (Some(pi), Some(di)) = (piezo_at, deflection_at) else {
            continue;
        };
        let (Some(&x), Some(&d)) = (j.position.get(pi), j.position.get(di)) else {
            continue;
        };
        saw_joint = true;
        events.push((stamp(j.header.stamp), 1, Event::Sample(x, d)));
    }
    events.sort_by_key(|e| (e.0, e.1));
    let mut pressure: Option<f64> = None;
    let mut samples = Vec::new();
    let mut before_pressure = 0usize;
    for (_, _, e) in events {
        match e {
            // Rejected as the node rejects it: no suction to fit at.
            Event::Pressure(dp) => {
                if dp.is_finite() && dp > 0.0 {
                    pressure = Some(dp);
                }
            }
            // As the node skips it: a NaN sample is no sample.
            Event::Sample(x, d) if x.is_finite() && d.is_finite() => {
                let Some(p) = pressure else {
                    before_pressure += 1;
                    continue;
                };
                samples.push(RecordedSample {
                    // The node's displacement is piezo_sign (x - piezo_zero),
                    // < 0 pushing: the piezo towards the cantilever is its
                    // negative (any origin will do, the contact point absorbs it).
                    piezo: -scene.piezo_sign * x,
                    deflection: d,
                    pressure: p,
                });
            }
            Event::Sample(..) => {}
        }
    }
    if !saw_joint {
        bail!(
            "{}: no piezo/position JointState has a {deflection_joint:?} entry beside the piezo's (set deflection_joint or --deflection-joint)",
            path.display()
        );
    }
    if before_pressure > 0 {
        eprintln!(
            "bfp fit-stiffness: {}: {before_pressure} samples before the first pressure message skipped",
            path.display()
        );
    }
    let mut curves = split_approaches(&samples);
    // A turn's fragment is no curve.
    curves.retain(|c| {
        if c.piezo.len() < 10 {
            left_out.push(LeftOut {
                curve: c.name.clone(),
                reason: format!("has only {} approach samples", c.piezo.len()),
            });
            false
        } else {
            true
        }
    });
    Ok(curves)
}

#[cfg(not(feature = "ros"))]
fn read_mcap(
    path: &Path,
    _params: &mut Option<Params>,
    _deflection_joint: Option<&str>,
    _left_out: &mut Vec<LeftOut>,
) -> Result<Vec<Curve>> {
    bail!(
        "{}: MCAP input needs bfp built with the ros feature",
        path.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_columns_in_any_order_and_curves_interleaved() {
        let text = "# a comment\ndeflection, piezo ,curve,pressure\n0,1e-7,b,200\n0,2e-7,a,100\n1e-9,3e-7,b,200\n\n2e-9,4e-7,a,100\n";
        let curves = parse_csv(text).unwrap();
        assert_eq!(curves.len(), 2);
        assert_eq!(curves[0].name, "b");
        assert_eq!(curves[0].piezo, vec![1e-7, 3e-7]);
        assert_eq!(curves[1].deflection, vec![0.0, 2e-9]);
        assert_eq!(curves[1].pressure, 100.0);
    }

    #[test]
    fn csv_errors_name_the_line_and_column() {
        let e = parse_csv("curve,pressure,piezo\na,1,2\n").unwrap_err();
        assert!(
            format!("{e:#}").contains("no column \"deflection\""),
            "{e:#}"
        );
        let e = parse_csv("curve,pressure,piezo,deflection\na,1,2,NaN\n").unwrap_err();
        assert!(
            format!("{e:#}").contains("line 2: deflection is NaN"),
            "{e:#}"
        );
        let e = parse_csv("curve,pressure,piezo,deflection\na,1,2,x\n").unwrap_err();
        assert!(
            format!("{e:#}").contains("line 2: deflection \"x\""),
            "{e:#}"
        );
        let e = parse_csv("curve,pressure,piezo,deflection\na,100,2,0\na,150,3,0\n").unwrap_err();
        assert!(format!("{e:#}").contains("own curve"), "{e:#}");
    }

    #[test]
    fn approaches_split_at_reversals_and_pressure_steps() {
        let mut s = Vec::new();
        let mut push = |x: f64, p: f64| {
            s.push(RecordedSample {
                piezo: x,
                deflection: 0.0,
                pressure: p,
            })
        };
        // Approach, retract, rest, approach at a new pressure, then a
        // pressure step in the middle of an approach.
        for i in 0..=100 {
            push(i as f64 * 1e-9, 100.0);
        }
        for i in (0..100).rev() {
            push(i as f64 * 1e-9, 100.0);
        }
        for _ in 0..20 {
            push(0.0, 200.0);
        }
        for i in 1..=100 {
            push(i as f64 * 1e-9, if i < 50 { 200.0 } else { 300.0 });
        }
        let curves = split_approaches(&s);
        assert_eq!(
            curves.len(),
            3,
            "{:?}",
            curves.iter().map(|c| c.piezo.len()).collect::<Vec<_>>()
        );
        // The first approach: 0..100 nm and the 2 nm of the turn.
        assert_eq!(curves[0].piezo.len(), 101 + 2);
        assert_eq!(curves[0].pressure, 100.0);
        assert_eq!(curves[1].pressure, 200.0);
        assert_eq!(curves[2].pressure, 300.0);
        assert_eq!(curves[2].piezo.len(), 51);
    }
}
