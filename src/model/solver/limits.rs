//! The scene's limits and domain checks: the limits walked once from f = 0
//! (push and pull, their ends, snap-through), the checks of a target
//! against them, and of a solution against the experiment's domain.

use std::f64::consts::PI;

use super::march::{rate, Gauge, MarchEnd};
use super::{Limit, LimitKind, Solver, RIGID};
use crate::model::error::ModelError;
use crate::model::shooting::{ContactLaw, Solution, Target};

/// The limits in model units, so that every pressure of a scene whose shape
/// scales with dp shares them.
#[derive(Debug)]
pub(super) struct Limits {
    pub(super) pull: Option<(LimitKind, Solution)>,
    pub(super) push: Option<(LimitKind, Solution)>,
    /// The largest deflection with a solution on the pulling side past
    /// the fold (fixed contact only), and what ends it there.
    pub(super) pull_end: Option<Solution>,
    pub(super) pull_end_kind: Option<LimitKind>,
    /// Adhesion: where the force turns before the unbinding bound, the
    /// branch's own maximum (a little above f* of Eq. 20).
    pub(super) pull_maximum: Option<Solution>,
    /// Where D turns on the pushing side before the push limit (a soft or
    /// wide cell): deflection control ends there, force control goes on to
    /// the limit.
    pub(super) push_end: Option<Solution>,
}

impl Solver {
    /// The scene's force range: errors for a force beyond f_max, f* or the
    /// push limit; the limit state itself for a force exactly at one.
    pub(super) fn check_force_limits(&self, force: f64) -> Result<(), ModelError> {
        if force > 0.0 {
            if let Some(limit) = self.force_limit() {
                let most = self.force_maximum().map_or(limit.state.force, |s| s.force);
                if force > most {
                    return Err(match limit.kind {
                        LimitKind::Unbinding => ModelError::BeyondUnbinding {
                            force,
                            unbinding_force: limit.state.force,
                        },
                        LimitKind::EquatorAtMouth => ModelError::EquatorAtMouth {
                            quantity: "force",
                            value: force,
                            limit: limit.state.force,
                        },
                        LimitKind::ProjectionEnd => ModelError::ProjectionExhausted {
                            quantity: "force",
                            value: force,
                            projection_length: limit.state.projection_length,
                            pipette_radius: self.scene.cell.pipette_radius,
                        },
                        _ => ModelError::BeyondForceMaximum {
                            force,
                            force_maximum: limit.state.force,
                        },
                    });
                }
            }
        } else if let Some(limit) = self.push_limit() {
            if force < limit.state.force {
                return Err(self.push_limit_error("force", force, &limit));
            }
        }
        Ok(())
    }

    /// X (m) lies before the end of displacement control on its side (the
    /// push's end, or the glued pull's), so a state must exist there.
    pub(super) fn within_displacement_control(&self, displacement: f64) -> bool {
        if displacement < 0.0 {
            self.displacement_end_state()
                .is_none_or(|end| displacement > end.displacement)
        } else {
            self.pull_end().is_none_or(|end| displacement < end)
        }
    }

    /// A solution the equations allow but the experiment does not: the
    /// projection run out of the pipette, the membrane past the pipette's
    /// front face, a rod wrapped by the membrane, an adhesive contact below
    /// R_c*.
    pub(super) fn check_domain(
        &self,
        sol: &Solution,
        quantity: &'static str,
        value: f64,
    ) -> Result<(), ModelError> {
        let s = &sol.shot;
        let rp = self.problem.pipette_radius;
        let at = |l: Option<Limit>| {
            l.map(|l| {
                if quantity == "force" {
                    l.state.force
                } else {
                    l.state.displacement
                }
            })
            .unwrap_or(f64::NAN)
        };
        if s.projection_length < rp {
            return Err(ModelError::ProjectionExhausted {
                quantity,
                value,
                projection_length: s.projection_length * self.length,
                pipette_radius: self.scene.cell.pipette_radius,
            });
        }
        if s.x[0] < rp * (1.0 + RIGID) {
            return Err(ModelError::BeyondDomain {
                quantity,
                value,
                limit: at(self.push_limit()),
            });
        }
        if s.pipette_angle() < 0.5 * PI {
            return Err(ModelError::EquatorAtMouth {
                quantity,
                value,
                limit: if quantity == "force" {
                    at(self.force_limit())
                } else {
                    self.pull_end().unwrap_or(f64::NAN)
                },
            });
        }
        if s.pipette_angle() > PI {
            return Err(ModelError::PushLimit {
                quantity,
                value,
                limit: at(self.push_limit()),
                pipette_radius: self.scene.cell.pipette_radius,
            });
        }
        match self.problem.contact {
            ContactLaw::Fixed { .. } if s.contact_angle < -0.5 * PI => {
                Err(ModelError::IndentationLimit {
                    quantity,
                    value,
                    limit: at(self.push_limit()),
                })
            }
            ContactLaw::Fixed { .. } if s.contact_angle > PI => Err(ModelError::BeyondDomain {
                quantity,
                value,
                limit: if quantity == "force" {
                    at(self.force_limit())
                } else {
                    self.pull_end().unwrap_or(f64::NAN)
                },
            }),
            ContactLaw::Fixed { .. } => Ok(()),
            ContactLaw::Adhesion { .. }
                if s.contact_radius < 0.5 * s.x[0] * s.contact_angle.sin() =>
            {
                Err(ModelError::BeyondUnbinding {
                    force: s.force * self.force_unit(),
                    unbinding_force: self
                        .force_limit()
                        .map(|l| l.state.force)
                        .unwrap_or(f64::NAN),
                })
            }
            _ => Ok(()),
        }
    }

    pub(super) fn snap_error(&self, displacement: f64) -> ModelError {
        ModelError::SnapThrough {
            displacement,
            limit: self
                .snap_through()
                .map(|l| l.state.displacement)
                .unwrap_or(f64::NAN),
            series_stiffness: self.scene.series_stiffness,
        }
    }

    pub(super) fn push_limit_error(
        &self,
        quantity: &'static str,
        value: f64,
        limit: &Limit,
    ) -> ModelError {
        let at = if quantity == "force" {
            limit.state.force
        } else {
            limit.state.displacement
        };
        match limit.kind {
            LimitKind::IndentationLimit => ModelError::IndentationLimit {
                quantity,
                value,
                limit: at,
            },
            LimitKind::ProjectionEnd => ModelError::ProjectionExhausted {
                quantity,
                value,
                projection_length: limit.state.projection_length,
                pipette_radius: self.scene.cell.pipette_radius,
            },
            LimitKind::BranchEnd => ModelError::BeyondDomain {
                quantity,
                value,
                limit: at,
            },
            _ => ModelError::PushLimit {
                quantity,
                value,
                limit: at,
                pipette_radius: self.scene.cell.pipette_radius,
            },
        }
    }

    pub(super) fn find_snap(&self) -> Option<Solution> {
        let compliance = self.series_compliance();
        if compliance == 0.0 || !matches!(self.problem.contact, ContactLaw::Fixed { .. }) {
            return None;
        }
        let (LimitKind::ForceMaximum, fold) = self.limits().pull.as_ref()? else {
            return None;
        };
        // From the fold on, along the way D grows; dX/ds = dD/ds + (df/ds)/k
        // is > 0 at the fold (df/ds = 0) and < 0 where D itself turns.
        let dir = fold.tangent;
        let snap = |s: &Solution, d: &[f64; 3]| {
            rate(
                &(s.linearization.extension + s.linearization.force * compliance),
                d,
            )
        };
        let grows = |s: &Solution, d: &[f64; 3]| rate(&s.linearization.extension, d);
        // The branch's own ends come first where it reaches Lp = Rp or the
        // mouth before X turns (a fold at the mouth itself, say): no snap.
        let rp = self.problem.pipette_radius;
        let projection = |s: &Solution, _: &[f64; 3]| s.shot.projection_length - rp;
        let equator = |s: &Solution, _: &[f64; 3]| s.shot.pipette_angle() - 0.5 * PI;
        let stops: [Gauge; 4] = [&snap, &grows, &projection, &equator];
        match self.march(fold, dir, &stops, &[], false).end {
            MarchEnd::Crossed(0 | 1, s, _) => Some(s),
            _ => None,
        }
    }

    pub(super) fn limits(&self) -> &Limits {
        self.limits.get_or_init(|| self.find_limits())
    }

    /// +1 when pulling lengthens the cell at f = 0 (k0 >= 0), -1 for an
    /// unstable f = 0 state. Read from the stiffness, not from dD/ds there:
    /// at a free point contact the linearization is singular.
    pub(super) fn lengthens_when_pulled(&self) -> f64 {
        if self.zero.stiffness < 0.0 {
            -1.0
        } else {
            1.0
        }
    }

    /// The direction along the family at f = 0 in which the force grows
    /// (`pull`) or falls: read off a short step, since at f = 0 the force's
    /// gradient can be as small as its finite-difference noise (a tiny
    /// adhesive contact, a point contact).
    pub(super) fn direction_from_zero(&self, pull: bool) -> [f64; 3] {
        let t = self.zero.tangent;
        let minus = [-t[0], -t[1], -t[2]];
        let mut ds = 1e-3;
        while ds > 1e-9 {
            for d in [t, minus] {
                if let Ok(s) = self.arc_step(&self.zero, d, ds) {
                    if s.shot.force != 0.0 {
                        return if (s.shot.force > 0.0) == pull {
                            d
                        } else {
                            d.map(|v| -v)
                        };
                    }
                }
            }
            ds *= 0.1;
        }
        let up = rate(&self.zero.linearization.force, &t) >= 0.0;
        if up == pull {
            t
        } else {
            minus
        }
    }

    fn find_limits(&self) -> Limits {
        let rp = self.problem.pipette_radius;
        let projection = |s: &Solution, _: &[f64; 3]| s.shot.projection_length - rp;
        let equator = |s: &Solution, _: &[f64; 3]| s.shot.pipette_angle() - 0.5 * PI;
        let (push, push_end) = self.walk_push();
        let mut limits = Limits {
            push,
            pull: None,
            pull_end: None,
            pull_end_kind: None,
            pull_maximum: None,
            push_end,
        };
        match self.problem.contact {
            ContactLaw::Fixed { .. } => {
                // The pull: f rises to the fold (f_max, a note), the march
                // goes on to where D turns (the end of deflection control),
                // or the projection runs out, or psi_c passes 180 deg.
                let dir = self.direction_from_zero(true);
                let sd = self.lengthens_when_pulled();
                let fold = |s: &Solution, d: &[f64; 3]| rate(&s.linearization.force, d);
                let end =
                    move |s: &Solution, d: &[f64; 3]| sd * rate(&s.linearization.extension, d);
                let turned = |s: &Solution, _: &[f64; 3]| PI - s.shot.contact_angle;
                // Force control ends at the fold, deflection control where D
                // turns (after the fold, as a rule). Where D turns first (a
                // soft cell) both end there: beyond, the states are unstable
                // under force control too.
                let m = self.march(
                    &self.zero,
                    dir,
                    &[&end, &projection, &equator, &turned],
                    &[&fold],
                    false,
                );
                let fold = m.notes.into_iter().next().flatten();
                let stopped = match m.end {
                    MarchEnd::Crossed(k, s, _) => Some((k, s)),
                    _ => None,
                };
                limits.pull = match (fold, &stopped) {
                    (Some(f), _) => Some((LimitKind::ForceMaximum, f)),
                    (None, Some((0, s))) => Some((LimitKind::BranchEnd, s.clone())),
                    (None, Some((1, s))) => Some((LimitKind::ProjectionEnd, s.clone())),
                    (None, Some((2, s))) => Some((LimitKind::EquatorAtMouth, s.clone())),
                    _ => None,
                };
                limits.pull_end_kind = stopped.as_ref().map(|(k, _)| match k {
                    1 => LimitKind::ProjectionEnd,
                    2 => LimitKind::EquatorAtMouth,
                    _ => LimitKind::BranchEnd,
                });
                limits.pull_end = stopped.map(|(_, s)| s);
            }
            ContactLaw::Free => {}
            ContactLaw::Adhesion { .. } => {
                // The pull ends at R_c* (Eq. 21: Rc = R sin(psi_c) / 2, the
                // two roots of Eq. 19 meet and f = f*), or where the
                // projection runs out first.
                let dir = self.direction_from_zero(true);
                let unbinding = |s: &Solution, _: &[f64; 3]| {
                    s.shot.x[2] - 0.5 * s.shot.x[0] * s.shot.contact_angle.sin()
                };
                // D turning first (a soft cell) ends the branch too.
                let sd = self.lengthens_when_pulled();
                let end =
                    move |s: &Solution, d: &[f64; 3]| sd * rate(&s.linearization.extension, d);
                // The force can turn before R_c* (R and sigma of Eq. 20
                // move along the branch): noted, the branch's maximum.
                let fold = |s: &Solution, d: &[f64; 3]| rate(&s.linearization.force, d);
                let m = self.march(
                    &self.zero,
                    dir,
                    &[&unbinding, &projection, &equator, &end],
                    &[&fold],
                    false,
                );
                limits.pull_maximum = m.notes.into_iter().next().flatten();
                limits.pull = match m.end {
                    MarchEnd::Crossed(0, s, _) => {
                        // Polish onto Eq. 21 itself.
                        let u = self
                            .problem
                            .solve(Target::UnbindingBound, s.shot.x, self.tol, Some(&s))
                            .unwrap_or(s);
                        Some((LimitKind::Unbinding, u))
                    }
                    MarchEnd::Crossed(1, s, _) => Some((LimitKind::ProjectionEnd, s)),
                    MarchEnd::Crossed(2, s, _) => Some((LimitKind::EquatorAtMouth, s)),
                    MarchEnd::Crossed(_, s, _) => Some((LimitKind::BranchEnd, s)),
                    _ => None,
                };
            }
        }
        limits
    }

    /// Walks the pushing branch for the limit of force control, the first
    /// of: the pipette face (psi_p = 180 deg), the rod wrapped (glued, psi_c
    /// = -90 deg), the projection run out (Lp = Rp), R within RIGID of Rp,
    /// or the pushing force turning; and for the end of deflection control,
    /// where D turns (before or after the force does) or the same stops.
    fn walk_push(&self) -> (Option<(LimitKind, Solution)>, Option<Solution>) {
        let sd = self.lengthens_when_pulled();
        let end = move |s: &Solution, d: &[f64; 3]| -sd * rate(&s.linearization.extension, d);
        self.march_push(&end)
    }

    /// The push march (see [`Solver::walk_push`]) with `end` the gauge of
    /// the controlled quantity turning (D, or X with a series spring): the
    /// limit of force control, and the end of that control.
    pub(super) fn march_push(
        &self,
        end: Gauge,
    ) -> (Option<(LimitKind, Solution)>, Option<Solution>) {
        let rp = self.problem.pipette_radius;
        let dir = self.direction_from_zero(false);
        let face = |s: &Solution, _: &[f64; 3]| PI - s.shot.pipette_angle();
        let glued = matches!(self.problem.contact, ContactLaw::Fixed { .. });
        let wrap = move |s: &Solution, _: &[f64; 3]| {
            if glued {
                s.shot.contact_angle + 0.5 * PI
            } else {
                f64::INFINITY
            }
        };
        let projection = |s: &Solution, _: &[f64; 3]| s.shot.projection_length - rp;
        // A cell nearly as wide as the pipette can stiffen without bound:
        // R falls towards Rp, the tension (Eq. 12) and the force diverge
        // while the shape tends to a fixed one. The branch is cut where R
        // is within RIGID of Rp, far beyond any membrane's lysis tension.
        let rigid = move |s: &Solution, _: &[f64; 3]| s.shot.x[0] - rp * (1.0 + RIGID);
        // Where the pushing force itself turns (a soft, wide cell can do
        // that; a thin rod just before it wraps) the most negative force is
        // reached: force control ends there, deflection control may go on.
        let turns = |s: &Solution, d: &[f64; 3]| -rate(&s.linearization.force, d);
        // D turning ends deflection control; beyond it, with f still
        // falling, the states are unstable under force control too (dD/df
        // = D_q' H^-1 D_q changes sign only where H is indefinite): the push
        // ends at the first of the two turns. With a spring in series `end`
        // is X turning instead, noted on the way (it may come first).
        let sd = self.lengthens_when_pulled();
        let d_turns = move |s: &Solution, d: &[f64; 3]| -sd * rate(&s.linearization.extension, d);
        let kinds = [
            LimitKind::PushLimit,
            LimitKind::IndentationLimit,
            LimitKind::ProjectionEnd,
            LimitKind::BranchEnd,
            LimitKind::BranchEnd,
            LimitKind::BranchEnd,
        ];
        let stops: [Gauge; 6] = [&face, &wrap, &projection, &rigid, &turns, &d_turns];
        let m = self.march(&self.zero, dir, &stops, &[end], false);
        let ended = m.notes.into_iter().next().flatten();
        let limit = match m.end {
            MarchEnd::Crossed(i, s, _) => Some((kinds[i], s)),
            // The march could go no further: the branch ends there.
            MarchEnd::Stuck(s) if s.shot.x != self.zero.shot.x => Some((LimitKind::BranchEnd, s)),
            _ => None,
        };
        let end = ended.or(limit.as_ref().map(|(_, s)| s.clone()));
        (limit, end)
    }
}
