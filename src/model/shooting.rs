//! The point-and-shoot wrapper: Newton on the unknowns x = (R, l, p) until the
//! meridian meets the pipette, the area condition holds and the target is hit.
//!
//! R is the curvature radius (Eq. 12), l the arc length of the free meridian
//! from the contact edge to the pipette (the paper's L - Rc), and p one
//! contact parameter chosen so that every contact kind is regular where it
//! matters:
//! - fixed contact: p = psi_c, so the branch runs through psi_c = 90 deg and
//!   past the force maximum without arcsin's two-valuedness;
//! - free contact: p = Rc^2 (psi_c = 0), linear in f by Eq. 15, so f = 0 (a
//!   point contact) is an ordinary point;
//! - free contact with adhesion: p = Rc, psi_c from Young-Dupre (Eq. 18).
//!
//! The force then follows from Eq. 11 at the contact edge:
//! c = Rc sin(psi_c) - Rc^2 / R, f = 2 pi sigma c. All quantities are in the
//! units of [`super::shape`].

use std::f64::consts::PI;

use nalgebra::{Matrix3, Vector3};

use super::dopri5::{integrate, Mesh, Tolerance};
use super::shape::{tension, Meridian, ShapeEquation};

/// How the contact edge is set (see the module doc for p).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactLaw {
    Fixed { contact_radius: f64 },
    Free,
    /// gamma in units of dp R0.
    Adhesion { adhesion_energy: f64 },
}

/// The area condition that closes the problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AreaLaw {
    /// A = A0.
    Constant,
    /// Eq. 16: A = A_ref (1 + sigma / K_A); `compliance` = dp R0 / K_A.
    Stretch { reference_area: f64, compliance: f64 },
}

/// The scene's shape problem without its target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeProblem {
    pub pipette_radius: f64,
    pub area: f64,
    pub volume: f64,
    pub contact: ContactLaw,
    pub area_law: AreaLaw,
}

/// The third condition, besides rho(L) = Rp and the area law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    Force(f64),
    /// D itself (not the deflection).
    Extension(f64),
    /// Series transducer: (D - D0) + f * compliance = displacement.
    Displacement {
        zero_extension: f64,
        displacement: f64,
        compliance: f64,
    },
    /// p itself: a contact radius (free contact: p = Rc^2; adhesion: p = Rc).
    ContactParameter(f64),
    /// Adhesion: Rc = R sin(psi_c) / 2, the smallest contact radius Eq. 19
    /// allows (Eq. 21), where f reaches f* (Eq. 20).
    UnbindingBound,
}

/// One shot: the meridian for x and everything derived from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shot {
    pub x: [f64; 3],
    pub contact_radius: f64,
    pub contact_angle: f64,
    pub c: f64,
    pub tension: f64,
    pub force: f64,
    pub end: Meridian,
    pub extension: f64,
    pub projection_length: f64,
    pub area: f64,
    pub volume: f64,
}

/// A converged solution with its local tangent.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    pub shot: Shot,
    /// df/dD along the solution family at this point (units dp R0).
    pub stiffness: f64,
    /// Unit tangent of the solution family in x, oriented so that D grows.
    pub tangent: [f64; 3],
    /// dD along that tangent (> 0).
    pub extension_rate: f64,
    /// The step mesh the final iterations used.
    pub mesh: Vec<f64>,
    pub iterations: usize,
    pub evaluations: usize,
}

/// Why a shooting solve failed.
#[derive(Debug, Clone, PartialEq)]
pub enum ShootError {
    /// The starting point itself has no meridian.
    BadGuess,
    NoConvergence { iterations: usize, residual: f64 },
    Singular { iterations: usize, residual: f64 },
}

impl ShapeProblem {
    /// Contact radius, contact angle and c = f / (2 pi sigma) for (R, p).
    pub fn boundary(&self, r: f64, p: f64) -> Option<(f64, f64, f64)> {
        if !(r > self.pipette_radius) || !p.is_finite() {
            return None;
        }
        let (rc, psi_c) = match self.contact {
            ContactLaw::Fixed { contact_radius } => (contact_radius, p),
            ContactLaw::Free => {
                if p < 0.0 {
                    return None;
                }
                (p.sqrt(), 0.0)
            }
            ContactLaw::Adhesion { adhesion_energy } => {
                if p < 0.0 {
                    return None;
                }
                // Eq. 18, Young-Dupre: gamma = sigma (1 - cos psi_c).
                let cos_psi = 1.0 - adhesion_energy / tension(r, self.pipette_radius);
                if cos_psi < -1.0 {
                    return None;
                }
                (p, cos_psi.acos())
            }
        };
        // Eq. 11 at the contact edge.
        let c = rc * psi_c.sin() - rc * rc / r;
        Some((rc, psi_c, c))
    }

    /// Integrates the meridian for x = (R, l, p).
    pub fn shoot(
        &self,
        x: [f64; 3],
        tol: Tolerance,
        mesh: Mesh<'_>,
        evaluations: &mut usize,
    ) -> Option<Shot> {
        let [r, ell, p] = x;
        let (rc, psi_c, c) = self.boundary(r, p)?;
        if !(ell > 0.0) {
            return None;
        }
        let eq = ShapeEquation {
            inv_curvature_radius: 1.0 / r,
            c,
        };
        let y0 = Meridian::new(rc, psi_c, 0.0, 0.0, 0.0);
        let (end, n) = integrate(|y| eq.rhs(y), y0, ell, tol, mesh).ok()?;
        *evaluations += n;
        let rp = self.pipette_radius;
        let sigma = tension(r, rp);
        // Eq. 2 solved for Lp with V = V0.
        let lp = (self.volume - end[3] + PI * rp.powi(3) / 3.0) / (PI * rp * rp);
        let area = PI * rc * rc + end[2] + 2.0 * PI * rp * lp;
        Some(Shot {
            x,
            contact_radius: rc,
            contact_angle: psi_c,
            c,
            tension: sigma,
            force: 2.0 * PI * sigma * c,
            end,
            extension: -end[4],
            projection_length: lp,
            area,
            volume: self.volume,
        })
    }

    /// The area the law asks for at this tension.
    fn area_required(&self, sigma: f64) -> f64 {
        match self.area_law {
            AreaLaw::Constant => self.area,
            AreaLaw::Stretch {
                reference_area,
                compliance,
            } => reference_area * (1.0 + sigma * compliance),
        }
    }

    /// The two conditions every solution meets: rho(L) = Rp, and the area law.
    fn closure(&self, s: &Shot) -> [f64; 2] {
        [
            s.end[0] - self.pipette_radius,
            (s.area - self.area_required(s.tension)) / self.area,
        ]
    }

    fn target_residual(&self, s: &Shot, target: Target) -> f64 {
        match target {
            Target::Force(f) => s.force - f,
            Target::Extension(d) => s.extension - d,
            Target::Displacement {
                zero_extension,
                displacement,
                compliance,
            } => s.extension - zero_extension + s.force * compliance - displacement,
            Target::ContactParameter(p) => s.x[2] - p,
            Target::UnbindingBound => {
                s.x[2] - 0.5 * s.x[0] * s.contact_angle.sin()
            }
        }
    }

    fn residual(&self, s: &Shot, target: Target) -> Vector3<f64> {
        let [a, b] = self.closure(s);
        Vector3::new(a, b, self.target_residual(s, target))
    }

    /// Newton from `guess` to the solution for `target`.
    pub fn solve(
        &self,
        target: Target,
        guess: [f64; 3],
        tol: Tolerance,
    ) -> Result<Solution, ShootError> {
        const FD_STEP: f64 = 1e-7;
        const MAX_ITER: usize = 60;
        let mut evaluations = 0usize;
        let mut mesh = Vec::new();
        let mut frozen = false;
        let mut x = guess;
        let mut shot = self
            .shoot(x, tol, Mesh::Adaptive(&mut mesh), &mut evaluations)
            .ok_or(ShootError::BadGuess)?;
        let mut r = self.residual(&shot, target);
        let mut last_norm = f64::INFINITY;
        let mut stalls = 0;
        for iteration in 1..=MAX_ITER {
            let (jac, perturbed) = self.jacobian(&shot, target, tol, &mesh, FD_STEP, &mut evaluations);
            let norm = r.amax();
            let Some(lu) = jac.lu().try_inverse() else {
                return Err(ShootError::Singular {
                    iterations: iteration,
                    residual: norm,
                });
            };
            let dx = -(lu * r);
            let step_size = dx.amax();
            if frozen && (step_size < 1e-14 || norm < 1e-15) {
                return Ok(self.finish(shot, jac, perturbed, mesh, iteration, evaluations));
            }
            if frozen && norm >= last_norm {
                stalls += 1;
                if stalls >= 3 && norm < 1e-11 {
                    return Ok(self.finish(shot, jac, perturbed, mesh, iteration, evaluations));
                }
            }
            last_norm = norm;
            // Damped step: halve until the shot exists and the residual drops.
            let mut lambda = 1.0;
            let mut accepted = None;
            for _ in 0..30 {
                let trial = [
                    x[0] + lambda * dx[0],
                    x[1] + lambda * dx[1],
                    x[2] + lambda * dx[2],
                ];
                let mut trial_mesh = Vec::new();
                let s = if frozen {
                    self.shoot(trial, tol, Mesh::Replay(&mesh), &mut evaluations)
                } else {
                    self.shoot(trial, tol, Mesh::Adaptive(&mut trial_mesh), &mut evaluations)
                };
                if let Some(s) = s {
                    let rt = self.residual(&s, target);
                    if rt.amax() < norm * (1.0 - 1e-4 * lambda) || (frozen && rt.amax() < 1e-12) || lambda < 1e-3 && rt.amax() < 2.0 * norm {
                        accepted = Some((trial, s, rt, trial_mesh));
                        break;
                    }
                }
                lambda *= 0.5;
            }
            let Some((xt, s, rt, tm)) = accepted else {
                return Err(ShootError::NoConvergence {
                    iterations: iteration,
                    residual: norm,
                });
            };
            x = xt;
            shot = s;
            r = rt;
            if !frozen {
                mesh = tm;
                if step_size < 1e-6 {
                    frozen = true;
                }
            }
        }
        Err(ShootError::NoConvergence {
            iterations: MAX_ITER,
            residual: r.amax(),
        })
    }

    /// Jacobian of the residual: R and p columns by forward differences on
    /// the frozen mesh, the l column from the right-hand side at the end.
    #[allow(clippy::too_many_arguments)]
    fn jacobian(
        &self,
        shot: &Shot,
        target: Target,
        tol: Tolerance,
        mesh: &[f64],
        step: f64,
        evaluations: &mut usize,
    ) -> (Matrix3<f64>, [Option<Shot>; 2]) {
        let base = self.residual(shot, target);
        let mut jac = Matrix3::zeros();
        let mut perturbed = [None, None];
        for (slot, col) in [0usize, 2].into_iter().enumerate() {
            let mut xp = shot.x;
            let h = step * (1.0 + xp[col].abs());
            xp[col] += h;
            let s = self.shoot(xp, tol, Mesh::Replay(mesh), evaluations).or_else(|| {
                xp[col] -= 2.0 * h;
                self.shoot(xp, tol, Mesh::Replay(mesh), evaluations)
            });
            if let Some(s) = s {
                let d = (self.residual(&s, target) - base) / (xp[col] - shot.x[col]);
                jac.set_column(col, &d);
                perturbed[slot] = Some(s);
            }
        }
        let (sin_psi, cos_psi) = shot.end[1].sin_cos();
        let rho = shot.end[0];
        let rp = self.pipette_radius;
        let d_area = 2.0 * PI * rho - 2.0 / rp * PI * rho * rho * sin_psi;
        let d_extension = sin_psi;
        let d_target = match target {
            Target::Extension(_) | Target::Displacement { .. } => d_extension,
            _ => 0.0,
        };
        jac.set_column(1, &Vector3::new(cos_psi, d_area / self.area, d_target));
        (jac, perturbed)
    }

    /// Tangent and local stiffness at the converged shot.
    fn finish(
        &self,
        shot: Shot,
        jac: Matrix3<f64>,
        perturbed: [Option<Shot>; 2],
        mesh: Vec<f64>,
        iterations: usize,
        evaluations: usize,
    ) -> Solution {
        // Gradients of f and D in x: R and p columns from the perturbed shots.
        let mut grad_f = Vector3::zeros();
        let mut grad_d = Vector3::zeros();
        for (slot, col) in [0usize, 2].into_iter().enumerate() {
            if let Some(s) = perturbed[slot] {
                let h = s.x[col] - shot.x[col];
                grad_f[col] = (s.force - shot.force) / h;
                grad_d[col] = (s.extension - shot.extension) / h;
            }
        }
        grad_d[1] = shot.end[1].sin();
        // The family's tangent is orthogonal to the gradients of both
        // closure conditions: their cross product.
        let g1: Vector3<f64> = jac.row(0).transpose();
        let g2: Vector3<f64> = jac.row(1).transpose();
        let mut t = g1.cross(&g2);
        let n = t.norm();
        if n > 0.0 {
            t /= n;
        }
        let mut dd = grad_d.dot(&t);
        if dd < 0.0 {
            t = -t;
            dd = -dd;
        }
        let df = grad_f.dot(&t);
        Solution {
            shot,
            stiffness: df / dd,
            tangent: [t[0], t[1], t[2]],
            extension_rate: dd,
            mesh,
            iterations,
            evaluations,
        }
    }
}
