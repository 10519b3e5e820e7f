//! Points on the branch and the branch walked from f = 0: pseudo-arclength
//! continuation in (R, p / ps), each side's first limit (the margins, their
//! crossings pinned down along the arc), the stored pieces, and the errors
//! of a target beyond a limit.

use std::f64::consts::PI;

use super::dual::Dual;
use super::model::{Eval, Fail, Law, Model};
use super::{
    Branch, Limit, Roulette, RouletteLimit, Seg, Side, Target, ARC_ITERATIONS, MARCH_STEP,
    MAX_STEPS, MAX_TURN, MIN_STEP, NEWTON_ITERATIONS, NEWTON_STEP, SINGULAR_STEP,
};
use crate::model::error::ModelError;

// The branch is the curve F(R, p) = 0 (F the area residual) through the
// f = 0 state. It is followed by pseudo-arclength in the plane (R, p / ps),
// ps the scale of the contact parameter, so that it passes folds in p
// (where F_R = 0 and dR/dp diverges) as easily as folds in f or D. Every
// point carries the branch's unit tangent in that plane, oriented in the
// direction of travel away from f = 0, so derivatives along the branch
// (dq/ds) have the sign of q's change along it.

/// A solved state: the area condition holds, all quantities carry their
/// derivatives, and (`tr`, `tp`) = (dR/ds, dp/ds) is the oriented unit
/// tangent of the branch (s the arc length in the (R, p / ps) plane).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Point {
    pub(super) p: f64,
    pub(super) tr: f64,
    pub(super) tp: f64,
    pub(super) e: Eval<Dual>,
    /// The f = 0 point of a free contact, where d/dp diverges (Rc = sqrt(p)).
    pub(super) singular: bool,
}

impl Point {
    /// The derivative of q along the branch: dq/ds = q_R dR/ds + q_p dp/ds.
    pub(super) fn total(&self, q: Dual) -> f64 {
        q.r * self.tr + q.p * self.tp
    }

    /// dR/dp along the branch (infinite at a fold in p).
    pub(super) fn dr_dp(&self) -> f64 {
        self.tr / self.tp
    }

    /// Which way along the branch the oriented tangent runs: +1 along the
    /// curve's own normal-rotated gradient (-F_p, F_R), -1 against it.
    /// That field is continuous along a regular piece of F = 0, through
    /// folds in p, f and D, so a step keeps the sign; two pieces that come
    /// close without meeting (an imperfect crossing, at fixed p two roots
    /// where F crosses zero opposite ways) have opposite signs there, so a
    /// step that jumps between them flips it.
    pub(super) fn handedness(&self, ps: f64) -> f64 {
        let f = self.e.residual;
        (self.tr * -f.p + self.tp * f.r / (ps * ps)).signum()
    }

    /// The same point with its tangent pointing towards increasing p when
    /// `sign` > 0 (decreasing when < 0).
    pub(super) fn towards(mut self, sign: f64) -> Point {
        if self.tp * sign < 0.0 {
            self.tr = -self.tr;
            self.tp = -self.tp;
        }
        self
    }
}

impl Model {
    /// The unit tangent (dR/ds, dp/ds) of F = 0 from F's derivatives,
    /// oriented to have a positive scalar product with `orient` (both in
    /// (dR, dp) components; the product taken in the (R, p / ps) plane).
    fn tangent(&self, f: Dual, orient: (f64, f64)) -> (f64, f64) {
        let ps = self.ps;
        // (dR, dp / ps) is proportional to (-F_p ps, F_R).
        let (a, b) = (-f.p * ps, f.r);
        let n = a.hypot(b);
        let (tr, tp) = (a / n, b / n * ps);
        if self.dot((tr, tp), orient) < 0.0 {
            (-tr, -tp)
        } else {
            (tr, tp)
        }
    }

    /// The scalar product of two (dR, dp) vectors in the (R, p / ps) plane.
    fn dot(&self, u: (f64, f64), v: (f64, f64)) -> f64 {
        u.0 * v.0 + u.1 * v.1 / (self.ps * self.ps)
    }

    /// A converged evaluation at (p, R) whose last Newton step (dr, dp) is
    /// applied to every quantity to first order, with its tangent.
    pub(super) fn point(
        &self,
        e: Eval<Dual>,
        p: f64,
        step: (f64, f64),
        orient: (f64, f64),
    ) -> Point {
        let (dr, dp) = step;
        let (tr, tp) = self.tangent(e.residual, orient);
        Point {
            p: p + dp,
            tr,
            tp,
            e: e.map(|q| Dual::new(q.v + q.r * dr + q.p * dp, q.r, q.p)),
            singular: false,
        }
    }

    /// Newton on the area residual in R at fixed p, from `r`; the tangent
    /// towards increasing p for `sign` > 0. Only roots where F rises with R
    /// as at f = 0 are accepted: continuation in p cannot pass a fold in p.
    pub(super) fn correct(&self, p: f64, mut r: f64, sign: f64) -> Result<Point, Fail> {
        let mut last_good: Option<f64> = None;
        for _ in 0..NEWTON_ITERATIONS {
            let e = match self.eval(Dual::new(p, 0.0, 1.0), Dual::new(r, 1.0, 0.0)) {
                Ok(e) => e,
                Err(err) => match last_good {
                    Some(g) => {
                        r = 0.5 * (r + g);
                        continue;
                    }
                    None => return Err(err),
                },
            };
            let f = e.residual;
            let dr = -f.v / f.r;
            if !dr.is_finite() {
                return Err(Fail::NoConvergence);
            }
            if dr.abs() <= NEWTON_STEP {
                if f.r * self.fr_sign < 0.0 {
                    return Err(Fail::OtherBranch);
                }
                return Ok(self.point(e, p, (dr, 0.0), (0.0, sign)));
            }
            last_good = Some(r);
            // Stay above R = Rp, where the tension diverges.
            let room = r - self.rp;
            r += dr.clamp(-0.5 * room, room);
        }
        Err(Fail::NoConvergence)
    }

    /// Continuation in p from a branch point to parameter `p` (tangent
    /// predictor, Newton corrector, the step halved where the corrector
    /// fails or lands far from the prediction); the tangents towards
    /// increasing p for `sign` > 0. Fails at a fold in p.
    pub(super) fn track(&self, from: &Point, p: f64, sign: f64) -> Result<Point, Fail> {
        let mut cur = *from;
        let mut h = p - from.p;
        let mut err = Fail::NoConvergence;
        for _ in 0..200 {
            if cur.p == p {
                return Ok(cur);
            }
            let next = if (p - cur.p).abs() <= h.abs() {
                p
            } else {
                cur.p + h
            };
            let guess = cur.e.r.v + cur.dr_dp() * (next - cur.p);
            match self.correct(next, guess, sign) {
                Ok(pt) if cur.singular || (pt.e.r.v - guess).abs() <= 0.05 * (guess - self.rp) => {
                    cur = pt;
                    h *= 2.0;
                    continue;
                }
                Ok(_) => {}
                Err(e) => err = e,
            }
            h *= 0.5;
            if h.abs() <= 1e-13 * (1.0 + p.abs()) {
                return Err(err);
            }
        }
        Err(err)
    }

    /// The pseudo-arclength corrector: the point of F = 0 on the line
    /// a . (x - x_from) = u (a in (dR, dp) components, the product in the
    /// (R, p / ps) plane), by Newton on [F; a . (x - x_from) - u] from
    /// `start`; its tangent oriented along `from`'s. Regular at folds in p
    /// (and in anything else) as long as a is not normal to the branch.
    fn arc(&self, from: &Point, a: (f64, f64), u: f64, start: (f64, f64)) -> Result<Point, Fail> {
        let (r0, p0) = (from.e.r.v, from.p);
        let (ar, ap) = (a.0, a.1 / (self.ps * self.ps));
        let (mut r, mut p) = start;
        for _ in 0..ARC_ITERATIONS {
            let e = self.eval(Dual::new(p, 0.0, 1.0), Dual::new(r, 1.0, 0.0))?;
            let f = e.residual;
            let h = ar * (r - r0) + ap * (p - p0) - u;
            let det = f.r * ap - f.p * ar;
            let mut dr = (h * f.p - f.v * ap) / det;
            let mut dp = (f.v * ar - h * f.r) / det;
            if !(dr.is_finite() && dp.is_finite()) {
                return Err(Fail::NoConvergence);
            }
            if dr.abs() <= NEWTON_STEP && dp.abs() <= NEWTON_STEP * self.ps {
                return Ok(self.point(e, p, (dr, dp), (from.tr, from.tp)));
            }
            // Stay above R = Rp and (free contact) at p >= 0.
            let room = r - self.rp;
            let mut scale: f64 = 1.0;
            if dr < -0.5 * room {
                scale = scale.min(-0.5 * room / dr);
            }
            if self.law == Law::Free && p + dp < 0.0 {
                scale = scale.min(-0.75 * p / dp);
            }
            dr *= scale;
            dp *= scale;
            r += dr;
            p += dp;
        }
        Err(Fail::NoConvergence)
    }

    /// One step of length ds along the branch from `from` (tangent
    /// predictor, `arc` corrector), accepted only where the tangent turns
    /// by less than MAX_TURN, the corrector lands near the prediction and
    /// the handedness holds: a step that jumps to another part of the curve
    /// is refused.
    fn step(&self, from: &Point, ds: f64) -> Result<Point, Fail> {
        let start = (from.e.r.v + ds * from.tr, from.p + ds * from.tp);
        let pt = self.arc(from, (from.tr, from.tp), ds, start)?;
        let turn = self.dot((from.tr, from.tp), (pt.tr, pt.tp));
        let off = (pt.e.r.v - start.0).hypot((pt.p - start.1) / self.ps);
        let same_piece = from.singular || pt.handedness(self.ps) == from.handedness(self.ps);
        if turn >= MAX_TURN.cos() && off <= MAX_TURN * ds && same_piece {
            Ok(pt)
        } else {
            Err(Fail::NoConvergence)
        }
    }
}

impl Roulette {
    /// Rc - R sin(psi_c) / 2: >= 0 on the larger root of Eq. 19.
    fn unbinding_margin(e: &Eval<Dual>) -> f64 {
        e.rc.v - 0.5 * e.r.v * e.sin_c.v
    }

    /// The quantities that must stay positive on `side`, each with the limit
    /// it marks (derivatives along the branch taken in the direction of
    /// travel away from f = 0: `pt`'s tangent must point that way).
    fn margins(&self, side: Side, pt: &Point) -> [(RouletteLimit, f64); 4] {
        let e = &pt.e;
        let none = (RouletteLimit::BranchEnd, f64::INFINITY);
        let projection = (RouletteLimit::ProjectionExhausted, e.lp.v - self.m.rp);
        // sin(psi_p) reaching 1: the equator at the pipette mouth, beyond which
        // the meridian no longer reaches Rp with rho shrinking.
        let equator = (RouletteLimit::EquatorAtMouth, 1.0 - e.face.v);
        match (side, self.m.law) {
            (Side::Push, law) => [
                (RouletteLimit::PipetteFace, e.face.v),
                projection,
                match law {
                    Law::Fixed { .. } => (RouletteLimit::RodWrap, pt.p + 0.5 * PI),
                    _ => none,
                },
                // The pushing force turning: the most negative force reached
                // (a thin rod's force has its minimum just before it wraps),
                // D turning (beyond it, with f still falling, the states are
                // unstable under force control too), or R within RIGID of
                // Rp, where the tension diverges.
                {
                    let turns = -pt.total(e.force);
                    let shortens = -self.lengthens(Target::Deflection) * pt.total(e.d);
                    let rigid = e.r.v / self.m.rp - 1.0 - crate::model::solver::RIGID;
                    (RouletteLimit::BranchEnd, turns.min(shortens).min(rigid))
                },
            ],
            (Side::Pull(t), Law::Fixed { .. }) => [
                projection,
                // psi_c past 180 deg; under force control also D turning
                // before the fold (a soft cell), the end of stable states.
                (
                    RouletteLimit::BranchEnd,
                    if t == Target::Force {
                        (PI - pt.p).min(self.lengthens(Target::Deflection) * pt.total(e.d))
                    } else {
                        PI - pt.p
                    },
                ),
                if t == Target::Force {
                    (RouletteLimit::ForceMaximum, pt.total(e.force))
                } else {
                    (
                        RouletteLimit::BranchEnd,
                        self.lengthens(t) * self.g(t, pt).1,
                    )
                },
                equator,
            ],
            // Adhesion. The force itself peaks a hair before Rc = R sin(psi_c) / 2
            // (R moves along the branch); force-controlled pulls still end at
            // f* of Eq. 20, so only the unbinding margin bounds them.
            (Side::Pull(t), _) => [
                projection,
                (RouletteLimit::Unbinding, Roulette::unbinding_margin(e)),
                if t == Target::Force {
                    (
                        RouletteLimit::BranchEnd,
                        self.lengthens(Target::Deflection) * pt.total(e.d),
                    )
                } else {
                    (
                        RouletteLimit::BranchEnd,
                        self.lengthens(t) * self.g(t, pt).1,
                    )
                },
                equator,
            ],
        }
    }

    /// The first limit of `side` along the branch from f = 0 (cached).
    pub(super) fn limit(&self, side: Side) -> Result<Option<Limit>, ModelError> {
        Ok(self.branch(side)?.limit)
    }

    /// The branch of `side` walked from f = 0 to its first limit (cached).
    pub(super) fn branch(&self, side: Side) -> Result<&Branch, ModelError> {
        let slot = match side {
            Side::Push => 0,
            Side::Pull(Target::Force) => 1,
            Side::Pull(Target::Deflection) => 2,
            Side::Pull(Target::Displacement) => 3,
        };
        self.branches[slot]
            .get_or_init(|| self.march(side))
            .as_ref()
            .map_err(Clone::clone)
    }

    /// Walks the branch from f = 0 in the direction of `side` by
    /// pseudo-arclength continuation in (R, p / ps) until a margin changes
    /// sign, then pins the crossing down. Folds in p, f or D are passed
    /// like any other point; only a margin (or the end of the meridians,
    /// where no step however short finds a state) ends the walk.
    fn march(&self, side: Side) -> Result<Branch, ModelError> {
        let pull = side != Side::Push;
        let mut br = Branch::default();
        if pull && self.m.law == Law::Free {
            return Ok(br);
        }
        let dir = self.dir(pull);
        let ds_max = MARCH_STEP / if self.m.law == Law::Free { 0.4 } else { 1.0 };
        let mut cur = self.start(pull);
        let mut m_cur = self.margins(side, &cur);
        br.pts.push(cur);
        let mut ds = ds_max;
        let mut grow = true;
        for _ in 0..MAX_STEPS {
            let (seg, next) = if cur.singular {
                // A free contact's f = 0 point: a short first piece in p
                // (folds in p come much later), then arc length from its
                // end, the steps growing from the same length.
                ds = SINGULAR_STEP;
                let p_next = cur.p + dir * ds * self.m.ps;
                match self.m.track(&cur, p_next, dir) {
                    Ok(pt) => (Seg::P, pt),
                    // p itself can fold within the first piece (a contact
                    // a few hundredths of R0 wide whose p turns back): from
                    // the last point trackable in p the arc length goes on,
                    // and only where it cannot either does the branch end.
                    Err(_) => {
                        let end = self.branch_end(cur, p_next, dir);
                        if end.singular || end.p == cur.p {
                            br.segs.push(Seg::P);
                            br.pts.push(end);
                            br.limit = Some(Limit {
                                kind: RouletteLimit::BranchEnd,
                                point: end,
                            });
                            return Ok(br);
                        }
                        (Seg::P, end)
                    }
                }
            } else {
                match self.m.step(&cur, ds) {
                    Ok(pt) => (Seg::Arc, pt),
                    Err(_) => {
                        ds *= 0.5;
                        grow = false;
                        if ds < MIN_STEP {
                            // No state however close beyond `cur`: the
                            // meridians end there. Pulls end so where
                            // sin(psi_p) reaches 1 (it cannot pass 1: the
                            // pipette lies in [rho_-, rho_+]), the pipette
                            // at the equator (rho_+ = Rp) or, for a contact
                            // wider than the pipette, at the neck (rho_- =
                            // Rp); f, D and psi_c all turn there, so a
                            // glued pull under force control has its f_max.
                            let mouth = pull && 1.0 - cur.e.face.v <= 1e-9;
                            let kind = match (side, self.m.law) {
                                (Side::Pull(Target::Force), Law::Fixed { .. }) if mouth => {
                                    RouletteLimit::ForceMaximum
                                }
                                _ if mouth => RouletteLimit::EquatorAtMouth,
                                _ => RouletteLimit::BranchEnd,
                            };
                            br.limit = Some(Limit { kind, point: cur });
                            return Ok(br);
                        }
                        continue;
                    }
                }
            };
            let m_next = self.margins(side, &next);
            let mut best: Option<(f64, Limit)> = None;
            for i in 0..4 {
                if m_cur[i].1 > 0.0 && m_next[i].1 <= 0.0 {
                    let point =
                        self.refine(seg, &cur, &next, dir, |pt| self.margins(side, pt)[i].1);
                    let u = self.seg_u(seg, &cur, &point).abs();
                    if best.as_ref().is_none_or(|(b, _)| u < *b) {
                        best = Some((
                            u,
                            Limit {
                                kind: m_cur[i].0,
                                point,
                            },
                        ));
                    }
                }
            }
            br.segs.push(seg);
            if let Some((_, l)) = best {
                br.pts.push(l.point);
                br.limit = Some(l);
                return Ok(br);
            }
            br.pts.push(next);
            cur = next;
            m_cur = m_next;
            if grow {
                ds = (2.0 * ds).min(ds_max);
            }
            grow = true;
        }
        Ok(br)
    }

    /// The last point trackable in p between `good` and `bad` (bisection).
    fn branch_end(&self, mut good: Point, mut bad: f64, dir: f64) -> Point {
        for _ in 0..60 {
            let mid = 0.5 * (good.p + bad);
            if mid == good.p || mid == bad {
                break;
            }
            match self.m.track(&good, mid, dir) {
                Ok(pt) => good = pt,
                Err(_) => bad = mid,
            }
        }
        good
    }

    /// The parameter of `pt` on piece `seg` from `a`: p - p_a, or the arc
    /// length t_a . (x - x_a).
    pub(super) fn seg_u(&self, seg: Seg, a: &Point, pt: &Point) -> f64 {
        match seg {
            Seg::P => pt.p - a.p,
            Seg::Arc => self.m.dot((a.tr, a.tp), (pt.e.r.v - a.e.r.v, pt.p - a.p)),
        }
    }

    /// The branch point at parameter u of piece `seg` from `a`, started
    /// from the bracket points `lo` and `hi` (with their parameters) nearest
    /// to it.
    fn seg_at(
        &self,
        seg: Seg,
        a: &Point,
        u: f64,
        lo: (&Point, f64),
        hi: Option<(&Point, f64)>,
        dir: f64,
    ) -> Result<Point, Fail> {
        match seg {
            Seg::P => {
                let from = match hi {
                    Some((h, uh)) if (u - uh).abs() < (u - lo.1).abs() => h,
                    _ => lo.0,
                };
                self.m.track(from, a.p + u, dir)
            }
            Seg::Arc => {
                // The chord between the bracket points meets the constraint
                // exactly (both lie on it).
                let (l, ul) = lo;
                let start = match hi {
                    Some((h, uh)) => {
                        let th = (u - ul) / (uh - ul);
                        (l.e.r.v + th * (h.e.r.v - l.e.r.v), l.p + th * (h.p - l.p))
                    }
                    None => (l.e.r.v + (u - ul) * a.tr, l.p + (u - ul) * a.tp),
                };
                self.m.arc(a, (a.tr, a.tp), u, start)
            }
        }
    }

    /// The zero of `m` on piece `seg` between its first point `a0` (m > 0)
    /// and `b` (m <= 0), by Illinois regula falsi in the piece's parameter;
    /// where no state is found the interval is bisected, counting such
    /// points as beyond the zero.
    pub(super) fn refine(
        &self,
        seg: Seg,
        a0: &Point,
        b: &Point,
        dir: f64,
        m: impl Fn(&Point) -> f64,
    ) -> Point {
        let (mut a, mut ua, mut ma) = (*a0, 0.0, m(a0));
        let (mut ub, mut mb, mut bpt) = (self.seg_u(seg, a0, b), m(b), Some(*b));
        let scale = match seg {
            Seg::P => self.p_scale().max(a0.p.abs()),
            Seg::Arc => 1.0,
        };
        let mut side = 0;
        for _ in 0..200 {
            if (ub - ua).abs() <= 1e-15 * scale {
                break;
            }
            let mut u = if mb.is_finite() {
                (ua * mb - ub * ma) / (mb - ma)
            } else {
                0.5 * (ua + ub)
            };
            if !((u - ua) * (u - ub) < 0.0) {
                u = 0.5 * (ua + ub);
            }
            let hi = bpt.as_ref().map(|p| (p, ub));
            match self.seg_at(seg, a0, u, (&a, ua), hi, dir) {
                Ok(c) => {
                    let mc = m(&c);
                    if mc == 0.0 {
                        return c;
                    }
                    if mc > 0.0 {
                        (a, ua, ma) = (c, u, mc);
                        if side == 1 {
                            mb *= 0.5;
                        }
                        side = 1;
                    } else {
                        (ub, mb, bpt) = (u, mc, Some(c));
                        if side == -1 {
                            ma *= 0.5;
                        }
                        side = -1;
                    }
                }
                Err(_) => {
                    (ub, mb, bpt) = (u, f64::NAN, None);
                    side = 0;
                }
            }
        }
        match bpt {
            Some(b) if m(&b).abs() < m(&a).abs() => b,
            _ => a,
        }
    }

    /// The limit of `side` breached at `pt`, if any.
    pub(super) fn violation(&self, side: Side, pt: &Point) -> Option<RouletteLimit> {
        const SLACK: f64 = -1e-12;
        self.margins(side, pt)
            .iter()
            .find(|(_, m)| *m < SLACK)
            .map(|(k, _)| *k)
    }

    /// The limits no state may breach whatever is controlled (for
    /// [`Roulette::at_contact_parameter`]).
    pub(super) fn hard_violation(&self, pt: &Point) -> Option<Side> {
        const SLACK: f64 = -1e-12;
        let e = &pt.e;
        let pull = (pt.p - self.zero_point.p) * self.dir(true) > 0.0;
        let side = if pull {
            Side::Pull(Target::Deflection)
        } else {
            Side::Push
        };
        let breached = match self.m.law {
            Law::Fixed { .. } => pt.p < -0.5 * PI || pt.p > PI,
            Law::Adhesion { .. } => Roulette::unbinding_margin(e) < SLACK,
            Law::Free => false,
        } || e.face.v < SLACK
            || e.lp.v - self.m.rp < SLACK;
        breached.then_some(side)
    }

    /// The error for a target beyond `limit` (`value` in SI).
    pub(super) fn limit_error(&self, limit: &Limit, t: Target, value: f64) -> ModelError {
        let quantity = self.quantity(t);
        let unit = if t == Target::Force {
            self.force_unit()
        } else {
            self.length
        };
        let at = self.g(t, &limit.point).0 * unit;
        let force_at = limit.point.e.force.v * self.force_unit();
        let rp = self.m.rp * self.length;
        match limit.kind {
            RouletteLimit::PipetteFace if self.m.law == Law::Free => ModelError::PushLimit {
                quantity,
                value,
                limit: at,
                pipette_radius: rp,
            },
            RouletteLimit::PipetteFace => ModelError::InvalidInput {
                quantity,
                value,
                limit: format!(
                    "past the pipette-face limit {quantity} = {at:e}: there sin(psi_p) = Rp/R + c/Rp \
                     (Eq. 11 at the pipette) reaches 0 and the membrane lies on the pipette's front \
                     face (contact radius {:e} m, Rp = {rp:e} m)",
                    limit.point.e.rc.v * self.length
                ),
            },
            RouletteLimit::RodWrap => ModelError::IndentationLimit {
                quantity,
                value,
                limit: at,
            },
            RouletteLimit::ProjectionExhausted => ModelError::ProjectionExhausted {
                quantity,
                value,
                projection_length: limit.point.e.lp.v * self.length,
                pipette_radius: rp,
            },
            RouletteLimit::ForceMaximum => ModelError::BeyondForceMaximum {
                force: value,
                force_maximum: force_at,
            },
            RouletteLimit::Unbinding => ModelError::BeyondUnbinding {
                force: if t == Target::Force { value } else { f64::NAN },
                unbinding_force: force_at,
            },
            // X = dD + f/k turning past the force maximum: the cell and
            // the transducer snap through (the shooting's error, too).
            RouletteLimit::BranchEnd
                if t == Target::Displacement
                    && self.m.k_series > 0.0
                    && force_at > 0.0
                    && self.state(&limit.point).stiffness < 0.0 =>
            {
                ModelError::SnapThrough {
                    displacement: value,
                    limit: at,
                    series_stiffness: self.scene.series_stiffness,
                }
            }
            RouletteLimit::BranchEnd | RouletteLimit::EquatorAtMouth => ModelError::BeyondDomain {
                quantity,
                value,
                limit: at,
            },
        }
    }
}
