//! The solve paths: Newton on (R, p) from the f = 0 tangent, the search of
//! the stored branch where the fast path does not settle, and the warm
//! start from a previous solution.

use std::f64::consts::PI;

use super::branch::Point;
use super::dual::Dual;
use super::model::{Fail, Law};
use super::{
    Roulette, RouletteLimit, RouletteState, Seg, Side, Target, Warm, WarmPoint, MAX_TURN,
    NEWTON_STEP, ROUNDING_DEFLECTION, TAU, WARM_REACH,
};
use crate::model::error::ModelError;

impl Roulette {
    /// Newton on (R, p) together: the area residual and G - goal with
    /// their exact Jacobian (regular at folds in p), from `start`; the
    /// tangent oriented along `orient`. With `same_sheet` only roots where F
    /// rises with R as at f = 0 are taken (the fast path's guard: past a
    /// fold in p, F_R has the other sign).
    fn newton2(
        &self,
        t: Target,
        goal: f64,
        start: (f64, f64),
        orient: (f64, f64),
        same_sheet: bool,
    ) -> Result<Point, Fail> {
        self.newton2_to(t, goal, start, orient, same_sheet, NEWTON_STEP)
            .map(|(pt, _)| pt)
    }

    /// [`Roulette::newton2`], stopping where the Newton step (in R0, and
    /// in p / ps) is at most `step`; also the last step's length in the
    /// (R, p / ps) plane (applied to first order, it leaves O(step^2)).
    fn newton2_to(
        &self,
        t: Target,
        goal: f64,
        start: (f64, f64),
        orient: (f64, f64),
        same_sheet: bool,
        step: f64,
    ) -> Result<(Point, f64), Fail> {
        let (mut r, mut p) = start;
        let tol = step * 0.1 * self.p_scale();
        for _ in 0..20 {
            let e = self
                .m
                .eval(Dual::new(p, 0.0, 1.0), Dual::new(r, 1.0, 0.0))?;
            let (f, g) = (e.residual, self.g_dual(t, &e) - goal);
            let det = f.r * g.p - f.p * g.r;
            let dr = (f.p * g.v - g.p * f.v) / det;
            let dp = (g.r * f.v - f.r * g.v) / det;
            if !(dr.is_finite() && dp.is_finite()) {
                return Err(Fail::NoConvergence);
            }
            if dr.abs() <= step && dp.abs() <= tol {
                if same_sheet && f.r * self.m.fr_sign < 0.0 {
                    return Err(Fail::OtherBranch);
                }
                let length = dr.hypot(dp / self.p_scale());
                return Ok((self.m.point(e, p, (dr, dp), orient), length));
            }
            let room = r - self.m.rp;
            r += dr.clamp(-0.5 * room, room);
            p += dp.clamp(-0.2 * self.p_scale(), 0.2 * self.p_scale());
            if self.m.law == Law::Free {
                p = p.max(0.25 * (p - dp));
            }
        }
        Err(Fail::NoConvergence)
    }

    /// G = `goal` on the stored branch of `side` (through folds in p): in
    /// the first piece where G reaches the goal; an error where G turns
    /// back first or the branch ends first.
    fn solve_on_branch(
        &self,
        t: Target,
        goal: f64,
        value: f64,
        side: Side,
    ) -> Result<Point, ModelError> {
        let br = self.branch(side)?;
        let dir = self.dir(side != Side::Push);
        let n = br.pts.len();
        let s = goal.signum();
        for i in 0..n.saturating_sub(1) {
            let (a, b, seg) = (&br.pts[i], &br.pts[i + 1], br.segs[i]);
            let (ga, da) = self.g(t, a);
            let (gb, db) = self.g(t, b);
            if (ga - goal) * (gb - goal) <= 0.0 {
                return Ok(self.solve_piece(t, goal, seg, a, b, dir));
            }
            // G turning inside a piece: only a quantity the march does not
            // stop at (D or X on a push) can; it ends that control there.
            if !a.singular && da * s > 0.0 && db * s < 0.0 && i + 2 < n {
                let turn = self.refine(seg, a, b, dir, |pt| self.g(t, pt).1 * s);
                let (gt, _) = self.g(t, &turn);
                if (gt - goal) * s >= 0.0 {
                    return Ok(self.solve_piece(t, goal, seg, a, &turn, dir));
                }
                let unit = if t == Target::Force {
                    self.force_unit()
                } else {
                    self.length
                };
                return Err(ModelError::BeyondDomain {
                    quantity: self.quantity(t),
                    value,
                    limit: gt * unit,
                });
            }
        }
        Err(match &br.limit {
            Some(l) => self.limit_error(l, t, value),
            None => ModelError::BeyondDomain {
                quantity: self.quantity(t),
                value,
                limit: f64::NAN,
            },
        })
    }

    /// G = `goal` on piece `seg` between `a` and `b`, where G - goal
    /// changes sign: Newton on (R, p) from the chord, kept if it lands on
    /// the piece, else regula falsi along it.
    fn solve_piece(&self, t: Target, goal: f64, seg: Seg, a: &Point, b: &Point, dir: f64) -> Point {
        let (ga, _) = self.g(t, a);
        let (gb, _) = self.g(t, b);
        if gb == goal {
            return *b;
        }
        let th = ((goal - ga) / (gb - ga)).clamp(0.0, 1.0);
        let start = (a.e.r.v + th * (b.e.r.v - a.e.r.v), a.p + th * (b.p - a.p));
        let ub = self.seg_u(seg, a, b);
        if let Ok(pt) = self.newton2(t, goal, start, (a.tr, a.tp), seg == Seg::P) {
            let u = self.seg_u(seg, a, &pt);
            let slack = 1e-9 * ub.abs();
            let inside = u * ub.signum() >= -slack && u * ub.signum() <= ub.abs() + slack;
            let near = match seg {
                Seg::P => true,
                Seg::Arc => {
                    let off =
                        (pt.e.r.v - a.e.r.v - u * a.tr).hypot((pt.p - a.p - u * a.tp) / self.m.ps);
                    off <= MAX_TURN * ub.abs() + 1e-12
                }
            };
            if inside && near {
                return pt;
            }
        }
        let s = goal.signum();
        self.refine(seg, a, b, dir, |pt| (goal - self.g(t, pt).0) * s)
    }

    /// The first guess of p for G = `goal`: the tangent at f = 0, or for a
    /// free point contact (where dD/dp diverges) f = -2 pi sigma Rc^2 / R
    /// and dD ~ -(Rc^2 / R) ln(...), the logarithm taken as 2.5.
    fn first_guess(&self, t: Target, goal: f64, dir: f64) -> f64 {
        let zero = self.zero_point;
        if zero.singular {
            let e = &zero.e;
            let f_per_t = -TAU * e.sigma.v / e.r.v;
            match t {
                Target::Force => goal / f_per_t,
                _ => {
                    let k = if self.m.k_series > 0.0 {
                        f_per_t / self.m.k_series
                    } else {
                        0.0
                    };
                    goal / (-2.5 / e.r.v + k)
                }
            }
        } else {
            // dG/dp = (dG/ds) / (dp/ds).
            let (_, d) = self.g(t, &zero);
            let guess = zero.p + goal / (d / zero.tp);
            if (guess - zero.p) * dir > 0.0 && guess.is_finite() {
                guess
            } else {
                zero.p + dir * 0.05 * self.p_scale()
            }
        }
    }

    /// Solves for a target `value` (SI) of `t` on the branch from f = 0.
    fn solve(&self, t: Target, value: f64) -> Result<Option<Point>, ModelError> {
        let quantity = self.quantity(t);
        if !value.is_finite() {
            return Err(ModelError::InvalidInput {
                quantity,
                value,
                limit: "must be finite".into(),
            });
        }
        let unit = if t == Target::Force {
            self.force_unit()
        } else {
            self.length
        };
        let goal = value / unit;
        // A length below the resolution of G (D - D0 is a difference of two
        // lengths of order R0): the f = 0 state is the answer, within the
        // bound.
        if goal == 0.0 || (t != Target::Force && goal.abs() <= ROUNDING_DEFLECTION) {
            return Ok(None);
        }
        // A pull raises f; D and X rise with it unless the f = 0 state has
        // a negative stiffness (some scenes with K_A), where they fall.
        let pull = goal * self.lengthens(t) > 0.0;
        if pull && self.m.law == Law::Free {
            return Err(ModelError::FreeContactCannotPull { quantity, value });
        }
        let side = if pull { Side::Pull(t) } else { Side::Push };
        let dir = self.dir(pull);
        if let (Law::Adhesion { gamma }, Side::Pull(Target::Force)) = (self.m.law, side) {
            // Eq. 20 at the f = 0 state: f* within a fraction of a percent.
            let z = &self.zero;
            let estimate = PI * z.r * gamma * (1.0 - 0.5 * gamma / z.sigma);
            if goal > 0.9 * estimate {
                if let Some(l) = self.limit(side)? {
                    if l.kind == RouletteLimit::Unbinding && goal > l.point.e.force.v {
                        return Err(self.limit_error(&l, t, value));
                    }
                }
            }
        }
        // Fast: Newton on (R, p) from the tangent at f = 0; accepted only
        // on this side of f = 0, before any fold in p (F_R with its f = 0
        // sign, G still moving towards the goal) and with no limit breached
        // (otherwise it may have found another branch).
        let on_branch = |pt: &Point| {
            let (_, gd) = self.g(t, pt);
            (pt.p - self.zero_point.p) * dir > 0.0
                && gd * goal > 0.0
                && self.violation(side, pt).is_none()
        };
        let zero = &self.zero_point;
        let p = self.first_guess(t, goal, dir);
        let start = (zero.e.r.v + zero.dr_dp() * (p - zero.p), p);
        if let Ok(pt) = self.newton2(t, goal, start, (0.0, dir), true) {
            if on_branch(&pt) {
                return Ok(Some(pt));
            }
        }
        // Else on the branch walked to its first limit (once, cached):
        // the piece where G reaches the goal, Newton on (R, p) there.
        self.solve_on_branch(t, goal, value, side).map(Some)
    }

    pub(super) fn solve_from(
        &self,
        t: Target,
        value: f64,
        from: Option<&RouletteState>,
    ) -> Result<RouletteState, ModelError> {
        let warm = from.and_then(|s| s.warm.0).filter(|_| value.is_finite());
        let unit = if t == Target::Force {
            self.force_unit()
        } else {
            self.length
        };
        let goal = value / unit;
        let solved = match warm.and_then(|w| self.warm_step(t, goal, &w)) {
            Some(warm) => Some(warm),
            None => self.solve(t, value)?.map(|pt| (pt, NEWTON_STEP)),
        };
        Ok(match solved {
            Some((pt, step)) => {
                let mut s = self.state(&pt);
                s.newton_step = step;
                s.warm = Warm(Some(WarmPoint {
                    pt,
                    pull: goal * self.lengthens(t) > 0.0,
                }));
                s
            }
            None => self.zero_force(),
        })
    }

    /// G = `goal` by Newton on (R, p) from the tangent predictor at a
    /// previous solution `w`; None where the step leaves `w`'s side or
    /// piece of the branch, or is too long to trust (the cold solve decides
    /// there).
    fn warm_step(&self, t: Target, goal: f64, w: &WarmPoint) -> Option<(Point, f64)> {
        if goal == 0.0 || (goal * self.lengthens(t) > 0.0) != w.pull {
            return None;
        }
        let side = if w.pull { Side::Pull(t) } else { Side::Push };
        let from = &w.pt;
        let (gv, gd) = self.g(t, from);
        let ds = (goal - gv) / gd;
        if !(ds.is_finite() && ds.abs() <= WARM_REACH) {
            return None;
        }
        let start = (from.e.r.v + ds * from.tr, from.p + ds * from.tp);
        let (pt, step) = self
            .newton2_to(t, goal, start, (from.tr, from.tp), false, self.warm_step)
            .ok()?;
        let (_, gd_new) = self.g(t, &pt);
        let off = (pt.e.r.v - start.0).hypot((pt.p - start.1) / self.m.ps);
        let on_piece = gd_new * gd > 0.0
            && pt.handedness(self.m.ps) == from.handedness(self.m.ps)
            && off <= MAX_TURN * ds.abs() + 1e-9
            && self.violation(side, &pt).is_none();
        on_piece.then_some((pt, step))
    }
}
