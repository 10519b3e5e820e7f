//! `bfp stiffness`: the linear spring constants at f = 0 (Eq. 29, Eq. 30,
//! Evans et al. 1995), the reference state and the scene's limits.

use anyhow::Result;
use clap::Args;

use super::{load, SceneArgs};
use crate::model::{Solver, StiffnessReport};
use crate::scene::{Params, CMH2O};
use crate::uncertainty::Propagation;

/// Arguments of `bfp stiffness`.
#[derive(Args)]
pub struct StiffnessArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
}

/// Prints the scene's stiffness report, as a table or JSON.
pub fn run(args: StiffnessArgs) -> Result<()> {
    let scene = args.scene;
    let (params, solver) = load(&scene)?;
    let report = report(&params, &solver)?;
    if scene.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_report(&report, &solver);
    }
    Ok(())
}

/// The stiffness report of `bfp stiffness` (its JSON is this, serialised):
/// the solver's, with k_eq29's calibration uncertainty where the scene
/// sets `*_sigma` keys.
pub fn report(params: &Params, solver: &Solver) -> Result<StiffnessReport> {
    let mut report = solver.stiffness_report()?;
    if let Some(p) = Propagation::new(solver, &params.sigmas, params.piezo_sign)? {
        p.fill_stiffness(&mut report);
    }
    Ok(report)
}

fn print_report(r: &StiffnessReport, solver: &Solver) {
    println!(
        "pressure            {:12.4} Pa = {:.4} cmH2O",
        r.pressure,
        r.pressure / CMH2O
    );
    println!("k Eq. 29 (exact)    {:12.6} pN/nm", r.k_eq29 * 1e3);
    println!(
        "k Eq. 30            {:12.6} pN/nm ({:+.3} % of Eq. 29)",
        r.k_eq30 * 1e3,
        100.0 * (r.k_eq30 / r.k_eq29 - 1.0)
    );
    println!(
        "k Evans et al. 1995 {:12.6} pN/nm ({:+.3} % of Eq. 29)",
        r.k_evans * 1e3,
        100.0 * (r.k_evans / r.k_eq29 - 1.0)
    );
    println!("tension sigma0      {:12.6} mN/m", r.tension * 1e3);
    println!("cell radius R0      {:12.6} um", r.cell_radius * 1e6);
    println!("projection Lp0      {:12.6} um", r.projection_length * 1e6);
    println!("extension D0        {:12.6} um", r.extension * 1e6);
    println!("area A0             {:12.6} um^2", r.area * 1e12);
    println!("volume V0           {:12.6} um^3", r.volume * 1e18);
    println!("linear range (1 %)  {:12.4} nm", r.linear_range * 1e9);
    if let Some(u) = r.k_eq29_uncertainty {
        println!(
            "k Eq. 29 sigma      {:12.6} pN/nm (1 sigma, {:.2} %, calibration)",
            u * 1e3,
            100.0 * u / r.k_eq29
        );
    }
    for (label, limit) in [
        ("force limit", solver.force_limit()),
        ("push limit", solver.push_limit()),
    ] {
        if let Some(limit) = limit {
            println!(
                "{label:<19} {:12.4} pN at dD = {:.4} nm ({:?})",
                limit.state.force * 1e12,
                limit.state.deflection * 1e9,
                limit.kind
            );
        }
    }
    if let (Some(f_star), Some(top)) = (r.adhesion_force_eq20, solver.force_maximum()) {
        if top.force != f_star {
            println!(
                "force maximum       {:12.4} pN at dD = {:.4} nm (the branch's own; f* of Eq. 20 is the force limit)",
                top.force * 1e12,
                top.deflection * 1e9
            );
        }
    }
    if let Some(end) = solver.pull_end() {
        println!(
            "largest deflection  {:12.4} nm (the branch ends there)",
            end * 1e9
        );
    }
}
