//! Continuation along the family of solutions: the pseudo-arclength step
//! and the march with its gauges (a limit's crossing refined), the march
//! to a displacement or force where continuation in it fails, and the
//! continuation to a target (`Solver::continue_to`) with its checks of
//! staying on the branch.

use std::f64::consts::PI;

use nalgebra::Vector3;

use super::Solver;
use crate::model::shape::tension;
use crate::model::shooting::{ContactLaw, ShootError, Solution, Target};
use crate::model::stiffness::ZeroForceGeometry;

impl Solver {
    /// Where continuation in X fails (past folds in f or psi_c): march along
    /// the branch from f = 0 until X reaches `x_hat`, unless X turns first
    /// (the end of displacement control), and polish that crossing.
    pub(super) fn displacement_by_march(&self, x_hat: f64) -> Result<Solution, ShootError> {
        let compliance = self.series_compliance();
        let x_rate = move |s: &Solution, d: &[f64; 3]| {
            rate(
                &(s.linearization.extension + s.linearization.force * compliance),
                d,
            )
        };
        // The side whose X heads for the target at f = 0.
        let pull = self.direction_from_zero(true);
        let towards = (x_rate(&self.zero, &pull) * x_hat) > 0.0;
        let dir = if towards { pull } else { pull.map(|v| -v) };
        let sign = x_hat.signum();
        let zero = self.zero.shot.extension;
        let x_of = move |s: &Solution| s.shot.extension - zero + s.shot.force * compliance;
        let short = move |s: &Solution, _: &[f64; 3]| sign * (x_hat - x_of(s));
        let heading = move |s: &Solution, d: &[f64; 3]| sign * x_rate(s, d);
        let at = self.march_to(dir, &short, &heading)?;
        let target = self.target(Path::Displacement, x_hat);
        let polished = self
            .problem
            .solve(target, at.shot.x, self.tol, Some(&at))
            .ok()
            .filter(|s| distance(&s.shot.x, &at.shot.x) < 1e-6);
        Ok(polished.unwrap_or(at))
    }

    /// March from f = 0 along `dir` to where `short` (>= 0 short of the
    /// target) crosses zero, unless `heading` (>= 0 while the controlled
    /// quantity moves towards the target) turns first. A step can pass a
    /// fold with the target inside it (crossed twice): then the turn stops
    /// the march past the target, which lies between the step's start and
    /// the turn.
    fn march_to(
        &self,
        dir: [f64; 3],
        short: Gauge,
        heading: Gauge,
    ) -> Result<Solution, ShootError> {
        match self
            .march(&self.zero, dir, &[short, heading], &[], false)
            .end
        {
            MarchEnd::Crossed(0, at, _) => Ok(at),
            MarchEnd::Crossed(1, turn, step) if short(&turn, &step.1) < 0.0 => {
                let (from, d) = *step;
                Ok(self.refine_crossing(&from, d, &turn, short))
            }
            _ => Err(ShootError::BadGuess),
        }
    }

    /// Where continuation in f itself fails (near a fold, or where D turns
    /// on the way): march along the branch from f = 0 by pseudo-arclength
    /// until the force reaches `f_hat`, refine that crossing, and polish it
    /// with a Newton solve of the force itself.
    pub(super) fn force_by_march(&self, f_hat: f64) -> Result<Solution, ShootError> {
        let sign = f_hat.signum();
        let dir = self.direction_from_zero(f_hat > 0.0);
        let short = move |s: &Solution, _: &[f64; 3]| sign * (f_hat - s.shot.force);
        let heading = move |s: &Solution, d: &[f64; 3]| sign * rate(&s.linearization.force, d);
        let at = self.march_to(dir, &short, &heading)?;
        let polished = self
            .problem
            .solve(Target::Force(f_hat), at.shot.x, self.tol, Some(&at))
            .ok()
            .filter(|s| self.on_branch(s, Path::Force) && distance(&s.shot.x, &at.shot.x) < 1e-6);
        Ok(polished.unwrap_or(at))
    }

    /// A pseudo-arclength step of length `ds` from `from` along the unit
    /// direction `dir`. Refused when the corrector lands far from its
    /// predictor (another branch) or on a looped meridian.
    pub(super) fn arc_step(
        &self,
        from: &Solution,
        dir: [f64; 3],
        ds: f64,
    ) -> Result<Solution, ShootError> {
        let sol = self.arc_step_once(from, dir, ds)?;
        // Step doubling: two half steps must land where the whole one did.
        // A step can straddle a sharp S of the family (a fold and its
        // return both inside it) with end tangents alike; the half steps
        // see into it.
        if ds.abs() > 1e-3 {
            let half = self.arc_step_once(from, dir, 0.5 * ds)?;
            let again = self.arc_step_once(&half, oriented(half.tangent, dir), 0.5 * ds)?;
            if distance(&again.shot.x, &sol.shot.x) > 0.05 * ds.abs() {
                return Err(ShootError::WrongBranch);
            }
        }
        Ok(sol)
    }

    fn arc_step_once(
        &self,
        from: &Solution,
        dir: [f64; 3],
        ds: f64,
    ) -> Result<Solution, ShootError> {
        let x0 = from.shot.x;
        let predicted: [f64; 3] = std::array::from_fn(|i| x0[i] + dir[i] * ds);
        let target = Target::Arclength {
            origin: x0,
            direction: dir,
            length: ds,
        };
        let sol = self
            .problem
            .solve(target, predicted, self.tol, Some(from))
            .or_else(|_| self.problem.solve(target, predicted, self.tol, None))?;
        let jump = distance(&sol.shot.x, &predicted);
        // A tangent that turned sharply within one step: another branch
        // crossing near this one, or a fold the step overshot; a shorter
        // step decides.
        let t = oriented(sol.tangent, dir);
        let turn = (t[0] * dir[0] + t[1] * dir[1] + t[2] * dir[2])
            .clamp(-1.0, 1.0)
            .acos();
        // The family's own tangent keeps its sense relative to the march
        // along a family; a step onto a nearby family (an imperfect
        // crossing) reverses it.
        let along = |s: &Solution, d: &[f64; 3]| {
            let f = s.family_tangent();
            (f[0] * d[0] + f[1] * d[1] + f[2] * d[2]).signum()
        };
        let same_family = along(&sol, &t) == along(from, &dir);
        if jump <= 0.25 * ds.abs() + 1e-4
            && turn < 0.3
            && same_family
            && sol.shot.pipette_angle() < 1.5 * PI
        {
            Ok(sol)
        } else {
            Err(ShootError::WrongBranch)
        }
    }

    /// Marches along the family from `from` (its tangent oriented along
    /// `dir`) in pseudo-arclength steps, which pass folds in f, D and p
    /// alike, until the first of `stops` turns negative (each is >= 0
    /// inside), refined along the step where it does. Each of `notes` is
    /// refined and recorded where it first turns negative, and the march
    /// goes on (`until_noted`: until every note is recorded).
    pub(super) fn march(
        &self,
        from: &Solution,
        dir: [f64; 3],
        stops: &[Gauge],
        notes: &[Gauge],
        until_noted: bool,
    ) -> March {
        const MAX_STEP: f64 = 0.05;
        const MAX_LENGTH: f64 = 40.0;
        let mut prev = from.clone();
        let mut dir = dir;
        let mut ds = 0.5 * MAX_STEP;
        let mut travelled = 0.0;
        let mut recorded: Vec<Option<Solution>> = vec![None; notes.len()];
        while travelled < MAX_LENGTH {
            let next = match self.arc_step(&prev, dir, ds) {
                Ok(n) => n,
                Err(_) => {
                    ds *= 0.5;
                    if ds < 1e-7 {
                        return March {
                            end: MarchEnd::Stuck(prev),
                            notes: recorded,
                        };
                    }
                    continue;
                }
            };
            let next_dir = oriented(next.tangent, dir);
            // Of the stops crossed along the step, the one whose root comes first.
            let first = (0..stops.len())
                .filter(|&k| stops[k](&next, &next_dir) < 0.0)
                .map(|k| (k, self.refine_crossing(&prev, dir, &next, stops[k])))
                .min_by(|a, b| {
                    let da = distance(&a.1.shot.x, &prev.shot.x);
                    let db = distance(&b.1.shot.x, &prev.shot.x);
                    da.total_cmp(&db)
                });
            for (k, g) in notes.iter().enumerate() {
                if recorded[k].is_none() && g(&next, &next_dir) < 0.0 {
                    let at = self.refine_crossing(&prev, dir, &next, *g);
                    // A note past the stop the march ends at is off the
                    // branch. One at the stop itself, within the crossings'
                    // resolution, is on it: the glued fold where the
                    // equator reaches the mouth (f = pi Rp^2 dp there).
                    let before_stop = first.as_ref().is_none_or(|(_, end)| {
                        distance(&at.shot.x, &prev.shot.x)
                            <= distance(&end.shot.x, &prev.shot.x) + 1e-9
                    });
                    if before_stop {
                        recorded[k] = Some(at);
                    }
                }
            }
            if until_noted && !notes.is_empty() && recorded.iter().all(Option::is_some) {
                return March {
                    end: MarchEnd::Noted,
                    notes: recorded,
                };
            }
            if let Some((k, at)) = first {
                return March {
                    end: MarchEnd::Crossed(k, at, Box::new((prev, dir))),
                    notes: recorded,
                };
            }
            travelled += ds;
            prev = next;
            dir = next_dir;
            ds = (2.0 * ds).min(MAX_STEP);
        }
        March {
            end: MarchEnd::Exhausted,
            notes: recorded,
        }
    }

    /// Where `g` turns negative between `a` (g >= 0, tangent oriented along
    /// `dir`) and `b` (g < 0): bisection-secant along the chord, each point
    /// a pseudo-arclength solve from `a`. Returns the last state inside.
    fn refine_crossing(&self, a: &Solution, dir: [f64; 3], b: &Solution, g: Gauge) -> Solution {
        let chord: [f64; 3] = std::array::from_fn(|i| b.shot.x[i] - a.shot.x[i]);
        let length = distance(&b.shot.x, &a.shot.x);
        if !(length > 0.0) {
            return a.clone();
        }
        let u = chord.map(|c| c / length);
        let value = |s: &Solution| g(s, &oriented(s.tangent, dir));
        let (mut lo, mut hi) = ((0.0, a.clone()), (1.0, b.clone()));
        let (mut glo, mut ghi) = (value(a), value(b));
        // Illinois: an end kept twice in a row has its value halved in the
        // secant, so the bracket shrinks from both sides.
        let (mut wlo, mut whi) = (glo, ghi);
        let mut last_side = 0i8;
        for _ in 0..80 {
            if (hi.0 - lo.0) * length < 1e-13 {
                break;
            }
            let secant = lo.0 - wlo * (hi.0 - lo.0) / (whi - wlo);
            let mid = 0.5 * (lo.0 + hi.0);
            let theta = if secant.is_finite() && (secant - mid).abs() < 0.4 * (hi.0 - lo.0) {
                secant
            } else {
                mid
            };
            let at = |theta: f64| {
                let target = Target::Arclength {
                    origin: a.shot.x,
                    direction: u,
                    length: theta * length,
                };
                let guess: [f64; 3] = std::array::from_fn(|i| a.shot.x[i] + chord[i] * theta);
                // Near a fold the corrector can run off to a far state
                // of the plane (another family): only one near the chord
                // counts.
                let near = |s: &Solution| {
                    let sign = s.fixed_parameter_sign();
                    distance(&s.shot.x, &guess) <= 0.5 * length
                        && (sign == a.fixed_parameter_sign() || sign == b.fixed_parameter_sign())
                };
                self.problem
                    .solve(target, guess, self.tol, Some(&lo.1))
                    .ok()
                    .filter(near)
                    .or_else(|| {
                        self.problem
                            .solve(target, guess, self.tol, Some(&hi.1))
                            .ok()
                            .filter(near)
                    })
            };
            // A secant step the corrector cannot reach gets a bisection.
            let Some((theta, s)) = at(theta)
                .map(|s| (theta, s))
                .or_else(|| at(mid).map(|s| (mid, s)))
            else {
                break;
            };
            let gs = value(&s);
            if gs >= 0.0 {
                (lo, glo, wlo) = ((theta, s), gs, gs);
                whi = if last_side == 1 { 0.5 * whi } else { ghi };
                last_side = 1;
            } else {
                (hi, ghi, whi) = ((theta, s), gs, gs);
                wlo = if last_side == -1 { 0.5 * wlo } else { glo };
                last_side = -1;
            }
            if gs.abs() < 1e-14 {
                break;
            }
        }
        // The last state inside, unless the one just outside is on the root.
        if ghi.abs() < 1e-13 && ghi.abs() < glo.abs() {
            hi.1
        } else {
            lo.1
        }
    }

    /// A corrector may converge onto another branch of the family (past the
    /// end of a pull, where D turns back, say): a solution far from its
    /// predictor, or off the branch by [`Solver::on_branch`], is refused.
    fn accept(
        &self,
        path: Path,
        from: &Solution,
        predicted: [f64; 3],
        sol: Solution,
    ) -> Result<Solution, ShootError> {
        // Continuation along one path cannot pass a fold in p (the march
        // does): a changed sign is another family, or such a fold.
        if sol.fixed_parameter_sign() != from.fixed_parameter_sign() {
            return Err(ShootError::WrongBranch);
        }
        let x0 = from.shot.x;
        let jump = (0..3)
            .map(|i| (sol.shot.x[i] - predicted[i]).abs())
            .fold(0.0, f64::max);
        let reach = 0.25
            * (0..3)
                .map(|i| (predicted[i] - x0[i]).abs())
                .fold(0.0, f64::max)
            + 0.01;
        if path == Path::ContactParameter || (self.on_branch(&sol, path) && jump <= reach) {
            Ok(sol)
        } else {
            Err(ShootError::WrongBranch)
        }
    }

    /// Predictor-corrector continuation from `from` to `value` of `path`,
    /// subdividing the way when a corrector fails.
    ///
    /// A free contact at f = 0 is a point, where D ~ Rc^2 ln(Rc) makes every
    /// path but the force singular: from there, step off with a force solve
    /// first (force is regular, f ~ Rc^2 by Eq. 15), at the force the linear
    /// spring or Eq. 15 predicts.
    pub(super) fn continue_to(
        &self,
        from: &Solution,
        path: Path,
        value: f64,
    ) -> Result<Solution, ShootError> {
        let point_contact = self.problem.contact == ContactLaw::Free && from.shot.x[2] <= 0.0;
        if point_contact && path == Path::Force && value < 0.0 {
            // Eq. 15 gives the contact for this force at the f = 0 radius:
            // a guess on the right branch, which the tangent of a point
            // contact (df/dD = 0 there) cannot give.
            let [r, ell, _] = from.shot.x;
            let two_pi_sigma = 2.0 * PI * tension(r, self.problem.pipette_radius);
            let guess = [r, ell, -value * r / two_pi_sigma];
            if let Ok(sol) = self
                .problem
                .solve(Target::Force(value), guess, self.tol, None)
            {
                if self.on_branch(&sol, Path::Force)
                    && sol.fixed_parameter_sign() == from.fixed_parameter_sign()
                {
                    return Ok(sol);
                }
            }
        }
        if point_contact && path != Path::Force {
            let r = from.shot.x[0];
            let two_pi_sigma = 2.0 * PI * tension(r, self.problem.pipette_radius);
            // A point contact's own Eq. 29 slope is 0: take the one of a
            // contact a tenth of the cell wide for the guess.
            let g = self.zero_force_geometry();
            let g = ZeroForceGeometry {
                contact_radius: g.contact_radius.max(0.1 * g.cell_radius),
                ..g
            };
            let k_hat = g.k_eq29() / (self.pressure * self.length);
            let f_hat = match path {
                Path::ContactParameter => -two_pi_sigma * value / r,
                Path::Extension => 0.5 * k_hat * (value - from.shot.extension),
                // X = dD + f/k: the cell and the transducer in series.
                _ => 0.5 * value / (1.0 / k_hat + self.series_compliance()),
            };
            if f_hat < 0.0 {
                let seed = self.continue_to(from, Path::Force, f_hat)?;
                return self.continue_to(&seed, path, value);
            }
        }
        let mut current = from.clone();
        let mut remaining = value - self.path_value(&current, path);
        let mut step = remaining;
        let mut last_err = ShootError::BadGuess;
        let mut failures = 0;
        for _ in 0..64 {
            if remaining == 0.0 {
                return Ok(current);
            }
            let goal = self.path_value(&current, path) + step;
            let goal = if (step - remaining).abs() <= 1e-15 * remaining.abs() {
                value
            } else {
                goal
            };
            let rate = self.path_rate(&current, path);
            let t = current.tangent;
            let ds = if rate.is_finite() && rate.abs() > 1e-12 {
                step / rate
            } else {
                0.0
            };
            let x0 = current.shot.x;
            let predicted = [x0[0] + t[0] * ds, x0[1] + t[1] * ds, x0[2] + t[2] * ds];
            let target = self.target(path, goal);
            let attempt = self
                .problem
                .solve(target, predicted, self.tol, Some(&current))
                .or_else(|_| self.problem.solve(target, x0, self.tol, None));
            // Halved when the corrector lands off the branch (see accept).
            let attempt = attempt.and_then(|sol| self.accept(path, &current, predicted, sol));
            match attempt {
                Ok(sol) => {
                    failures = 0;
                    remaining = value - self.path_value(&sol, path);
                    current = sol;
                    if goal == value {
                        return Ok(current);
                    }
                    step = if step.abs() < remaining.abs() {
                        2.0 * step
                    } else {
                        remaining
                    };
                    if step.abs() > remaining.abs() {
                        step = remaining;
                    }
                }
                Err(e) => {
                    // A way that fails ten times running (a step 1000 times
                    // shorter) has no solution ahead: give up, cheaply.
                    last_err = e;
                    step *= 0.5;
                    failures += 1;
                    if step.abs() < 1e-12 || failures >= 10 {
                        break;
                    }
                }
            }
        }
        Err(last_err)
    }

    /// On the branch that starts at f = 0 and that `path` follows, as far as
    /// one solution can tell: its meridian does not loop, and, for a
    /// deflection-controlled path, pulling lengthens the cell (the other way
    /// round for an unstable f = 0 state) and D moves along the family's own
    /// tangent the way it does at f = 0; for a force-controlled path, df/dD
    /// keeps its f = 0 sign (force control ends where f or D turns).
    pub(super) fn on_branch(&self, s: &Solution, path: Path) -> bool {
        // The same equations have solutions whose meridian turns a full
        // circle more (psi_p past 360 deg, sin psi_p harmless again), found
        // by a corrector from a poor guess; the branch itself ends at the
        // face (psi_p = 180 deg).
        let simple = s.shot.pipette_angle() < 1.5 * PI;
        if path == Path::Force {
            // Force control holds while df/dD keeps its f = 0 sign: a pull
            // ends at its fold (f_max), a push where f or D turns, and the
            // states beyond, of the same force, belong to no force-controlled
            // branch.
            let stable = if s.shot.force > 0.0 {
                s.stiffness > 0.0
            } else {
                s.stiffness * self.lengthens_when_pulled() >= 0.0
            };
            return simple && stable;
        }
        let dd = s.shot.extension - self.zero.shot.extension;
        let f = s.shot.force * self.lengthens_when_pulled();
        let same_sign = !((f < 0.0 && dd > 1e-12) || (f > 0.0 && dd < -1e-12));
        // The sign of dD along grad(rho_end) x grad(area) flips exactly where
        // D turns, whichever of psi_c, Rc and f turn on the way. A free
        // contact's zero is a point contact, where D ~ Rc^2 ln(Rc) and no
        // linearization holds: there the contact widens as the cell
        // shortens all the way (p = Rc^2 grows, D falls).
        let monotone = if self.problem.contact == ContactLaw::Free {
            !(s.extension_per_parameter() > 0.0)
        } else {
            s.orientation == self.zero.orientation
        };
        simple && same_sign && monotone
    }

    fn target(&self, path: Path, value: f64) -> Target {
        match path {
            Path::Force => Target::Force(value),
            Path::Extension => Target::Extension(value),
            Path::Displacement => {
                let compliance = self.series_compliance();
                if compliance == 0.0 {
                    Target::Extension(self.zero.shot.extension + value)
                } else {
                    Target::Displacement {
                        zero_extension: self.zero.shot.extension,
                        displacement: value,
                        compliance,
                    }
                }
            }
            Path::ContactParameter => Target::ContactParameter(value),
        }
    }

    fn path_value(&self, s: &Solution, path: Path) -> f64 {
        match path {
            Path::Force => s.shot.force,
            Path::Extension => s.shot.extension,
            Path::Displacement => {
                s.shot.extension - self.zero.shot.extension
                    + s.shot.force * self.series_compliance()
            }
            Path::ContactParameter => s.shot.x[2],
        }
    }

    /// d(path value)/d(arc length of the tangent).
    fn path_rate(&self, s: &Solution, path: Path) -> f64 {
        let dd = s.extension_rate;
        match path {
            Path::Force => s.stiffness * dd,
            Path::Extension => dd,
            Path::Displacement => dd * (1.0 + s.stiffness * self.series_compliance()),
            Path::ContactParameter => s.tangent[2],
        }
    }
}

/// A quantity along the family, >= 0 inside, for [`Solver::march`]: of a
/// solution and the unit tangent there, oriented along the march.
pub(super) type Gauge<'a> = &'a dyn Fn(&Solution, &[f64; 3]) -> f64;

/// How a [`Solver::march`] ended.
pub(super) enum MarchEnd {
    /// Stop `k` turned negative: the last state inside, and the state the
    /// last step started from with the march's direction there.
    Crossed(usize, Solution, Box<(Solution, [f64; 3])>),
    /// No step went further.
    Stuck(Solution),
    /// The march ran its whole length.
    Exhausted,
    /// Every note was recorded (a march asked to go on until then).
    Noted,
}

pub(super) struct March {
    pub(super) end: MarchEnd,
    /// Per note, where it first turned negative.
    pub(super) notes: Vec<Option<Solution>>,
}

/// d/ds of a quantity with gradient `grad` along the unit tangent `t`.
pub(super) fn rate(grad: &Vector3<f64>, t: &[f64; 3]) -> f64 {
    grad[0] * t[0] + grad[1] * t[1] + grad[2] * t[2]
}

/// `t` or `-t`, whichever points along `along`.
fn oriented(t: [f64; 3], along: [f64; 3]) -> [f64; 3] {
    if t[0] * along[0] + t[1] * along[1] + t[2] * along[2] < 0.0 {
        [-t[0], -t[1], -t[2]]
    } else {
        t
    }
}

pub(super) fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Path {
    Force,
    Extension,
    Displacement,
    ContactParameter,
}
