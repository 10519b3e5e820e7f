//! `bfp curve`: a force-deflection curve of the scene with the linear springs
//! beside it, as a table, CSV, JSON or a figure.

use anyhow::Result;
use clap::Args;
use std::path::PathBuf;

use super::{load, SceneArgs};
use crate::curve::{self, CurvePoint, Sweep};
use crate::model::Solver;
use crate::plot;

/// Arguments of `bfp curve`.
#[derive(Args)]
pub struct CurveArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// First force of a force sweep (N)
    #[arg(long, requires = "to", allow_hyphen_values = true)]
    pub from: Option<f64>,
    /// Last force of a force sweep (N)
    #[arg(long, requires = "from", allow_hyphen_values = true)]
    pub to: Option<f64>,
    /// Sweep measured deflection from 0 to this value (m)
    #[arg(long, conflicts_with_all = ["from", "to"], allow_hyphen_values = true)]
    pub deflection_to: Option<f64>,
    /// Number of points
    #[arg(long, default_value_t = 50)]
    pub points: usize,
    /// Print CSV
    #[arg(long, conflicts_with = "json")]
    pub csv: bool,
    /// Draw force (and contact radius) against deflection into FILE.svg or FILE.png
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,
}

/// Sweeps the force (`--from`, `--to`), the measured deflection
/// (`--deflection-to`) or the scene's default range, and prints or draws it.
pub fn run(args: CurveArgs) -> Result<()> {
    let CurveArgs {
        scene,
        from,
        to,
        deflection_to,
        points,
        csv,
        plot,
    } = args;
    let (params, solver) = load(&scene)?;
    let rows = rows(&solver, from, to, deflection_to, points)?;
    if let Some(path) = &plot {
        plot::curve::draw(path, &params, &solver, &rows)?;
        eprintln!("bfp: wrote {}", path.display());
    }
    if scene.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else if csv {
        print_csv(&rows);
    } else if plot.is_none() {
        print_curve(&rows);
    }
    Ok(())
}

/// The rows of `bfp curve` (its JSON is these, serialised): a force sweep
/// `from`..`to` (N), a sweep of the measured deflection from 0 to
/// `deflection_to` (m), or, given neither, the scene's default sweep.
pub fn rows(
    solver: &Solver,
    from: Option<f64>,
    to: Option<f64>,
    deflection_to: Option<f64>,
    points: usize,
) -> Result<Vec<CurvePoint>> {
    let report = solver.stiffness_report()?;
    let sweep = match (from, to, deflection_to) {
        (Some(from), Some(to), None) => Sweep::Force { from, to },
        (None, None, Some(to)) => Sweep::Displacement { to },
        _ => curve::default_sweep(solver),
    };
    Ok(curve::sweep(solver, &report, sweep, points)?)
}

const CSV_HEADER: &str = "force,deflection,displacement,extension,curvature_radius,contour_length,projection_length,tension,contact_radius,contact_angle,stiffness,past_force_maximum,force_eq29,force_eq30,force_evans";

fn print_csv(rows: &[CurvePoint]) {
    println!("{CSV_HEADER}");
    for r in rows {
        let s = &r.state;
        println!(
            "{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{:e},{:e},{:e}",
            s.force,
            s.deflection,
            s.displacement,
            s.extension,
            s.curvature_radius,
            s.contour_length,
            s.projection_length,
            s.tension,
            s.contact_radius,
            s.contact_angle,
            s.stiffness,
            s.past_force_maximum,
            r.force_eq29,
            r.force_eq30,
            r.force_evans
        );
    }
}

fn print_curve(rows: &[CurvePoint]) {
    println!(
        "{:>12} {:>12} {:>12} {:>12} {:>12} {:>12} {:>12}",
        "dD [nm]", "f [pN]", "Eq29 [pN]", "Evans [pN]", "Rc [um]", "k [pN/nm]", "Lp [um]"
    );
    for r in rows {
        let s = &r.state;
        println!(
            "{:12.3} {:12.4} {:12.4} {:12.4} {:12.5} {:12.5} {:12.5}{}",
            s.deflection * 1e9,
            s.force * 1e12,
            r.force_eq29 * 1e12,
            r.force_evans * 1e12,
            s.contact_radius * 1e6,
            s.stiffness * 1e3,
            s.projection_length * 1e6,
            if s.past_force_maximum {
                "  past f_max"
            } else {
                ""
            }
        );
    }
}
