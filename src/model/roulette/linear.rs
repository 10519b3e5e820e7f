//! The force linearized in the scene's inputs at fixed cell deflection, on
//! the quadrature: the implicit function theorem on its two equations.
//!
//! A state is a root x = (R, p) of
//!
//! ```text
//! G(x; theta) = [ F(R, p; theta)               ]  = 0,
//!               [ D(R, p; theta) - D0(theta) - dD ]
//! ```
//!
//! F the area residual (the area condition, or Eq. 16 with K_A), D the
//! axial extension (Eq. 3), D0 the extension of the f = 0 sphere of the
//! same scene, dD the measured cell deflection. At fixed dD the force
//! f(x; theta) moves with an input theta by
//!
//! ```text
//! df/dtheta = f_theta - grad_x f . J^-1 G_theta = f_theta - w . G_theta,
//! J^T w = grad_x f,
//! ```
//!
//! J = dG/dx the 2x2 Jacobian the dual numbers carry (exact), f_theta and
//! G_theta central differences of the evaluation at the solved x with the
//! perturbed scene (no solve). Any smooth choice of which (R, p) is held
//! fixed gives the same total derivative, so each perturbed scene is seen
//! in the units that leave its meridian the solved one where some do: a
//! change of Rc0, Lp0, K_A or the pressure (without adhesion) in the
//! solver's units, the length scale in the perturbed scene's own (lengths
//! and R0 scale together). There only the closure moves (Lp from Eq. 2,
//! the areas of Eq. 1 and 16, f = 2 pi sigma c through the unit of force),
//! a few operations on the solved state's integrals. A change of Rp (but
//! with adhesion, where it moves the Young-Dupre angle through sigma) moves
//! only the meridian's end at the pipette: the integrals gain the piece
//! between the two ends, one Gauss-Kronrod panel. A change of a glued
//! contact's radius or of the adhesion's Young-Dupre angle moves the whole
//! meridian and costs one quadrature per side. The shooting's own
//! linearization ([`crate::model::LinearResponse`], the same theorem on its
//! three unknowns) is the independent check (tests/uncertainty.rs).

use super::dual::Dual;
use super::model::{Eval, Law, Model};
use super::{Roulette, RouletteState};
use crate::model::error::ModelError;
use crate::model::solver::ModelScene;

/// Another scene (or pressure) seen from a quadrature solver, for a
/// derivative in a scene input: the scene in the units its (R, p) are
/// held in, and its f = 0 extension. A derivative is the difference of two
/// of these ([`RouletteResponse::force_derivative`]).
#[derive(Clone, Debug)]
pub struct RoulettePerturbation {
    m: Model,
    /// The unit of length (m) the held (R, p) are in: the solver's R0, or
    /// the perturbed scene's own.
    length: f64,
    /// dp of the perturbed scene (Pa), its unit of pressure.
    pressure: f64,
    /// D0 of the perturbed scene (m).
    zero_extension: f64,
    /// Eq. 29 at its f = 0 state (N/m).
    k_eq29: f64,
    /// How much of an evaluation at the held (R, p) is done anew.
    reuse: Reuse,
}

/// What a perturbed scene shares with the solver's at the same (R, p).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Reuse {
    /// The meridian: only the closure is evaluated ([`Model::close`]).
    Meridian,
    /// The meridian but for its end at the pipette, the solver's at this
    /// Rp (in the held units): the integrals gain the piece between the
    /// ends ([`Model::eval_moved_pipette`]).
    Pipette(f64),
    /// Nothing: a quadrature.
    Nothing,
}

impl RoulettePerturbation {
    /// The suction pressure (Pa) of the perturbed scene.
    pub fn pressure(&self) -> f64 {
        self.pressure
    }

    /// k_eq29 of the perturbed scene (N/m).
    pub fn k_eq29(&self) -> f64 {
        self.k_eq29
    }

    /// Whether an evaluation at a state needs no full quadrature (the
    /// meridian does not move with this change, or only its end at the
    /// pipette does).
    pub fn closure_only(&self) -> bool {
        self.reuse != Reuse::Nothing
    }

    /// The same perturbation at another suction pressure, for a scene whose
    /// shape scales with dp ([`ModelScene::shape_scales_with_pressure`]):
    /// in model units nothing moves (without K_A and adhesion the series
    /// spring is all the pressure enters, and the closure ignores it), only
    /// the unit of force.
    pub fn at_pressure(&self, pressure: f64) -> RoulettePerturbation {
        RoulettePerturbation {
            pressure,
            k_eq29: self.k_eq29 * pressure / self.pressure,
            ..self.clone()
        }
    }
}

/// The meridian at one (R, p) depends on Rp, the contact law and the
/// tolerance only (c, a, b and the limits follow from them): where they
/// agree to rounding the solved integrals hold for the other model. A
/// relative difference of 1e-14 moves a central difference of step 1e-4
/// by 1e-10 of its value.
fn same_meridian(a: &Model, b: &Model) -> bool {
    same_edge(a, b) && near(a.rp, b.rp)
}

/// The same contact edge and meridian through it, wherever it ends: the
/// same law and tolerance; with adhesion the same Rp too (the Young-Dupre
/// angle depends on sigma, Eq. 12's tension, which depends on Rp).
fn same_edge(a: &Model, b: &Model) -> bool {
    let law = match (a.law, b.law) {
        (Law::Fixed { rc: x }, Law::Fixed { rc: y }) => near(x, y),
        (Law::Free, Law::Free) => true,
        (Law::Adhesion { gamma: x }, Law::Adhesion { gamma: y }) => near(x, y) && near(a.rp, b.rp),
        _ => false,
    };
    law && a.tol == b.tol
}

fn near(x: f64, y: f64) -> bool {
    (x - y).abs() <= 1e-14 * x.abs().max(y.abs())
}

/// The force at one solved state of the quadrature, linearized in the
/// scene's inputs at fixed cell deflection dD (see the module
/// documentation).
pub struct RouletteResponse<'a> {
    q: &'a Roulette,
    state: &'a RouletteState,
    /// The evaluation at the state, with its derivatives in (R, p).
    e: Option<Eval<Dual>>,
    /// The contact parameter p of the state (model units).
    p: f64,
    /// w with J^T w = grad_x f (N per model unit).
    weights: Option<[f64; 2]>,
}

impl Roulette {
    /// `scene` at `pressure` as a [`RoulettePerturbation`] of this solver
    /// (its f = 0 sphere solved, a few microseconds).
    pub fn perturbation(
        &self,
        scene: &ModelScene,
        pressure: f64,
    ) -> Result<RoulettePerturbation, ModelError> {
        let other = Roulette::with_tolerance(scene, pressure, self.m.tol)?;
        let tol = self.m.tol;
        // The solver's units first (every change but the length scale's
        // keeps Rp and Rc there), then the perturbed scene's own (the
        // length scale's), else the solver's: where only Rp moved, the
        // piece between the two pipette ends, else a quadrature per state.
        let ours = Model::new(scene, pressure, self.length, tol);
        let theirs = Model::new(scene, pressure, other.length, tol);
        let (m, length, reuse) = if same_meridian(&self.m, &ours) {
            (ours, self.length, Reuse::Meridian)
        } else if same_meridian(&self.m, &theirs) {
            (theirs, other.length, Reuse::Meridian)
        } else if same_edge(&self.m, &ours) {
            (ours, self.length, Reuse::Pipette(self.m.rp))
        } else {
            (ours, self.length, Reuse::Nothing)
        };
        Ok(RoulettePerturbation {
            m,
            length,
            pressure,
            zero_extension: other.zero.d * other.length,
            k_eq29: other.zero_force_geometry().k_eq29(),
            reuse,
        })
    }

    /// The linearization of the force at `state` (a state of this solver)
    /// in the scene's inputs, at fixed cell deflection: the solve's own
    /// evaluation where the state carries it, else one evaluation at its
    /// (R, p).
    pub fn linear_response<'a>(&'a self, state: &'a RouletteState) -> RouletteResponse<'a> {
        let l = self.length;
        let (e, p) = match state.warm.0 {
            Some(w) => (Some(w.pt.e), w.pt.p),
            None => {
                let p = match self.m.law {
                    Law::Fixed { .. } => state.contact_parameter,
                    Law::Free => (state.contact_parameter / l).powi(2),
                    Law::Adhesion { .. } => state.contact_parameter / l,
                };
                let r = state.curvature_radius / l;
                let e = self
                    .m
                    .eval(Dual::new(p, 0.0, 1.0), Dual::new(r, 1.0, 0.0))
                    .ok();
                (e, p)
            }
        };
        let weights = e.as_ref().and_then(|e| {
            // J = [[F_R, F_p], [D_R, D_p]], grad f = [f_R, f_p] (N).
            let (f, d) = (e.residual, e.d);
            let fu = self.force_unit();
            let (gr, gp) = (e.force.r * fu, e.force.p * fu);
            let det = f.r * d.p - d.r * f.p;
            let w = [(gr * d.p - gp * d.r) / det, (f.r * gp - f.p * gr) / det];
            (w[0].is_finite() && w[1].is_finite()).then_some(w)
        });
        RouletteResponse {
            q: self,
            state,
            e,
            p,
            weights,
        }
    }
}

impl RouletteResponse<'_> {
    /// df/dh (N per unit of h) at fixed dD, h the parameter of a change of
    /// the scene whose values at h = +step and -step are `plus` and
    /// `minus`. None where J is singular (where D turns along the branch)
    /// or a perturbed scene has no meridian at the state.
    pub fn force_derivative(
        &self,
        plus: &RoulettePerturbation,
        minus: &RoulettePerturbation,
        step: f64,
    ) -> Option<f64> {
        // D - D0 = 0 is the f = 0 state of every scene: the force there is
        // 0 whatever the inputs.
        if self.state.deflection == 0.0 {
            return Some(0.0);
        }
        let w = self.weights?;
        let (fp, gp) = self.residual(plus)?;
        let (fm, gm) = self.residual(minus)?;
        let dg = [gp[0] - gm[0], gp[1] - gm[1]];
        Some(((fp - fm) - w[0] * dg[0] - w[1] * dg[1]) / (2.0 * step))
    }

    /// The force (N) and G (in the solver's units: R0^2 and R0) of
    /// `pert`'s scene at this state's (R, p), held in `pert`'s units.
    fn residual(&self, pert: &RoulettePerturbation) -> Option<(f64, [f64; 2])> {
        let e = self.e.as_ref()?;
        let ev: Eval<f64> = match pert.reuse {
            Reuse::Meridian => pert.m.close(
                e.r.v,
                (e.rc.v, e.sin_c.v, e.cos_c.v, e.c.v),
                [e.s_free.v, e.d.v, e.a_free.v, e.v_free.v],
            ),
            Reuse::Pipette(rp) => {
                let base = e.map_value();
                pert.m.eval_moved_pipette(&base, rp, self.p).ok()?
            }
            Reuse::Nothing => pert.m.eval(self.p, e.r.v).ok()?,
        };
        let (l, lq) = (pert.length, self.q.length);
        let area = ev.residual * (l / lq).powi(2);
        let target = (ev.d * l - pert.zero_extension - self.state.deflection) / lq;
        Some((ev.force * pert.pressure * l * l, [area, target]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::geometry::Cell;
    use crate::model::Contact;

    /// The shortcuts (the closure alone, the piece between two pipette
    /// ends) against the full quadrature of the perturbed scene at the same
    /// (R, p): force and G equal to the quadrature's error, for each input
    /// a shortcut serves, on a glued and a free contact with K_A away from
    /// the reference pressure, and the choice of shortcut itself (which
    /// inputs move the meridian).
    #[test]
    fn shortcuts_equal_the_full_quadrature() {
        let cell = Cell {
            pipette_radius: 1.25e-6,
            cell_radius: 3e-6,
            contact_radius: 0.75e-6,
            projection_length: 4e-6,
        };
        let dp = 245.0;
        for (contact, x) in [(Contact::Fixed, 4e-7), (Contact::Free, -3e-7)] {
            let scene = ModelScene {
                cell,
                contact,
                reference_pressure: dp,
                area_modulus: 0.5,
                adhesion_energy: 0.0,
                series_stiffness: 0.0,
            };
            let q = Roulette::new(&scene, 2.0 * dp).unwrap();
            let state = q.solve_deflection(x).unwrap();
            let response = q.linear_response(&state);
            let lambda = 1.0 + 1e-4;
            let scaled = move |s: &mut ModelScene| {
                s.cell.pipette_radius *= lambda;
                s.cell.cell_radius *= lambda;
                s.cell.contact_radius *= lambda;
                s.cell.projection_length *= lambda;
            };
            type Change = Box<dyn Fn(&mut ModelScene, &mut f64)>;
            let changes: [(&str, Change, Reuse); 7] = [
                (
                    "Rp",
                    Box::new(|s, _| s.cell.pipette_radius *= 1.0 + 1e-4),
                    Reuse::Pipette(q.m.rp),
                ),
                (
                    "R0",
                    Box::new(|s, _| s.cell.cell_radius *= 1.0 + 1e-4),
                    Reuse::Meridian,
                ),
                (
                    "Rc0",
                    Box::new(|s, _| s.cell.contact_radius *= 1.0 + 1e-4),
                    match contact {
                        Contact::Fixed => Reuse::Nothing,
                        Contact::Free => Reuse::Meridian,
                    },
                ),
                (
                    "Lp0",
                    Box::new(|s, _| s.cell.projection_length *= 1.0 + 1e-4),
                    Reuse::Meridian,
                ),
                (
                    "K_A",
                    Box::new(|s, _| s.area_modulus *= 1.0 + 1e-4),
                    Reuse::Meridian,
                ),
                (
                    "pressure offset",
                    Box::new(|s, p| {
                        *p += 0.1;
                        s.reference_pressure += 0.1;
                    }),
                    Reuse::Meridian,
                ),
                (
                    "length scale",
                    Box::new(move |s, _| scaled(s)),
                    Reuse::Meridian,
                ),
            ];
            for (name, change, reuse) in changes {
                let (mut s, mut p) = (scene, 2.0 * dp);
                change(&mut s, &mut p);
                let pert = q.perturbation(&s, p).unwrap();
                assert_eq!(pert.reuse, reuse, "{contact:?} {name}");
                let full = RoulettePerturbation {
                    reuse: Reuse::Nothing,
                    ..pert.clone()
                };
                let (f, g) = response.residual(&pert).unwrap();
                let (f_full, g_full) = response.residual(&full).unwrap();
                let force_scale = state.force.abs();
                assert!(
                    (f - f_full).abs() <= 1e-11 * force_scale,
                    "{contact:?} {name}: force {f:e} against {f_full:e}"
                );
                for i in 0..2 {
                    assert!(
                        (g[i] - g_full[i]).abs() <= 1e-11,
                        "{contact:?} {name}: G[{i}] {:e} against {:e}",
                        g[i],
                        g_full[i]
                    );
                }
            }
        }
    }
}
