//! `bfp solve`: one state, for a force (solved exactly) or for a measured
//! deflection (through a tier, as the node answers it), with its bound.

use anyhow::{bail, Result};
use clap::Args;
use serde_json::json;

use serde_json::Value;

use super::{load, SceneArgs};
use crate::model::roulette::{Roulette, RouletteState};
use crate::model::{SolveOptions, Solver};
use crate::scene::{Params, Tier, CMH2O};
use crate::tiers::{Estimate, Estimator};
use crate::uncertainty::{Budget, MonteCarlo, Propagation};

/// Arguments of `bfp solve`.
#[derive(Args)]
pub struct SolveArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Axial force f in N (> 0 pulls)
    #[arg(
        long,
        conflicts_with = "deflection",
        required_unless_present = "deflection",
        allow_hyphen_values = true
    )]
    pub force: Option<f64>,
    /// Measured deflection in m: dD, or dD + f/k with a series transducer
    #[arg(long, allow_hyphen_values = true)]
    pub deflection: Option<f64>,
    /// Model tier for --deflection (default: the params file's `tier`);
    /// a --force is always solved exactly
    #[arg(long, value_name = "linear|table|exact|auto")]
    pub tier: Option<Tier>,
    /// Check the calibration uncertainty: N exact solves at --deflection
    /// with the inputs drawn from their *_sigma (independent normals)
    #[arg(long, value_name = "N", requires = "deflection")]
    pub monte_carlo: Option<usize>,
    /// Seed of the --monte-carlo draws
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// `bfp solve`: a force is solved exactly; a measured deflection goes
/// through the tier asked for (or the params file's), as the node would
/// answer it, with the tier's bound.
pub fn run(args: SolveArgs) -> Result<()> {
    let SolveArgs {
        scene,
        force,
        deflection,
        tier,
        monte_carlo,
        seed,
    } = args;
    let (params, solver) = load(&scene)?;
    let solution = solve(
        params,
        &solver,
        &Request {
            force,
            deflection,
            tier,
            monte_carlo: monte_carlo.map(|n| (n, seed)),
            tolerance: scene.tolerance,
        },
    )?;
    if scene.json {
        println!("{}", serde_json::to_string_pretty(&solution.json()?)?);
    } else {
        solution.print();
    }
    Ok(())
}

/// What `bfp solve` is asked: exactly one of a force and a measured
/// deflection, the tier for a deflection (None: the scene's `tier`),
/// `--monte-carlo N` with its seed, the integrator tolerance.
#[derive(Clone, Debug)]
pub struct Request {
    pub force: Option<f64>,
    pub deflection: Option<f64>,
    pub tier: Option<Tier>,
    pub monte_carlo: Option<(usize, u64)>,
    pub tolerance: f64,
}

/// What `bfp solve` found: printed as a table ([`Solution::print`]) or as
/// JSON ([`Solution::json`]); the Python package's `Scene.solve` returns
/// the same JSON.
pub struct Solution {
    state: Option<RouletteState>,
    estimate: Option<Estimate>,
    budget: Option<Budget>,
    note: Option<String>,
    mc: Option<MonteCarlo>,
    q: Roulette,
    pressure: f64,
    series: bool,
}

/// Solves a `bfp solve` request on the scene `params` at `solver`'s
/// pressure (made by [`super::load`] or [`super::at_pressure`]).
pub fn solve(mut params: Params, solver: &Solver, request: &Request) -> Result<Solution> {
    let Request {
        force,
        deflection,
        tier,
        monte_carlo,
        tolerance,
    } = *request;
    if monte_carlo.is_some() && !params.sigmas.any() {
        bail!("--monte-carlo draws the inputs from their *_sigma: the scene sets none");
    }
    let series = solver.scene().series_stiffness > 0.0;
    let q = crate::tiers::quadrature(
        solver.scene(),
        solver.pressure(),
        SolveOptions { tolerance },
    )?;
    let (state, estimate, budget) = match (force, deflection) {
        (Some(f), None) => {
            if matches!(tier, Some(Tier::Linear | Tier::Table)) {
                bail!("--tier linear and table answer a measured --deflection; a --force is solved exactly");
            }
            let s = q.solve_force(f)?;
            // The uncertainty of the force at this state's displacement
            // (the quadrature's linearization at the state, as the exact
            // tier takes it).
            let budget = match Propagation::for_quadrature(&q, &params.sigmas, params.piezo_sign)? {
                Some(p) => p.quadrature_budget(&q, &s),
                None => None,
            };
            (Some(s), None, budget)
        }
        (None, Some(x)) => {
            if let Some(t) = tier {
                params.tier = t;
            }
            let mut estimator =
                Estimator::with_options(&params, Default::default(), SolveOptions { tolerance })?;
            let e = estimator.estimate(x);
            if !e.valid {
                bail!("{}", e.message);
            }
            let state = (e.tier == Tier::Exact)
                .then(|| estimator.last_exact_state().cloned())
                .flatten();
            let budget = estimator.budget(&e);
            (state, Some(e), budget)
        }
        _ => bail!("give exactly one of --force and --deflection"),
    };
    let force_now = state
        .as_ref()
        .map(|s| s.force)
        .or(estimate.as_ref().map(|e| e.force))
        .unwrap_or(f64::NAN);
    let mut note: Option<String> = estimate
        .as_ref()
        .and_then(|e| e.uncertainty_note)
        .or_else(|| {
            let s = state.as_ref()?;
            let p = Propagation::for_quadrature(&q, &params.sigmas, params.piezo_sign).ok()??;
            p.near_limit(s.force, budget.as_ref()?.force_uncertainty)
        })
        .map(str::to_string);
    let mc = match (monte_carlo, deflection) {
        (Some((n, seed)), Some(x)) => {
            let mc = super::uncertainty::run_monte_carlo(
                &params,
                x,
                n,
                seed,
                SolveOptions { tolerance },
            );
            if let (Some(b), None) = (&budget, &note) {
                note = crate::uncertainty::disagreement(&mc, force_now, b.force_uncertainty);
            }
            Some(mc)
        }
        _ => None,
    };
    Ok(Solution {
        state,
        estimate,
        budget,
        note,
        mc,
        q,
        pressure: solver.pressure(),
        series,
    })
}

impl Solution {
    /// The JSON of `bfp solve --json` (SI units).
    pub fn json(&self) -> Result<Value> {
        let Solution {
            state,
            estimate,
            budget,
            note,
            mc,
            q,
            pressure,
            ..
        } = self;
        let mut v = match (state, estimate) {
            (Some(s), _) => serde_json::to_value(s)?,
            (None, Some(e)) => json!({
                "force": e.force,
                "deflection": e.deflection,
                "displacement": e.displacement,
                "curvature_radius": e.curvature_radius,
                "projection_length": e.projection_length,
                "tension": e.tension,
                "contact_radius": e.contact_radius,
                "stiffness": e.stiffness,
                "past_force_maximum": e.status == crate::tiers::Status::PastForceMaximum,
            }),
            (None, None) => unreachable!("a solve gives a state or an estimate"),
        };
        let (tier, bound, force_error, status) = match estimate {
            Some(e) => (e.tier, e.relative_error_bound(), e.error_bound, e.status),
            None => {
                let s = state.as_ref().expect("a force solve gives a state");
                let e = exact_bound(q, s);
                let rel = if s.force != 0.0 {
                    e / s.force.abs()
                } else {
                    f64::INFINITY
                };
                (Tier::Exact, rel, e, crate::tiers::Status::Ok)
            }
        };
        let o = v.as_object_mut().expect("an object");
        o.insert("pressure".into(), json!(pressure));
        o.insert("tier".into(), json!(tier));
        // serde_json writes a non-finite number as null: say so in words.
        o.insert(
            "error_bound".into(),
            if bound.is_finite() {
                json!(bound)
            } else {
                json!("inf")
            },
        );
        o.insert("force_error".into(), json!(force_error));
        o.insert("status".into(), json!(status));
        o.extend(super::uncertainty::json_fields(
            budget.as_ref(),
            note.as_deref(),
        ));
        if let Some(mc) = mc {
            if let Value::Object(m) = serde_json::to_value(mc)? {
                o.extend(m);
            }
        }
        Ok(v)
    }

    /// The table of `bfp solve` without `--json`.
    pub fn print(&self) {
        let Solution {
            state,
            estimate,
            budget,
            note,
            mc,
            q,
            pressure,
            series,
        } = self;
        match (state, estimate) {
            (Some(s), _) => print_state(s, *pressure, *series),
            (None, Some(e)) => print_estimate(e, *series),
            (None, None) => {}
        }
        let (tier, force_error) = match estimate {
            Some(e) => (e.tier, e.error_bound),
            None => {
                let s = state.as_ref().expect("a force solve gives a state");
                (Tier::Exact, exact_bound(q, s))
            }
        };
        println!(
            "tier                {:>12} (error bound {:.3e} pN)",
            tier.as_str(),
            force_error * 1e12
        );
        let force_now = state
            .as_ref()
            .map(|s| s.force)
            .or(estimate.as_ref().map(|e| e.force))
            .unwrap_or(f64::NAN);
        if let Some(b) = budget {
            println!(
                "calibration sigma_f {}",
                super::uncertainty::line(force_now, b, 1e12, "pN")
            );
        }
        if let Some(mc) = mc {
            println!(
                "Monte Carlo ({} draws) mean {:.4} pN, std {:.4} pN, 95 % in [{:.4}, {:.4}] pN; refused {}, no state {}",
                mc.mc_draws,
                mc.mc_mean * 1e12,
                mc.mc_std * 1e12,
                mc.mc_p2_5 * 1e12,
                mc.mc_p97_5 * 1e12,
                mc.mc_refused,
                mc.mc_no_state
            );
        }
        if let Some(note) = note {
            println!("{note}");
        }
    }
}

/// The exact tier's bound for a force solve: the one the estimator gives.
fn exact_bound(q: &Roulette, s: &RouletteState) -> f64 {
    q.error_bound(s, q.zero_force_geometry().k_eq29())
}

fn print_estimate(e: &Estimate, series: bool) {
    println!(
        "pressure            {:12.4} Pa = {:.4} cmH2O",
        e.pressure,
        e.pressure / CMH2O
    );
    println!("force               {:12.4} pN", e.force * 1e12);
    println!("deflection dD       {:12.4} nm", e.deflection * 1e9);
    if series {
        println!(
            "displacement X      {:12.4} nm (dD + f/k)",
            e.displacement * 1e9
        );
    }
    println!("stiffness df/dD     {:12.6} pN/nm", e.stiffness * 1e3);
    println!("curvature radius R  {:12.6} um", e.curvature_radius * 1e6);
    println!("projection Lp       {:12.6} um", e.projection_length * 1e6);
    println!("contact radius Rc   {:12.6} um", e.contact_radius * 1e6);
    println!("tension sigma       {:12.6} mN/m", e.tension * 1e3);
    if !e.message.is_empty() {
        println!("{}", e.message);
    }
}

fn print_state(s: &RouletteState, pressure: f64, series: bool) {
    println!(
        "pressure            {:12.4} Pa = {:.4} cmH2O",
        pressure,
        pressure / CMH2O
    );
    println!("force               {:12.4} pN", s.force * 1e12);
    println!("deflection dD       {:12.4} nm", s.deflection * 1e9);
    if series {
        println!(
            "displacement X      {:12.4} nm (dD + f/k)",
            s.displacement * 1e9
        );
    }
    println!(
        "extension D         {:12.6} um (D0 = {:.6} um)",
        s.extension * 1e6,
        s.extension_at_zero_force * 1e6
    );
    println!("stiffness df/dD     {:12.6} pN/nm", s.stiffness * 1e3);
    println!("curvature radius R  {:12.6} um", s.curvature_radius * 1e6);
    println!("contour length L    {:12.6} um", s.contour_length * 1e6);
    println!("projection Lp       {:12.6} um", s.projection_length * 1e6);
    println!("contact radius Rc   {:12.6} um", s.contact_radius * 1e6);
    println!(
        "contact angle psi_c {:12.6} deg",
        s.contact_angle.to_degrees()
    );
    println!("tension sigma       {:12.6} mN/m", s.tension * 1e3);
    println!("area A              {:12.6} um^2", s.area * 1e12);
    println!("volume V            {:12.6} um^3", s.volume * 1e18);
    if s.past_force_maximum {
        println!("past the force maximum: df/dD < 0");
    }
}
