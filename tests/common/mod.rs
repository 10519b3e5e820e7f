//! Helpers shared by the integration tests, one copy each: a test file
//! takes them with `mod common;` (Cargo does not build this folder as a
//! test of its own). A helper only one file uses stays in that file.

// Each test crate compiles all of this and uses only part of it.
#![allow(dead_code)]

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use bfp_force::fit::Curve;
use bfp_force::kinetics::clamp::Lifetime;
use bfp_force::kinetics::{Fit, ModelResult};
use bfp_force::model::{Contact, SolveOptions, Solver};
use bfp_force::noise::Noise;
use bfp_force::scene::{ParamValue, Params};
use serde_json::Value;

// ------------------------------------------------ scratch dirs, the binary

/// `<temp>/bfp-<prefix>-<name>-<pid>`, created: the process id keeps
/// concurrent runs of the suite apart, the prefix one test file's from
/// another's.
pub fn scratch_dir(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bfp-{prefix}-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `bfp args` as built for this test run; its whole output.
pub fn run_bfp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_bfp"))
        .args(args)
        .output()
        .expect("bfp runs")
}

/// `bfp args`: its exit code (-1 if killed by a signal), stdout, stderr.
pub fn bfp(args: &[&str]) -> (i32, String, String) {
    let out = run_bfp(args);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `s` as JSON; a failure shows the text.
pub fn parse_json(s: &str) -> Value {
    serde_json::from_str(s).unwrap_or_else(|e| panic!("{e}: {s}"))
}

// ---------------------------------------------------- the reference cases

/// tests/data/reference-cases.json (from ../shared/reference).
pub fn reference_cases() -> Value {
    serde_json::from_str(include_str!("../data/reference-cases.json"))
        .expect("reference file parses")
}

/// A reference case's `params` object as a scene.
pub fn params_of(v: &Value) -> Params {
    let mut p = Params::default();
    let values = v.as_object().expect("params object").iter().map(|(k, v)| {
        let value = match v {
            Value::String(s) => ParamValue::String(s.clone()),
            Value::Number(n) => ParamValue::Double(n.as_f64().expect("number")),
            other => panic!("unexpected parameter value {other}"),
        };
        (k.as_str(), value)
    });
    p.set_many(values).expect("reference parameters are valid");
    p
}

/// Asserts `got` within `rel` of the reference value `want` of `key`.
pub fn close(name: &str, key: &str, got: f64, want: f64, rel: f64) {
    // Deflections at f = 0 are round-off around zero: compare absolutely
    // against the extension they are a difference of.
    let scale = if key == "deflection" && want.abs() < 1e-15 {
        1e-5
    } else {
        want.abs().max(1e-300)
    };
    let err = (got - want).abs() / scale;
    assert!(
        err <= rel,
        "{name}: {key} = {got:e}, reference {want:e}, relative error {err:e}"
    );
}

// ------------------------------------------------------------- kinetics

/// The fit of a model, or a panic with the reason it was left out.
pub fn fitted(r: &ModelResult) -> &Fit {
    match r {
        ModelResult::Fitted(f) => f,
        ModelResult::LeftOut { reason } => panic!("left out: {reason}"),
    }
}

/// `n` clamp lifetimes >= `t_min` at forces uniform on `lo..lo + span`
/// pN (`forces_pn` = (lo, span)) under rate k(F), by inverse transform and
/// rejection (a lifetime below the window is never seen).
pub fn clamp_lifetimes(
    seed: u64,
    n: usize,
    t_min: f64,
    forces_pn: (f64, f64),
    k: impl Fn(f64) -> f64,
) -> Vec<Lifetime> {
    let (lo, span) = forces_pn;
    let mut rng = Noise::new(seed);
    let mut out = Vec::new();
    while out.len() < n {
        let f = (lo + span * rng.uniform()) * 1e-12;
        let t = -rng.uniform().ln() / k(f);
        if t >= t_min {
            out.push(Lifetime {
                force: f,
                lifetime: t,
                min_lifetime: t_min,
            });
        }
    }
    out
}

/// One adhesion cycle: bond or none, contact duration, radius and area (SI).
pub struct AdhesionCycle {
    pub bond: bool,
    pub duration: f64,
    pub radius: f64,
    pub area: f64,
}

/// `n` adhesion cycles at the set durations 0.1, 0.25, 0.5, 1, 2, 5 s in
/// turn (each off by up to +-`jitter` relative, or exact: `None` draws
/// nothing for it), contact radius 0.75 um +-10 %, a bond with
/// probability `p(area, duration)`.
pub fn adhesion_cycles(
    rng: &mut Noise,
    n: usize,
    jitter: Option<f64>,
    p: impl Fn(f64, f64) -> f64,
) -> Vec<AdhesionCycle> {
    let durations = [0.1, 0.25, 0.5, 1.0, 2.0, 5.0];
    (0..n)
        .map(|i| {
            let set = durations[i % durations.len()];
            let duration = match jitter {
                Some(j) => set * (1.0 + j * (2.0 * rng.uniform() - 1.0)),
                None => set,
            };
            let radius = 0.75e-6 * (1.0 + 0.1 * (2.0 * rng.uniform() - 1.0));
            let area = PI * radius * radius;
            AdhesionCycle {
                bond: rng.uniform() < p(area, duration),
                duration,
                radius,
                area,
            }
        })
        .collect()
}

/// Golden-section maximum of a unimodal `f` on [a, b], to an interval
/// narrower than `tol` (written here, independent of the library's
/// optimisers).
pub fn golden_max(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> f64 {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > tol {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

// ------------------------------------------------ push curves (Fig. 4)

/// The paper's Fig. 4 scene: free contact, K_A = 500 mN/m (the geometry of
/// launch_config/push_cantilever.yaml).
pub fn fig4_scene() -> Params {
    Params {
        contact: Contact::Free,
        area_modulus: 0.5,
        ..Params::default()
    }
}

/// One synthetic approach on the Fig. 4 scene with a cantilever of
/// stiffness `k` in series, noise-free: from 120 nm before the contact
/// point `contact` to the piezo position where the push force reaches
/// `max_force`, every `step`, the deflection from the exact series solve.
pub fn truth_curve(
    name: &str,
    pressure: f64,
    k: f64,
    contact: f64,
    step: f64,
    max_force: f64,
) -> Curve {
    let params = Params {
        series_stiffness: k,
        pressure,
        ..fig4_scene()
    };
    let series = Solver::new(&params.model_scene(), pressure, SolveOptions::default()).unwrap();
    let cell = Solver::new(
        &Params {
            series_stiffness: 0.0,
            ..params.clone()
        }
        .model_scene(),
        pressure,
        SolveOptions::default(),
    )
    .unwrap();
    let end = cell.solve_force(-max_force).unwrap();
    let u_max = -end.deflection + max_force / k;
    let mut piezo = Vec::new();
    let mut deflection = Vec::new();
    let mut near = None;
    let n = ((120e-9 + u_max) / step) as usize;
    for i in 0..=n {
        let x = contact - 120e-9 + step * i as f64;
        let u = x - contact;
        // Within rounding of the contact point the exact solve has no
        // meridian to start from (X = -1e-22 m): that is the contact.
        let d = if u > 1e-15 {
            let s = series.solve_displacement(-u, near.as_ref()).unwrap();
            let d = -s.force / k;
            near = Some(s);
            d
        } else {
            0.0
        };
        piezo.push(x);
        deflection.push(d);
    }
    Curve {
        name: name.into(),
        pressure,
        piezo,
        deflection,
    }
}

/// The curves with Gaussian deflection noise of sd `sigma` added, one
/// stream from `seed` through the curves' samples in order.
pub fn noisy(curves: &[Curve], seed: u64, sigma: f64) -> Vec<Curve> {
    let mut noise = Noise::new(seed);
    curves
        .iter()
        .map(|c| Curve {
            deflection: c
                .deflection
                .iter()
                .map(|d| d + sigma * noise.gaussian())
                .collect(),
            ..c.clone()
        })
        .collect()
}

// ------------------------------------------------- event rows (bfp's JSON)

fn null_if_nan(v: f64) -> Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        Value::Null
    }
}

/// One event in the columns of `bfp analyze --events` (SI; null where
/// NaN): cycle `cycle` at t = cycle s, contact radius 0.5 um, no window
/// column (callers set `contact_radius` or add `min_lifetime` on the row).
pub fn event_json(
    cycle: usize,
    bond: bool,
    rupture: f64,
    rate: f64,
    clamp: f64,
    life: f64,
    contact: f64,
) -> Value {
    let n = null_if_nan;
    serde_json::json!({
        "stamp": cycle as f64, "cycle": cycle, "contact_start": cycle as f64 - 0.5,
        "contact_end": cycle as f64 - 0.5 + contact, "contact_duration": n(contact),
        "compressive_force": -20e-12, "compressive_force_error": 1e-15,
        "contact_radius": 0.5e-6, "bond": bond, "rupture_stamp": null,
        "rupture_force": n(rupture), "rupture_force_error": n(if rupture.is_finite() { 1e-15 } else { f64::NAN }),
        "loading_rate": n(rate), "loading_rate_error": null, "clamp_force": n(clamp),
        "clamp_force_error": null, "lifetime": n(life), "noise": 1e-12,
        "baseline": 0.0, "samples": 100, "invalid_samples": 0,
    })
}

/// Writes `rows` as `bfp analyze --events --json` does (a pretty array).
pub fn write_events_json(path: &Path, rows: &[Value]) {
    std::fs::write(path, serde_json::to_string_pretty(rows).unwrap()).unwrap();
}

// ------------------------------------- a session as the node records it

#[cfg(feature = "ros")]
pub mod session {
    use std::path::Path;

    use bfp_force::model::{SolveOptions, Solver};
    use bfp_force::noise::Noise;
    use bfp_force::ros::msgs::{ContactEvent, FluidPressure, Header, JointState, Time};
    use bfp_force::ros::pipeline::Pipeline;
    use bfp_force::ros::recording::{NodeRecording, Stream, TopicNames};
    use bfp_force::scene::Params;

    const PN: f64 = 1e-12;

    /// (bond, loading rate pN/s, rupture pN, clamp (pN, lifetime s))
    pub type Spec = (bool, f64, f64, Option<(f64, f64)>);

    /// Forces of a session at 1 kHz: 0.5 s of baseline, then per cycle an
    /// approach at 2000 pN/s to -20 pN, 0.2 s held, a retraction at the
    /// loading rate through 0 and, with a bond, on to the rupture (or to the
    /// clamp, held for the lifetime); 0.3 s of baseline after each.
    fn schedule(specs: &[Spec]) -> Vec<f64> {
        let dt = 1e-3;
        let mut f = vec![0.0; 500];
        for &(bond, rate, rupture, clamp) in specs {
            let mut k = 0.0;
            loop {
                let x = -2000.0 * (k + 0.5) * dt;
                if x <= -20.0 {
                    break;
                }
                f.push(x * PN);
                k += 1.0;
            }
            f.extend(std::iter::repeat_n(-20.0 * PN, 200));
            let mut k = 0.0;
            loop {
                let x = -20.0 + rate * (k + 0.5) * dt;
                k += 1.0;
                if x < 0.0 {
                    f.push(x * PN);
                    continue;
                }
                if !bond {
                    break;
                }
                if let Some((fc, life)) = clamp {
                    if x >= fc {
                        f.extend(std::iter::repeat_n(fc * PN, (life / dt) as usize));
                        break;
                    }
                }
                if x > rupture {
                    break;
                }
                f.push(x * PN);
            }
            f.extend(std::iter::repeat_n(0.0, 300));
        }
        f
    }

    fn topics() -> TopicNames {
        TopicNames {
            piezo: "/piezo/position".into(),
            pressure: "/pipette/pressure".into(),
            estimate: "/force/estimate".into(),
            wrench: "/force/wrench".into(),
            stiffness: "/stiffness".into(),
            diagnostics: "/diagnostics".into(),
            parameter_events: "/parameter_events".into(),
            node: "/bfp_force_node".into(),
            events: "/contact_events".into(),
        }
    }

    /// The session of `specs` (the model's own deflections, 1 nm of
    /// tracking noise, seed 0x5eed) through the node's pipeline, recorded
    /// at `path` as the node records it; the events the pipeline gave.
    pub fn record_session(path: &Path, params: &Params, specs: &[Spec]) -> Vec<ContactEvent> {
        let forces = schedule(specs);
        // Force -> the model's displacement, on a 0.25 pN grid (linear between).
        let solver = Solver::new(
            &params.model_scene(),
            params.pressure,
            SolveOptions::default(),
        )
        .unwrap();
        let grid: Vec<(f64, f64)> = (-100..=240)
            .map(|i| {
                let f = i as f64 * 0.25 * PN;
                (f, solver.solve_force(f).unwrap().displacement)
            })
            .collect();
        let x_of = |f: f64| {
            let i = grid.partition_point(|g| g.0 < f).clamp(1, grid.len() - 1);
            let (a, b) = (grid[i - 1], grid[i]);
            a.1 + (f - a.0) / (b.0 - a.0) * (b.1 - a.1)
        };
        let mut rng = Noise::new(0x5eed);
        let rec = NodeRecording::start(path, &topics(), params).unwrap();
        let mut pipeline = Pipeline::new(params).unwrap();
        let t0 = 1_700_000_000_000_000_000i64;
        let mut log = 1_000u64;
        let mut events = Vec::new();
        let pressure = FluidPressure {
            header: Header::new(Time::from_nanos(t0), "pipette"),
            fluid_pressure: params.pressure,
            variance: 0.0,
        };
        rec.record(Stream::Pressure, log, pressure.header.stamp, &pressure);
        pipeline.apply_pressure(&pressure);
        for (i, f) in forces.iter().enumerate() {
            let stamp = Time::from_nanos(t0 + i as i64 * 1_000_000);
            let msg = JointState {
                header: Header::new(stamp, "piezo"),
                name: vec!["piezo".into()],
                // 1 nm of tracking noise.
                position: vec![x_of(*f) + 1e-9 * rng.gaussian()],
                ..Default::default()
            };
            log += 1_000_000;
            rec.record(Stream::Piezo, log, stamp, &msg);
            let out = pipeline.on_piezo(&msg);
            rec.record(Stream::Estimate, log + 1, stamp, &out.estimate);
            if let Some(ev) = out.event {
                rec.record(Stream::Events, log + 2, stamp, &ev);
                events.push(ev);
            }
        }
        rec.finish().unwrap();
        events
    }
}
