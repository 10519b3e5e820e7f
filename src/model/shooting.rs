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

use nalgebra::{Matrix3, SVector, Vector3};

use super::dopri5::{integrate, Mesh, Tolerance};
use super::shape::{start, tension, tension_slope, Meridian, ShapeEquation};

/// How the contact edge is set (see the module doc for p).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactLaw {
    Fixed {
        contact_radius: f64,
    },
    Free,
    /// gamma in units of dp R0.
    Adhesion {
        adhesion_energy: f64,
    },
}

/// The area condition that closes the problem.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AreaLaw {
    /// A = A0.
    Constant,
    /// Eq. 16: A = A_ref (1 + sigma / K_A); `compliance` = dp R0 / K_A.
    Stretch {
        reference_area: f64,
        compliance: f64,
    },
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
    /// Pseudo-arclength: (x - origin) . direction = length, a step along
    /// the family that passes every fold (in f, D or p alike).
    Arclength {
        origin: [f64; 3],
        direction: [f64; 3],
        length: f64,
    },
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

/// Gradients in x of the quantities the residuals are made of, at one shot.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Linearization {
    pub rho_end: Vector3<f64>,
    pub area: Vector3<f64>,
    pub force: Vector3<f64>,
    pub extension: Vector3<f64>,
    pub contact_angle: Vector3<f64>,
}

impl Shot {
    /// psi_p, unwrapped: the meridian's angle where it meets the pipette.
    /// A push turns it up to 180 deg, where the membrane lies flat on the
    /// pipette's front face (by Eq. 11 sin(psi_p) = Rp/R + c/Rp = 0 there;
    /// with psi_c = 0 that is exactly Rc = Rp, with a glued or adhesive
    /// contact it is not); past it the meridian would run behind the face.
    pub fn pipette_angle(&self) -> f64 {
        self.end[6]
    }

    /// (cos psi, sin psi) at the pipette end, renormalised.
    pub fn end_tangent(&self) -> (f64, f64) {
        let n = self.end[1].hypot(self.end[2]);
        (self.end[1] / n, self.end[2] / n)
    }
}

/// A converged solution with its local tangent.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    pub shot: Shot,
    /// At `shot`: reused as the Jacobian of the next, nearby solve.
    pub linearization: Linearization,
    /// df/dD along the solution family at this point (units dp R0).
    pub stiffness: f64,
    /// Unit tangent of the solution family in x, oriented so that D grows.
    pub tangent: [f64; 3],
    /// dD along that tangent (> 0).
    pub extension_rate: f64,
    /// The sign of dD along the family's own tangent, grad(rho_end) x
    /// grad(area) (a smooth field that never vanishes on a regular family):
    /// +1 or -1, constant along a branch and flipping exactly where D turns.
    /// It tells the branches of a deflection-controlled solve apart where
    /// no parameter (psi_c, Rc, f) is monotone.
    pub orientation: f64,
    /// The step mesh (fractions of l) the final iterations used, and the x
    /// it was adapted at.
    pub mesh: Vec<f64>,
    pub mesh_origin: [f64; 3],
    pub iterations: usize,
    pub evaluations: usize,
}

impl Solution {
    /// dD/dp along the family: continuous through every fold, zero where D
    /// itself turns (the end of a deflection-controlled branch).
    pub fn extension_per_parameter(&self) -> f64 {
        self.extension_rate / self.tangent[2]
    }

    /// The sign of the (R, l) Jacobian of the closure (rho(L) = Rp and the
    /// area law) at fixed p: the p component of grad(rho_end) x grad(area).
    /// It changes only at a fold in p. Where two families come close
    /// without meeting, the two states of one p have opposite signs, so a
    /// solve that keeps it has not jumped to the other family.
    pub fn fixed_parameter_sign(&self) -> f64 {
        let (a, b) = (&self.linearization.rho_end, &self.linearization.area);
        (a[0] * b[1] - a[1] * b[0]).signum()
    }

    /// The family's own tangent, grad(rho_end) x grad(area) normalised:
    /// continuous along a regular family through every fold, unlike
    /// `tangent`, which is flipped where D turns.
    pub fn family_tangent(&self) -> [f64; 3] {
        self.tangent.map(|t| t * self.orientation)
    }

    /// df/dp along the family: zero at the force maximum.
    pub fn force_per_parameter(&self) -> f64 {
        self.stiffness * self.extension_rate / self.tangent[2]
    }
}

/// Why a shooting solve failed.
#[derive(Debug, Clone, PartialEq)]
pub enum ShootError {
    /// The starting point itself has no meridian.
    BadGuess,
    NoConvergence {
        iterations: usize,
        residual: f64,
    },
    Singular {
        iterations: usize,
        residual: f64,
    },
    /// Converged, but onto another branch of the solution family.
    WrongBranch,
}

impl ShapeProblem {
    /// How far a step mesh made at `origin` is from serving `x`: the change
    /// of R and l, and of the contact edge. A free contact's meridian has a
    /// boundary layer as wide as Rc at the contact, so there the relative
    /// change of Rc counts.
    fn mesh_distance(&self, x: [f64; 3], origin: [f64; 3]) -> f64 {
        let shape = (x[0] - origin[0]).abs().max((x[1] - origin[1]).abs());
        let edge = match self.contact {
            ContactLaw::Fixed { .. } => (x[2] - origin[2]).abs(),
            ContactLaw::Free => {
                let (a, b) = (x[2].max(0.0).sqrt(), origin[2].max(0.0).sqrt());
                (a - b).abs() / a.max(b).max(1e-9)
            }
            ContactLaw::Adhesion { .. } => {
                (x[2] - origin[2]).abs() / x[2].abs().max(origin[2].abs()).max(1e-9)
            }
        };
        // The meridian's curvature at the contact edge, psi' = 1/R - c/Rc^2:
        // large where a small disk carries a force, and the mesh must follow.
        let bend = |x: [f64; 3]| {
            self.boundary(x[0], x[2])
                .map(|(rc, _, c)| {
                    if rc > 0.0 {
                        1.0 / x[0] - c / (rc * rc)
                    } else {
                        1.0 / x[0]
                    }
                })
                .unwrap_or(f64::NAN)
        };
        let (ka, kb) = (bend(x), bend(origin));
        let curvature = (ka - kb).abs() / ka.abs().max(kb.abs()).max(1.0);
        // The force itself (c = f / 2 pi sigma): a mesh made at f = 0 has no
        // steps where a small contact's boundary layer appears once f != 0,
        // and the error that leaves is proportional to f: so c must not
        // change by more than the reach either, relative to itself.
        let c = |x: [f64; 3]| self.boundary(x[0], x[2]).map(|b| b.2).unwrap_or(f64::NAN);
        let (ca, cb) = (c(x), c(origin));
        let load = (ca - cb).abs() / ca.abs().max(cb.abs()).max(1e-300);
        if curvature.is_nan() || load.is_nan() {
            return f64::INFINITY;
        }
        shape
            .max(edge)
            .max(curvature)
            .max(if ca == cb { 0.0 } else { load })
    }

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
        let y0 = start(rc, psi_c);
        let (end, n) = integrate(|y| eq.rhs(y), y0, ell, tol, mesh).ok()?;
        *evaluations += n;
        Some(self.assemble(x, (rc, psi_c, c), end))
    }

    /// The shot for x whose meridian ends at `end`, the contact edge
    /// `(Rc, psi_c, c)`: Eq. 2 for Lp and the area, Eq. 11 for the force.
    pub(crate) fn assemble(&self, x: [f64; 3], edge: (f64, f64, f64), end: Meridian) -> Shot {
        let (rc, psi_c, c) = edge;
        let r = x[0];
        let rp = self.pipette_radius;
        let sigma = tension(r, rp);
        // Eq. 2 solved for Lp with V = V0.
        let lp = (self.volume - end[4] + PI * rp.powi(3) / 3.0) / (PI * rp * rp);
        let area = PI * rc * rc + end[3] + 2.0 * PI * rp * lp;
        Shot {
            x,
            contact_radius: rc,
            contact_angle: psi_c,
            c,
            tension: sigma,
            force: 2.0 * PI * sigma * c,
            end,
            extension: -end[5],
            projection_length: lp,
            area,
            volume: self.volume,
        }
    }

    /// d(area_required)/d(sigma).
    fn area_required_per_tension(&self) -> f64 {
        match self.area_law {
            AreaLaw::Constant => 0.0,
            AreaLaw::Stretch {
                reference_area,
                compliance,
            } => reference_area * compliance,
        }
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
    pub(crate) fn closure(&self, s: &Shot) -> [f64; 2] {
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
            Target::UnbindingBound => s.x[2] - 0.5 * s.x[0] * s.contact_angle.sin(),
            Target::Arclength {
                origin,
                direction,
                length,
            } => {
                (0..3)
                    .map(|i| (s.x[i] - origin[i]) * direction[i])
                    .sum::<f64>()
                    - length
            }
        }
    }

    fn residual(&self, s: &Shot, target: Target) -> Vector3<f64> {
        let [a, b] = self.closure(s);
        Vector3::new(a, b, self.target_residual(s, target))
    }

    /// d(Rc, psi_c, c)/dR and d(Rc, psi_c, c)/dp of [`ShapeProblem::boundary`]
    /// (Eq. 11 at the contact edge, Eq. 18 for an adhesive one). None where
    /// they do not exist: a free point contact (dRc/dp infinite), an
    /// adhesive contact angle of 0 or 180 deg.
    fn boundary_derivatives(&self, r: f64, p: f64, rc: f64, psi_c: f64) -> Option<[[f64; 3]; 2]> {
        let (sin, cos) = psi_c.sin_cos();
        match self.contact {
            // c = Rc sin(p) - Rc^2 / R.
            ContactLaw::Fixed { contact_radius } => Some([
                [0.0, 0.0, contact_radius * contact_radius / (r * r)],
                [0.0, 1.0, contact_radius * cos],
            ]),
            // Rc = sqrt(p), c = -p / R.
            ContactLaw::Free => {
                (p > 0.0).then(|| [[0.0, 0.0, p / (r * r)], [0.5 / rc, 0.0, -1.0 / r]])
            }
            // Rc = p, cos psi_c = 1 - gamma / sigma(R), c = p sin psi_c - p^2 / R.
            ContactLaw::Adhesion { adhesion_energy } => {
                if !(sin > 0.0) {
                    return None;
                }
                let rp = self.pipette_radius;
                let sigma = tension(r, rp);
                let dpsi = -(adhesion_energy / (sigma * sigma) * tension_slope(r, rp)) / sin;
                Some([
                    [0.0, dpsi, p * cos * dpsi + p * p / (r * r)],
                    [1.0, 0.0, sin - 2.0 * p / r],
                ])
            }
        }
    }

    /// d(meridian end)/dR and d(meridian end)/dp at `shot` on `mesh`, `db`
    /// the boundary's derivatives: the variational equations integrated
    /// beside the meridian with the same steps, which is the exact
    /// derivative of the discrete map. A forward difference of two shots
    /// loses most digits to cancellation where a quantity moves little (a
    /// small contact's D ~ Rc^2 ln Rc), and the turns of D are roots of
    /// such derivatives.
    fn sensitivities(
        &self,
        shot: &Shot,
        d_inv_r: [f64; 2],
        db: &[[f64; 3]; 2],
        tol: Tolerance,
        mesh: &[f64],
        evaluations: &mut usize,
    ) -> Option<[Meridian; 2]> {
        let [r, ell, _] = shot.x;
        let (rc, psi_c, c) = (shot.contact_radius, shot.contact_angle, shot.c);
        let eq = ShapeEquation {
            inv_curvature_radius: 1.0 / r,
            c,
        };
        let dc = [db[0][2], db[1][2]];
        let rhs = |yy: &SVector<f64, 21>| -> Option<SVector<f64, 21>> {
            let y: Meridian = yy.fixed_rows::<7>(0).into_owned();
            let rho = y[0];
            if !(rho > 0.0) {
                return None;
            }
            let f = eq.rhs(&y)?;
            let (cos_psi, sin_psi) = (y[1], y[2]);
            let dpsi = f[6];
            let mut out = SVector::<f64, 21>::zeros();
            out.fixed_rows_mut::<7>(0).copy_from(&f);
            for k in 0..2 {
                let o = 7 + 7 * k;
                let (drho, dcos, dsin) = (yy[o], yy[o + 1], yy[o + 2]);
                // psi' = 1/R - c / rho^2 (see ShapeEquation), varied.
                let bend = if c == 0.0 {
                    0.0
                } else {
                    2.0 * c / (rho * rho * rho) * drho
                };
                let ddpsi = d_inv_r[k] - dc[k] / (rho * rho) + bend;
                out[o] = dcos;
                out[o + 1] = -(dsin * dpsi + sin_psi * ddpsi);
                out[o + 2] = dcos * dpsi + cos_psi * ddpsi;
                out[o + 3] = 2.0 * PI * drho;
                out[o + 4] = PI * (2.0 * rho * drho * sin_psi + rho * rho * dsin);
                out[o + 5] = -dsin;
                out[o + 6] = ddpsi;
            }
            Some(out)
        };
        let mut y0 = SVector::<f64, 21>::zeros();
        y0.fixed_rows_mut::<7>(0).copy_from(&start(rc, psi_c));
        let (sin, cos) = psi_c.sin_cos();
        for (k, &[drc, dpsi, _]) in db.iter().enumerate() {
            let o = 7 + 7 * k;
            y0[o] = drc;
            y0[o + 1] = -sin * dpsi;
            y0[o + 2] = cos * dpsi;
            y0[o + 6] = dpsi;
        }
        let (end, n) = integrate(rhs, y0, ell, tol, Mesh::Replay(mesh)).ok()?;
        *evaluations += n;
        Some([
            end.fixed_rows::<7>(7).into_owned(),
            end.fixed_rows::<7>(14).into_owned(),
        ])
    }

    /// d(meridian end)/dRc at fixed psi_c and d(meridian end)/dpsi_c at
    /// fixed Rc, both at fixed R and l (c following Eq. 11), on `mesh`: how
    /// the meridian moves when a scene input moves its contact edge (a glued
    /// contact's radius; an adhesive contact's Young-Dupre angle). None for
    /// a point contact.
    pub(crate) fn edge_columns(
        &self,
        shot: &Shot,
        tol: Tolerance,
        mesh: &[f64],
    ) -> Option<[Meridian; 2]> {
        let (rc, psi_c) = (shot.contact_radius, shot.contact_angle);
        if !(rc > 0.0) {
            return None;
        }
        let (sin, cos) = psi_c.sin_cos();
        let db = [[1.0, 0.0, sin - 2.0 * rc / shot.x[0]], [0.0, 1.0, rc * cos]];
        self.sensitivities(shot, [0.0, 0.0], &db, tol, mesh, &mut 0)
    }

    /// Gradients at `shot`: R and p from the variational equations (see
    /// [`ShapeProblem::sensitivities`]), or where those do not apply (f = 0,
    /// a point contact) by forward differences on the given mesh (so there
    /// is no step-size jitter in them); l from the right-hand side at the
    /// pipette end.
    fn linearize(
        &self,
        shot: &Shot,
        tol: Tolerance,
        mesh: &[f64],
        evaluations: &mut usize,
    ) -> Option<Linearization> {
        let [r, _, p] = shot.x;
        let exact = (shot.c.abs() >= 1e-12)
            .then(|| self.boundary_derivatives(r, p, shot.contact_radius, shot.contact_angle))
            .flatten()
            .and_then(|db| {
                let d_inv_r = [-1.0 / (r * r), 0.0];
                let d = self.sensitivities(shot, d_inv_r, &db, tol, mesh, evaluations)?;
                Some((db, d))
            });
        let Some((db, d)) = exact else {
            return self.difference_linearization(shot, tol, mesh, evaluations);
        };
        let mut lin = Linearization::default();
        let rp = self.pipette_radius;
        let dsigma = tension_slope(r, rp);
        for (k, col) in [0usize, 2].into_iter().enumerate() {
            let dy = &d[k];
            let [drc, dpsi, dc] = db[k];
            let dsig = [dsigma, 0.0][k];
            // Lp = (V0 - V1 + pi Rp^3 / 3) / (pi Rp^2), A = pi Rc^2 + A1 + 2 pi Rp Lp.
            let darea = 2.0 * PI * shot.contact_radius * drc + dy[3] - 2.0 * dy[4] / rp;
            lin.rho_end[col] = dy[0];
            lin.area[col] = darea - self.area_required_per_tension() * dsig;
            lin.force[col] = 2.0 * PI * (dsig * shot.c + shot.tension * dc);
            lin.extension[col] = -dy[5];
            lin.contact_angle[col] = dpsi;
        }
        self.arc_length_column(shot, &mut lin);
        Some(lin)
    }

    /// [`ShapeProblem::linearize`] by forward differences in R and p.
    fn difference_linearization(
        &self,
        shot: &Shot,
        tol: Tolerance,
        mesh: &[f64],
        evaluations: &mut usize,
    ) -> Option<Linearization> {
        const FD_STEP: f64 = 1e-7;
        let mut lin = Linearization::default();
        let required = |s: &Shot| s.area - self.area_required(s.tension);
        let step = |col: usize, x: f64| match (col, self.contact) {
            // A free contact's p = Rc^2 can be tiny: step relative to it.
            (2, ContactLaw::Free) => FD_STEP * x.abs().max(1e-4),
            (2, ContactLaw::Adhesion { .. }) => FD_STEP * x.abs().max(1e-2),
            _ => FD_STEP * (1.0 + x.abs()),
        };
        // At f = 0 (c = 0) the mesh has no steps for the boundary layer that
        // any change of p brings at the contact: difference on a mesh made
        // for the perturbed shape instead, base and perturbed alike.
        let mut own_mesh = Vec::new();
        let rebased;
        let (shot, mesh) = if shot.c.abs() < 1e-12 {
            let mut xp = shot.x;
            xp[2] += step(2, xp[2]);
            self.shoot(xp, tol, Mesh::Adaptive(&mut own_mesh), evaluations)?;
            rebased = self.shoot(shot.x, tol, Mesh::Replay(&own_mesh), evaluations)?;
            (&rebased, own_mesh.as_slice())
        } else {
            (shot, mesh)
        };
        for col in [0usize, 2] {
            let mut xp = shot.x;
            let h = step(col, xp[col]);
            xp[col] += h;
            let s = self
                .shoot(xp, tol, Mesh::Replay(mesh), evaluations)
                .or_else(|| {
                    xp[col] -= 2.0 * h;
                    self.shoot(xp, tol, Mesh::Replay(mesh), evaluations)
                })?;
            let dx = xp[col] - shot.x[col];
            lin.rho_end[col] = (s.end[0] - shot.end[0]) / dx;
            lin.area[col] = (required(&s) - required(shot)) / dx;
            lin.force[col] = (s.force - shot.force) / dx;
            lin.extension[col] = (s.extension - shot.extension) / dx;
            lin.contact_angle[col] = (s.contact_angle - shot.contact_angle) / dx;
        }
        self.arc_length_column(shot, &mut lin);
        Some(lin)
    }

    /// The l column: rho_end, area and D move with the pipette end's
    /// tangent (cos psi, sin psi) as the arc lengthens.
    fn arc_length_column(&self, shot: &Shot, lin: &mut Linearization) {
        let (cos_psi, sin_psi) = shot.end_tangent();
        let rho = shot.end[0];
        let rp = self.pipette_radius;
        lin.rho_end[1] = cos_psi;
        lin.area[1] = 2.0 * PI * rho - 2.0 / rp * PI * rho * rho * sin_psi;
        lin.extension[1] = sin_psi;
    }

    pub(crate) fn jacobian(
        &self,
        lin: &Linearization,
        shot: &Shot,
        target: Target,
    ) -> Matrix3<f64> {
        let third = match target {
            Target::Force(_) => lin.force,
            Target::Extension(_) => lin.extension,
            Target::Displacement { compliance, .. } => lin.extension + lin.force * compliance,
            Target::ContactParameter(_) => Vector3::new(0.0, 0.0, 1.0),
            Target::UnbindingBound => {
                let (s, c) = shot.contact_angle.sin_cos();
                Vector3::new(0.0, 0.0, 1.0)
                    - (Vector3::new(s, 0.0, 0.0) + lin.contact_angle * (shot.x[0] * c)) * 0.5
            }
            Target::Arclength { direction, .. } => Vector3::from(direction),
        };
        Matrix3::from_rows(&[
            lin.rho_end.transpose(),
            (lin.area / self.area).transpose(),
            third.transpose(),
        ])
    }

    /// The shot solving `target` by chord steps with the Jacobian of `lin`
    /// (a nearby solution's, `near`), on its mesh or one adapted at `guess`: for checking a
    /// state found by other means, whose guess is within both methods'
    /// errors of the solution, without a linearization (each costs about
    /// fourteen shots). Returns the shot and the last contraction of the
    /// residual (the Jacobian's staleness); fails where the steps stop
    /// contracting before the residual floor (a full solve then decides).
    pub fn solve_chord(
        &self,
        target: Target,
        guess: [f64; 3],
        tol: Tolerance,
        near: &Solution,
    ) -> Result<(Shot, f64), ShootError> {
        const RESIDUAL_FLOOR: f64 = 1e-13;
        const MESH_REACH: f64 = 0.02;
        let lin = &near.linearization;
        let mut evaluations = 0usize;
        // The near solution's mesh where it was made close by, as `solve`
        // keeps it; else one adapted here.
        let mut adapted = Vec::new();
        let (shot, mesh, origin) = if self.mesh_distance(guess, near.mesh_origin) <= MESH_REACH {
            let shot = self.shoot(guess, tol, Mesh::Replay(&near.mesh), &mut evaluations);
            (shot, &near.mesh, near.mesh_origin)
        } else {
            let shot = self.shoot(guess, tol, Mesh::Adaptive(&mut adapted), &mut evaluations);
            (shot, &adapted, guess)
        };
        let mut shot = shot.ok_or(ShootError::BadGuess)?;
        let mut x = guess;
        let mut r = self.residual(&shot, target);
        let mut contraction = 0.0;
        for iteration in 1..=12 {
            let norm = r.amax();
            if norm < RESIDUAL_FLOOR {
                return Ok((shot, contraction));
            }
            let inv =
                self.jacobian(lin, &shot, target)
                    .try_inverse()
                    .ok_or(ShootError::Singular {
                        iterations: iteration,
                        residual: norm,
                    })?;
            let dx = -(inv * r);
            x = [x[0] + dx[0], x[1] + dx[1], x[2] + dx[2]];
            if self.mesh_distance(x, origin) > MESH_REACH {
                return Err(ShootError::BadGuess);
            }
            shot = self
                .shoot(x, tol, Mesh::Replay(mesh), &mut evaluations)
                .ok_or(ShootError::BadGuess)?;
            r = self.residual(&shot, target);
            contraction = r.amax() / norm;
            // The steps still to come sum to about c / (1 - c) times this
            // one: done once that is a hundredth of the integrator's own
            // tolerance (its error, about 100 tol, dwarfs it).
            let remaining = dx.amax() * contraction / (1.0 - contraction).max(1e-3);
            if dx.amax() < 1e-13 || (contraction < 0.5 && remaining < 0.01 * tol.rtol) {
                return Ok((shot, contraction));
            }
            if contraction > 0.5 && r.amax() >= RESIDUAL_FLOOR {
                return Err(ShootError::NoConvergence {
                    iterations: iteration,
                    residual: r.amax(),
                });
            }
        }
        Err(ShootError::NoConvergence {
            iterations: 12,
            residual: r.amax(),
        })
    }

    /// Chord Newton from `guess` to the solution for `target`.
    ///
    /// The Jacobian is refreshed only when convergence slows; with `warm`
    /// (a nearby solution) its linearization and step mesh are reused, so a
    /// solve next to the previous one costs a few integrations. The mesh is
    /// re-adapted when the solution lies far from where it was made.
    pub fn solve(
        &self,
        target: Target,
        guess: [f64; 3],
        tol: Tolerance,
        warm: Option<&Solution>,
    ) -> Result<Solution, ShootError> {
        const MAX_ITER: usize = 20;
        const MESH_REACH: f64 = 0.02;
        // Residuals are in units of R0 (and relative area): far below the
        // integrator's own error, and above the round-off of the sums.
        const RESIDUAL_FLOOR: f64 = 1e-13;
        let mut evaluations = 0usize;
        let mut x = guess;
        let (mut mesh, mut mesh_origin, mut shot) = match warm {
            Some(w) => {
                let shot = self
                    .shoot(x, tol, Mesh::Replay(&w.mesh), &mut evaluations)
                    .ok_or(ShootError::BadGuess)?;
                (w.mesh.clone(), w.mesh_origin, shot)
            }
            None => {
                let mut mesh = Vec::new();
                let shot = self
                    .shoot(x, tol, Mesh::Adaptive(&mut mesh), &mut evaluations)
                    .ok_or(ShootError::BadGuess)?;
                (mesh, x, shot)
            }
        };
        let (mut lin, mut fresh) = match warm {
            Some(w) => (w.linearization, false),
            None => (
                self.linearize(&shot, tol, &mesh, &mut evaluations)
                    .ok_or(ShootError::BadGuess)?,
                true,
            ),
        };
        let mut r = self.residual(&shot, target);
        let mut readapted = 0;
        let mut iteration = 0;
        loop {
            iteration += 1;
            if iteration > MAX_ITER {
                return Err(ShootError::NoConvergence {
                    iterations: MAX_ITER,
                    residual: r.amax(),
                });
            }
            let norm = r.amax();
            let converged = if norm < RESIDUAL_FLOOR {
                true
            } else {
                let jac = self.jacobian(&lin, &shot, target);
                // A stale Jacobian gets one more chance, refreshed; a fresh
                // one that fails ends the solve.
                macro_rules! refresh_or_fail {
                    ($error:expr) => {{
                        if !fresh {
                            lin = self
                                .linearize(&shot, tol, &mesh, &mut evaluations)
                                .ok_or(ShootError::BadGuess)?;
                            fresh = true;
                            continue;
                        }
                        return Err($error);
                    }};
                }
                let Some(inv) = jac.try_inverse() else {
                    refresh_or_fail!(ShootError::Singular {
                        iterations: iteration,
                        residual: norm,
                    })
                };
                let dx = -(inv * r);
                let mut lambda = 1.0;
                let mut accepted = None;
                for _ in 0..12 {
                    let trial = [
                        x[0] + lambda * dx[0],
                        x[1] + lambda * dx[1],
                        x[2] + lambda * dx[2],
                    ];
                    if let Some(s) = self.shoot(trial, tol, Mesh::Replay(&mesh), &mut evaluations) {
                        let rt = self.residual(&s, target);
                        if rt.amax() < norm * (1.0 - 1e-4 * lambda) || rt.amax() < RESIDUAL_FLOOR {
                            accepted = Some((trial, s, rt));
                            break;
                        }
                    }
                    lambda *= 0.5;
                }
                let Some((xt, st, rt)) = accepted else {
                    refresh_or_fail!(ShootError::NoConvergence {
                        iterations: iteration,
                        residual: norm,
                    })
                };
                let contraction = rt.amax() / norm;
                let step = lambda * dx.amax();
                // Linear convergence: the next step would be about
                // contraction * step; stop when that is below the floor.
                let next_step = step * contraction.min(1.0);
                x = xt;
                shot = st;
                r = rt;
                fresh = false;
                let at_floor = r.amax() < RESIDUAL_FLOOR;
                if !at_floor && step >= 1e-13 && contraction > 0.2 {
                    lin = self
                        .linearize(&shot, tol, &mesh, &mut evaluations)
                        .ok_or(ShootError::BadGuess)?;
                    fresh = true;
                }
                at_floor || step < 1e-13 || (lambda == 1.0 && next_step < 1e-14)
            };
            if !converged {
                continue;
            }
            let far = self.mesh_distance(x, mesh_origin) > MESH_REACH;
            if far && readapted < 3 {
                // The mesh was made for another shape: adapt it here and polish.
                readapted += 1;
                let mut fresh_mesh = Vec::new();
                shot = self
                    .shoot(x, tol, Mesh::Adaptive(&mut fresh_mesh), &mut evaluations)
                    .ok_or(ShootError::BadGuess)?;
                mesh = fresh_mesh;
                mesh_origin = x;
                r = self.residual(&shot, target);
                continue;
            }
            if !fresh {
                lin = self
                    .linearize(&shot, tol, &mesh, &mut evaluations)
                    .ok_or(ShootError::BadGuess)?;
            }
            return Ok(self.finish(shot, lin, mesh, mesh_origin, iteration, evaluations));
        }
    }

    /// Tangent and local stiffness at the converged shot.
    fn finish(
        &self,
        shot: Shot,
        lin: Linearization,
        mesh: Vec<f64>,
        mesh_origin: [f64; 3],
        iterations: usize,
        evaluations: usize,
    ) -> Solution {
        // The family's tangent is orthogonal to the gradients of both
        // closure conditions: their cross product.
        let mut t = lin.rho_end.cross(&lin.area);
        let n = t.norm();
        if n > 0.0 {
            t /= n;
        }
        let mut dd = lin.extension.dot(&t);
        let orientation = if dd < 0.0 { -1.0 } else { 1.0 };
        if dd < 0.0 {
            t = -t;
            dd = -dd;
        }
        let df = lin.force.dot(&t);
        // A free point contact (f = 0): D ~ Rc^2 ln(Rc) makes dD/dp infinite
        // while df/dp stays finite, so df/dD is exactly 0 there; a finite
        // difference would report a small number of either sign instead.
        let point_contact = self.contact == ContactLaw::Free && shot.x[2] <= 0.0;
        Solution {
            shot,
            linearization: lin,
            stiffness: if point_contact { 0.0 } else { df / dd },
            tangent: [t[0], t[1], t[2]],
            extension_rate: dd,
            orientation,
            mesh,
            mesh_origin,
            iterations,
            evaluations,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The variational gradients against central differences of whole shots
    /// on the same mesh (an independent way to the same derivatives), for
    /// every contact law, with and without K_A, at shapes that are no
    /// solution (the derivatives of the map hold anywhere).
    #[test]
    fn variational_gradients_match_central_differences() {
        let stretch = AreaLaw::Stretch {
            reference_area: 12.0,
            compliance: 2e-3,
        };
        let cases = [
            (
                ContactLaw::Fixed {
                    contact_radius: 0.3,
                },
                AreaLaw::Constant,
                [1.1, 2.0, 0.4],
            ),
            (
                ContactLaw::Fixed {
                    contact_radius: 0.3,
                },
                stretch,
                [1.05, 2.2, -0.3],
            ),
            (ContactLaw::Free, AreaLaw::Constant, [1.02, 2.1, 0.04]),
            (ContactLaw::Free, stretch, [0.95, 1.9, 2.5e-4]),
            (
                ContactLaw::Adhesion {
                    adhesion_energy: 0.2,
                },
                stretch,
                [1.08, 2.3, 0.35],
            ),
        ];
        for (contact, area_law, x) in cases {
            let problem = ShapeProblem {
                pipette_radius: 0.7,
                area: 12.5,
                volume: 4.0,
                contact,
                area_law,
            };
            let tol = Tolerance::default();
            let mut evaluations = 0;
            let mut mesh = Vec::new();
            let shot = problem
                .shoot(x, tol, Mesh::Adaptive(&mut mesh), &mut evaluations)
                .expect("a meridian");
            assert!(
                shot.c.abs() > 1e-6,
                "the case exercises the variational path"
            );
            let lin = problem
                .linearize(&shot, tol, &mesh, &mut evaluations)
                .expect("gradients");
            let required = |s: &Shot| s.area - problem.area_required(s.tension);
            for col in [0usize, 2] {
                let h = 1e-5 * x[col].abs();
                let mut at = |sign: f64| {
                    let mut xs = x;
                    xs[col] += sign * h;
                    problem
                        .shoot(xs, tol, Mesh::Replay(&mesh), &mut evaluations)
                        .expect("a meridian nearby")
                };
                let up = at(1.0);
                let down = at(-1.0);
                let central = |q: &dyn Fn(&Shot) -> f64| (q(&up) - q(&down)) / (2.0 * h);
                let pairs = [
                    ("rho_end", lin.rho_end[col], central(&|s| s.end[0])),
                    ("area", lin.area[col], central(&|s| required(s))),
                    ("force", lin.force[col], central(&|s| s.force)),
                    ("extension", lin.extension[col], central(&|s| s.extension)),
                    (
                        "contact_angle",
                        lin.contact_angle[col],
                        central(&|s| s.contact_angle),
                    ),
                ];
                for (name, exact, fd) in pairs {
                    assert!(
                        (exact - fd).abs() <= 1e-6 * fd.abs().max(1.0),
                        "{contact:?} {area_law:?} d{name}/dx{col}: variational {exact:e}, central {fd:e}"
                    );
                }
            }
        }
    }
}
