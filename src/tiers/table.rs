//! The table tier's curve: [`Table`] built by the quadrature, every node
//! checked by the shooting, and its lookup (cubic Hermite, the bound).

use super::lookup::Piece;
use super::*;
use crate::model::ShapeGuess;

/// A force-deflection curve of one scene from the exact solver, with the
/// other outputs alongside, at the pressure it was built at.
#[derive(Clone, Debug)]
pub struct Table {
    /// The scene and pressure (Pa) it was built for.
    pub(super) scene: crate::model::ModelScene,
    pub(super) pressure: f64,
    /// R0 (m), the scale of its floors.
    pub(super) length: f64,
    pub(super) deflection: Vec<f64>,
    pub(super) force: Vec<f64>,
    pub(super) stiffness: Vec<f64>,
    pub(super) contact_radius: Vec<f64>,
    pub(super) tension: Vec<f64>,
    pub(super) curvature_radius: Vec<f64>,
    pub(super) projection_length: Vec<f64>,
    /// Node slopes d/dD of contact radius, tension, curvature radius and
    /// projection length (three-point), for their cubic Hermite interpolants.
    pub(super) slopes: [Vec<f64>; 4],
    /// Per interval: |Hermite - exact| at its midpoint (N).
    pub(super) midpoint_error: Vec<f64>,
    /// Per interval: max relative error of k_eq29 dD at its ends and midpoint.
    pub(super) linear_error: Vec<f64>,
    /// Relative error of the node values, and the deflection error (m)
    /// that the local stiffness turns into a force error: the exact tier's.
    pub(super) node_error: f64,
    pub(super) deflection_error: f64,
    /// The largest disagreement of the shooting with the quadrature over
    /// the nodes, relative to the force scale there (the table's target
    /// bounds it: a table beyond is refused).
    pub(super) cross_check: f64,
    /// k_eq29 at the build pressure: the floor of that stiffness.
    pub(super) k_linear: f64,
    /// The deflection range planned ([`table_range`]).
    pub(super) planned: (f64, f64),
    /// Why the table stops short of its planned low end and high end: a
    /// solve the build could not make there (the exact tier serves past).
    pub(super) cut: [Option<String>; 2],
    /// Per node, df/dtheta at fixed dD of the inputs with a sigma that need
    /// the closure (src/uncertainty.rs), at the build pressure; empty
    /// without sigmas. Interpolated linearly with the force.
    pub(super) uncertainty: Vec<CellDerivatives>,
    pub(super) build_time: Duration,
    /// The intervals ready for the sample path (src/tiers/lookup.rs).
    pub(super) pieces: Vec<Piece>,
    pub(super) hint: Hint,
}

/// Options of a table build.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableOptions {
    /// Target relative force error of the interpolation.
    pub target: f64,
    /// Nodes per side before refinement.
    pub initial_nodes: usize,
    pub max_nodes: usize,
    /// Test hook: the node of this index is put off by 1e-4 of its force
    /// before the cross-check (which must then refuse the table).
    #[doc(hidden)]
    pub corrupt_node: Option<usize>,
    /// Test hook: the shooting cannot check the nodes past this dD (m;
    /// below it when negative, above it when positive), as where it cannot
    /// follow the branch: the side must stop short there.
    #[doc(hidden)]
    pub uncheckable_past: Option<f64>,
}

impl Default for TableOptions {
    fn default() -> Self {
        TableOptions {
            target: 2e-7,
            initial_nodes: 32,
            max_nodes: 4000,
            corrupt_node: None,
            uncheckable_past: None,
        }
    }
}

/// Where one side of a table ends.
#[derive(Clone, Debug)]
pub(super) enum SideEnd {
    /// Short of a singular end (where dD turns, or the contact radius at
    /// the unbinding bound of Eq. 21: f(dD) has an infinite slope there,
    /// which no polynomial follows), solved at this deflection.
    Short(f64),
    /// At a limit that f(dD) reaches with a finite slope (the pipette face,
    /// the rod wrap, Lp = Rp, the equator at the mouth): the limit state
    /// itself, as the limit walk found it. A solve aimed at the limit's
    /// deflection lands a rounding past it, where the limit's own check
    /// refuses it.
    Limit(Box<RouletteState>),
}

impl SideEnd {
    pub(super) fn deflection(&self) -> f64 {
        match self {
            SideEnd::Short(d) => *d,
            SideEnd::Limit(s) => s.deflection,
        }
    }
}

/// The ends of a table's push side and pull side: the scene's whole branch,
/// short of the singular ends (the fixed-contact pull past its fold, where
/// dD turns; the push where dD or the force turns; the unbinding bound) and
/// at the limits themselves elsewhere.
pub(super) fn side_ends(q: &Roulette) -> (SideEnd, SideEnd) {
    use RouletteLimit as K;
    let push = match q.push_limit_kind().zip(q.push_limit()) {
        Some((K::PipetteFace | K::RodWrap | K::ProjectionExhausted, limit)) => {
            SideEnd::Limit(Box::new(limit))
        }
        Some((_, end)) => SideEnd::Short(0.999 * end.deflection),
        None => SideEnd::Short(0.0),
    };
    let scene = q.scene();
    if scene.contact == Contact::Free && scene.adhesion_energy == 0.0 {
        // A point contact at f = 0: f ~ dD / ln|dD| there, which no
        // polynomial follows; the last 1e-4 of the range is left to the
        // exact tier.
        let inner = 1e-4 * push.deflection();
        return (push, SideEnd::Short(inner));
    }
    let snap = match q.displacement_pull_limit() {
        Some((K::BranchEnd, s)) if scene.series_stiffness > 0.0 => Some(s),
        _ => None,
    };
    let pull = match (scene.contact, q.pull_limit(), q.deflection_pull_limit()) {
        // Past the fold the branch goes on smoothly to Lp = Rp or the
        // equator at the mouth (no spring in series to snap before).
        (
            Contact::Fixed,
            Some((K::ForceMaximum, _)),
            Some((K::ProjectionExhausted | K::EquatorAtMouth, end)),
        ) if snap.is_none() => SideEnd::Limit(Box::new(end)),
        (Contact::Fixed, Some((K::ForceMaximum, fold)), Some((_, end))) => {
            // With a transducer in series X turns at the snap: the table
            // stops short of it, where X is still monotone in dD.
            let end_d = snap.map(|s| s.deflection).unwrap_or(end.deflection);
            let fold_d = fold.deflection;
            SideEnd::Short(fold_d + 0.8 * (end_d - fold_d))
        }
        (_, Some((K::ProjectionExhausted | K::EquatorAtMouth, limit)), _) => {
            SideEnd::Limit(Box::new(limit))
        }
        // dD turns first (a soft cell).
        (Contact::Fixed, Some(_), Some((_, end))) => SideEnd::Short(0.999 * end.deflection),
        // The unbinding bound, or dD turning first.
        (Contact::Free, Some((_, limit)), _) => SideEnd::Short(0.999 * limit.deflection),
        _ => SideEnd::Short(0.0),
    };
    (push, pull)
}

/// The deflection range a table is planned to cover (see [`side_ends`]);
/// [`Table::range`] is what it covers, shorter where a side could not be
/// followed to its end.
pub fn table_range(q: &Roulette) -> (f64, f64) {
    let (push, pull) = side_ends(q);
    (push.deflection(), pull.deflection())
}

pub(super) struct Node {
    pub(super) state: RouletteState,
}

/// The shooting's state at deflection `d` warm-started from `from`, by way
/// of the halfway deflections (at most `depth` halvings) where the direct
/// continuation fails: a step near a sharp turn of the branch (a glued pull
/// with a spring in series near its snap) that a shorter one follows.
pub(super) fn solve_on_from(
    solver: &Solver,
    from: &State,
    d: f64,
    depth: u32,
) -> Result<State, ModelError> {
    match solver.solve_deflection(d, Some(from)) {
        Err(_) if depth > 0 => {
            let half = solve_on_from(solver, from, 0.5 * (from.deflection + d), depth - 1)?;
            solve_on_from(solver, &half, d, depth - 1)
        }
        result => result,
    }
}

/// The shooting's tolerance for checking a table of relative target
/// `target`: its own error (about 100 tol, measured) a decade below
/// the target, within what it can reach.
pub(super) fn check_tolerance(target: f64) -> f64 {
    (1e-3 * target).clamp(1e-12, 1e-8)
}

/// The exact tier's solver: the quadrature at the solve options'
/// tolerance (the same number as the shooting's integrator tolerance; the
/// quadrature takes at most 1e-4).
pub fn quadrature(
    scene: &crate::model::ModelScene,
    pressure: f64,
    options: SolveOptions,
) -> Result<Roulette, ModelError> {
    Roulette::with_tolerance(scene, pressure, options.tolerance.min(1e-4))
}

/// Slopes at the nodes of (x, y) from the parabola through each node and its
/// neighbours (one-sided at the ends).
pub(super) fn three_point_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| {
            if n < 2 {
                0.0
            } else if i == 0 {
                (y[1] - y[0]) / (x[1] - x[0])
            } else if i == n - 1 {
                (y[n - 1] - y[n - 2]) / (x[n - 1] - x[n - 2])
            } else {
                let (h0, h1) = (x[i] - x[i - 1], x[i + 1] - x[i]);
                let (s0, s1) = ((y[i] - y[i - 1]) / h0, (y[i + 1] - y[i]) / h1);
                (h1 * s0 + h0 * s1) / (h0 + h1)
            }
        })
        .collect()
}

pub(super) fn hermite(x: f64, x0: f64, x1: f64, y0: f64, y1: f64, d0: f64, d1: f64) -> (f64, f64) {
    let b = Basis::new(x, x0, x1);
    (b.value(y0, y1, d0, d1), b.slope(y0, y1, d0, d1))
}

/// The cubic Hermite basis at x in [x0, x1], made once for every column a
/// lookup interpolates.
pub(super) struct Basis {
    pub(super) h: f64,
    /// Weights of y0, h d0, y1, h d1 for the value; of y0, d0, y1, d1 for
    /// the slope.
    pub(super) value: [f64; 4],
    pub(super) slope: [f64; 4],
}

impl Basis {
    #[inline]
    pub(super) fn new(x: f64, x0: f64, x1: f64) -> Basis {
        let h = x1 - x0;
        let t = (x - x0) / h;
        let t2 = t * t;
        let t3 = t2 * t;
        Basis {
            h,
            value: [
                2.0 * t3 - 3.0 * t2 + 1.0,
                t3 - 2.0 * t2 + t,
                -2.0 * t3 + 3.0 * t2,
                t3 - t2,
            ],
            slope: [
                (6.0 * t2 - 6.0 * t) / h,
                3.0 * t2 - 4.0 * t + 1.0,
                (-6.0 * t2 + 6.0 * t) / h,
                3.0 * t2 - 2.0 * t,
            ],
        }
    }

    #[inline]
    pub(super) fn value(&self, y0: f64, y1: f64, d0: f64, d1: f64) -> f64 {
        let w = &self.value;
        w[0] * y0 + w[1] * self.h * d0 + w[2] * y1 + w[3] * self.h * d1
    }

    #[inline]
    pub(super) fn slope(&self, y0: f64, y1: f64, d0: f64, d1: f64) -> f64 {
        let w = &self.slope;
        w[0] * y0 + w[1] * d0 + w[2] * y1 + w[3] * d1
    }
}

/// The interval the last lookup found: samples of a ramp or a hold fall in
/// it or its neighbour, so most lookups need no search. Shared by the
/// threads that read one table (a relaxed atomic: a stale hint only costs
/// the search).
#[derive(Debug, Default)]
pub(super) struct Hint(std::sync::atomic::AtomicUsize);

impl Clone for Hint {
    fn clone(&self) -> Hint {
        Hint(std::sync::atomic::AtomicUsize::new(self.get()))
    }
}

impl Hint {
    #[inline]
    pub(super) fn get(&self) -> usize {
        self.0.load(std::sync::atomic::Ordering::Relaxed)
    }

    #[inline]
    pub(super) fn set(&self, i: usize) {
        self.0.store(i, std::sync::atomic::Ordering::Relaxed)
    }
}

impl Table {
    /// Builds the table for the scene and pressure of `q` (the quadrature,
    /// which solves every node) over its deflection range, refining until
    /// every interval's midpoint error is below `options.target` times the
    /// force scale there; `checker` (the shooting, at the same scene and
    /// pressure) solves every node again ([`Table::cross_check`]).
    pub fn build(
        q: &Roulette,
        checker: &Solver,
        k_linear: f64,
        options: TableOptions,
    ) -> Result<Table, ModelError> {
        Table::build_with(q, checker, k_linear, options, None)
    }

    /// [`Table::build`], carrying at each node the derivatives of
    /// `propagation` (made for `q`, [`Propagation::for_quadrature`]): the
    /// quadrature's linearization at the node's own state.
    pub fn build_with(
        q: &Roulette,
        checker: &Solver,
        k_linear: f64,
        options: TableOptions,
        propagation: Option<&Propagation>,
    ) -> Result<Table, ModelError> {
        let started = Instant::now();
        let q = &q.for_tables();
        let length = q.scene().cell.cell_radius;
        // The check must resolve the target: the shooting's own error is
        // about 100 tol (relative).
        let tight;
        let checker = if checker.tolerance() > check_tolerance(options.target) {
            tight = Solver::new(
                checker.scene(),
                checker.pressure(),
                SolveOptions {
                    tolerance: check_tolerance(options.target),
                },
            )?;
            &tight
        } else {
            checker
        };
        let (push_end, pull_end) = side_ends(q);
        let (lo, hi) = (push_end.deflection(), pull_end.deflection());
        if !(hi > lo) {
            return Err(ModelError::InvalidInput {
                quantity: "table range",
                value: hi - lo,
                limit: "the scene has no deflection range to tabulate".into(),
            });
        }
        // Each side from 0 (or the end nearest to it) outwards, warm-started.
        let inner_d = if lo < 0.0 && hi < 0.0 { hi } else { 0.0 };
        let inner = if inner_d == 0.0 {
            q.zero_force()
        } else {
            q.solve_deflection(inner_d)?
        };
        // Why a side stops short of its planned end (low end, high end).
        let mut cut: [Option<String>; 2] = [None, None];
        let mut nodes: Vec<Node> = vec![Node {
            state: inner.clone(),
        }];
        for (side, end) in [&push_end, &pull_end].into_iter().enumerate() {
            let to = end.deflection();
            if to == inner_d {
                continue;
            }
            let n = options.initial_nodes.max(2);
            let mut prev = inner.clone();
            for i in 1..=n {
                let d = inner_d + (to - inner_d) * i as f64 / n as f64;
                let next = match end {
                    SideEnd::Limit(limit) if i == n => Ok((**limit).clone()),
                    SideEnd::Short(d) if i == n => q.solve_deflection_from(*d, Some(&prev)),
                    _ => q.solve_deflection_from(d, Some(&prev)),
                };
                match next {
                    Ok(s) => {
                        prev = s.clone();
                        nodes.push(Node { state: s });
                    }
                    // A turn the build cannot follow: the side keeps what
                    // it built, the exact tier serves the rest of it.
                    Err(e) => {
                        cut[side] = Some(format!("dD = {d:e} m: {e}"));
                        break;
                    }
                }
            }
        }
        nodes.sort_by(|a, b| a.state.deflection.total_cmp(&b.state.deflection));
        if nodes.len() < 2 {
            return Err(ModelError::InvalidInput {
                quantity: "table range",
                value: 0.0,
                limit: format!(
                    "no state beside dD = {inner_d:e} m could be tabulated ({})",
                    cut.iter().flatten().cloned().collect::<Vec<_>>().join("; ")
                ),
            });
        }

        // Refine: solve each interval's midpoint; split where the Hermite
        // interpolant misses it by more than the target.
        let scale = |f: f64| f.abs().max(k_linear * 1e-3 * length);
        let mut midpoint_error: Vec<Option<(f64, RouletteState)>> = vec![None; nodes.len() - 1];
        loop {
            let mut split = Vec::new();
            // The contact radius, interpolated as `interpolate` will: it must
            // meet 2 x target too (it is reported beside the force).
            let xs: Vec<f64> = nodes.iter().map(|n| n.state.deflection).collect();
            let rcs: Vec<f64> = nodes.iter().map(|n| n.state.contact_radius).collect();
            let rc_slopes = three_point_slopes(&xs, &rcs);
            let mut failed = None;
            for i in 0..nodes.len() - 1 {
                if midpoint_error[i].is_none() {
                    let (a, b) = (&nodes[i].state, &nodes[i + 1].state);
                    let mid = 0.5 * (a.deflection + b.deflection);
                    let exact = match q
                        .solve_deflection_from(mid, Some(a))
                        .or_else(|_| q.solve_deflection_from(mid, Some(b)))
                    {
                        Ok(s) => s,
                        Err(e) => {
                            failed = Some((i, format!("dD = {mid:e} m: {e}")));
                            break;
                        }
                    };
                    let (f, _) = hermite(
                        mid,
                        a.deflection,
                        b.deflection,
                        a.force,
                        b.force,
                        a.stiffness,
                        b.stiffness,
                    );
                    midpoint_error[i] = Some(((f - exact.force).abs(), exact));
                }
                let (err, exact) = midpoint_error[i].as_ref().expect("just filled");
                let width = nodes[i + 1].state.deflection - nodes[i].state.deflection;
                let (rc, _) = hermite(
                    exact.deflection,
                    xs[i],
                    xs[i + 1],
                    rcs[i],
                    rcs[i + 1],
                    rc_slopes[i],
                    rc_slopes[i + 1],
                );
                let rc_off = (rc - exact.contact_radius).abs()
                    > 2.0 * options.target * exact.contact_radius.abs();
                if (*err > options.target * scale(exact.force) || rc_off)
                    && width > 1e-6 * (hi - lo)
                {
                    split.push(i);
                }
            }
            if let Some((i, why)) = failed {
                // An interval the build cannot follow (a turn of the
                // contact radius, say): its side ends before it.
                if nodes[i + 1].state.deflection <= inner_d {
                    nodes.drain(..=i);
                    midpoint_error.drain(..=i);
                    cut[0] = Some(why);
                } else {
                    nodes.truncate(i + 1);
                    midpoint_error.truncate(i);
                    cut[1] = Some(why);
                }
                if nodes.len() < 2 {
                    return Err(ModelError::InvalidInput {
                        quantity: "table range",
                        value: 0.0,
                        limit: format!(
                            "no interval beside dD = {inner_d:e} m could be tabulated ({})",
                            cut.iter().flatten().cloned().collect::<Vec<_>>().join("; ")
                        ),
                    });
                }
                continue;
            }
            if split.is_empty() {
                break;
            }
            if nodes.len() + split.len() > options.max_nodes {
                break;
            }
            for &i in split.iter().rev() {
                let (_, exact) = midpoint_error[i].take().expect("filled");
                nodes.insert(i + 1, Node { state: exact });
                midpoint_error.insert(i + 1, None);
            }
        }
        let mut midpoint: Vec<f64> = midpoint_error
            .into_iter()
            .map(|e| e.expect("filled").0)
            .collect();
        if let Some(i) = options.corrupt_node.filter(|&i| i < nodes.len()) {
            // The test hook: a node off by 1e-4 of its force, as a wrong
            // solve would leave it, for the cross-check to find.
            nodes[i].state.force *= 1.0 + 1e-4;
        }

        // The other exact method solves every node again, warm from the
        // inner node outwards on each side; a node it cannot reach cuts its
        // side there (only checked nodes are served).
        // The inner node's deflection is its solve's, within rounding of
        // inner_d: the nearest node is it.
        let at_inner = (0..nodes.len())
            .min_by(|&a, &b| {
                let off = |i: usize| (nodes[i].state.deflection - inner_d).abs();
                off(a).total_cmp(&off(b))
            })
            .expect("at least two nodes");
        let mut checked = vec![false; nodes.len()];
        let mut cross_check: f64 = 0.0;
        // The node furthest past what is allowed it, and its disagreement.
        let mut worst_excess: f64 = 0.0;
        let mut worst_at = (inner_d, 0.0);
        let inner_shot = if inner_d == 0.0 {
            Ok(checker.zero_force())
        } else {
            checker.solve_deflection(inner_d, None)
        };
        let mut keep = (0, nodes.len());
        if let Ok(first) = inner_shot {
            for order in [
                (at_inner..nodes.len()).collect::<Vec<_>>(),
                (0..=at_inner).rev().collect(),
            ] {
                let mut prev = first.clone();
                for i in order {
                    let node = &nodes[i].state;
                    let off = |f: f64| (f - node.force).abs() / scale(node.force);
                    let shape = ShapeGuess {
                        curvature_radius: node.curvature_radius,
                        free_arc_length: node.contour_length - node.contact_radius,
                        contact_radius: node.contact_radius,
                        contact_angle: node.contact_angle,
                    };
                    // The shooting's own solution, found three ways, the
                    // cheapest first: chord steps from the node's shape
                    // with the last solved state's Jacobian (a few shots);
                    // Newton from the shape (a linearization or more: also
                    // the fresh Jacobian the chord steps go on with); the
                    // continuation from the last node, then cold, which
                    // decide where the shape leads elsewhere (a warm start
                    // can land on another state near a limit, a contact
                    // radius at Rp).
                    let chord = (i != at_inner)
                        .then(|| {
                            checker.check_deflection_from_shape(node.deflection, &shape, &prev)
                        })
                        .and_then(Result::ok)
                        .filter(|&(f, _)| off(f) <= options.target);
                    let uncheckable = options
                        .uncheckable_past
                        .is_some_and(|d| node.deflection * d.signum() > d.abs());
                    let shot = match chord {
                        _ if i == at_inner => Ok(prev.force),
                        _ if uncheckable => Err(ModelError::InvalidInput {
                            quantity: "deflection",
                            value: node.deflection,
                            limit: "past the test hook's limit of the check".into(),
                        }),
                        Some((f, contraction)) => {
                            if contraction > 0.3 {
                                if let Ok(s) = checker.solve_deflection_from_shape(
                                    node.deflection,
                                    &shape,
                                    Some(&prev),
                                ) {
                                    prev = s;
                                }
                            }
                            Ok(f)
                        }
                        None => {
                            let full = checker
                                .solve_deflection_from_shape(node.deflection, &shape, Some(&prev))
                                .ok()
                                .filter(|s| off(s.force) <= options.target);
                            let full = match full {
                                Some(s) => Ok(s),
                                None => match solve_on_from(checker, &prev, node.deflection, 3) {
                                    Ok(s) if off(s.force) <= options.target => Ok(s),
                                    warm => {
                                        checker.solve_deflection(node.deflection, None).or(warm)
                                    }
                                },
                            };
                            full.map(|s| {
                                let f = s.force;
                                prev = s;
                                f
                            })
                        }
                    };
                    match shot {
                        Ok(shot_force) => {
                            let off = off(shot_force);
                            if off > cross_check {
                                cross_check = off;
                            }
                            // Beyond the target by more than the two
                            // methods' own bounds allow (the shooting's
                            // floor, 100 tol k R0, is above a tight target
                            // near a point contact's f = 0).
                            let allowed = options.target * scale(node.force)
                                + exact_error_bound(checker, node.force, node.stiffness)
                                + q.error_bound(node, k_linear);
                            let excess = (shot_force - node.force).abs() / allowed;
                            if excess > worst_excess {
                                worst_excess = excess;
                                worst_at = (node.deflection, off);
                            }
                            checked[i] = true;
                        }
                        Err(e) => {
                            let why = format!(
                                "dD = {:e} m: the shooting cannot check this node ({e})",
                                node.deflection
                            );
                            if i > at_inner {
                                keep.1 = i;
                                cut[1] = Some(why);
                            } else {
                                keep.0 = i + 1;
                                cut[0] = Some(why);
                            }
                            break;
                        }
                    }
                }
            }
        } else {
            keep = (at_inner, at_inner + 1);
        }
        if worst_excess > 1.0 {
            return Err(ModelError::CrossCheck {
                deflection: worst_at.0,
                disagreement: worst_at.1,
                target: options.target,
            });
        }
        if keep.1 - keep.0 < 2 {
            return Err(ModelError::InvalidInput {
                quantity: "table range",
                value: 0.0,
                limit: format!(
                    "the shooting could check no interval beside dD = {inner_d:e} m ({})",
                    cut.iter().flatten().cloned().collect::<Vec<_>>().join("; ")
                ),
            });
        }
        let nodes: Vec<Node> = nodes.drain(keep.0..keep.1).collect();
        debug_assert!(
            checked[keep.0..keep.1].iter().all(|&c| c),
            "every kept node was checked"
        );
        let midpoint_error: Vec<f64> = midpoint.drain(keep.0..keep.1 - 1).collect();

        let col =
            |f: fn(&RouletteState) -> f64| nodes.iter().map(|n| f(&n.state)).collect::<Vec<f64>>();
        // A node without a derivative (the side's end where D turns: the
        // linear propagation diverges there) keeps its force; its
        // uncertainty is NaN, not a refusal of the table.
        let uncertainty = match propagation {
            Some(p) => nodes
                .iter()
                .map(|n| {
                    p.quadrature_cell_derivatives(q, &n.state)
                        .unwrap_or([f64::NAN; 10])
                })
                .collect(),
            None => Vec::new(),
        };
        let (node_error, deflection_error) = q.error_floors();
        let mut table = Table {
            scene: *q.scene(),
            pressure: q.pressure(),
            length,
            deflection: col(|s| s.deflection),
            force: col(|s| s.force),
            stiffness: col(|s| s.stiffness),
            contact_radius: col(|s| s.contact_radius),
            tension: col(|s| s.tension),
            curvature_radius: col(|s| s.curvature_radius),
            projection_length: col(|s| s.projection_length),
            slopes: Default::default(),
            midpoint_error,
            linear_error: Vec::new(),
            // The nodes are the quadrature's; how far the shooting puts
            // them is added, so the bound holds against either method.
            node_error: node_error + cross_check,
            deflection_error,
            cross_check,
            k_linear,
            planned: (lo, hi),
            cut,
            uncertainty,
            build_time: started.elapsed(),
            pieces: Vec::new(),
            hint: Hint::default(),
        };
        table.slopes = [
            three_point_slopes(&table.deflection, &table.contact_radius),
            three_point_slopes(&table.deflection, &table.tension),
            three_point_slopes(&table.deflection, &table.curvature_radius),
            three_point_slopes(&table.deflection, &table.projection_length),
        ];
        table.pieces = super::lookup::pieces(&table);
        table.linear_error = table.linear_errors(k_linear);
        table.build_time = started.elapsed();
        Ok(table)
    }

    /// Per interval, a bound on the error of the linear spring relative to
    /// its own force: the largest (|k dD - f| + table bound) / |k dD| over 17
    /// points of the interval, f from the table itself, plus 2 %.
    pub(super) fn linear_errors(&self, k_linear: f64) -> Vec<f64> {
        (0..self.deflection.len() - 1)
            .map(|i| {
                let (a, b) = (self.deflection[i], self.deflection[i + 1]);
                (0..=16)
                    .filter_map(|j| {
                        let d = a + (b - a) * j as f64 / 16.0;
                        let v = self.interpolate(d, self.pressure)?;
                        (d != 0.0).then(|| {
                            ((k_linear * d - v.force).abs() + v.error_bound) / (k_linear * d).abs()
                        })
                    })
                    .fold(0.0, f64::max)
                    * 1.02
            })
            .collect()
    }

    pub fn len(&self) -> usize {
        self.deflection.len()
    }

    pub fn is_empty(&self) -> bool {
        self.deflection.is_empty()
    }

    /// The suction pressure (Pa) it was built at.
    pub fn pressure(&self) -> f64 {
        self.pressure
    }

    /// The largest relative disagreement of the two exact methods over the
    /// nodes (the shooting against the quadrature's node force, relative to
    /// the force scale there).
    pub fn cross_check(&self) -> f64 {
        self.cross_check
    }

    pub fn build_time(&self) -> Duration {
        self.build_time
    }

    /// The deflection range planned: the scene's branch, short of its
    /// singular ends.
    pub fn planned_range(&self) -> (f64, f64) {
        self.planned
    }

    /// Why the table stops short of its planned low end and high end (None
    /// where it reaches it).
    pub fn cut(&self) -> [Option<&str>; 2] {
        [self.cut[0].as_deref(), self.cut[1].as_deref()]
    }

    /// The deflection range covered.
    pub fn range(&self) -> (f64, f64) {
        (
            self.deflection[0],
            *self.deflection.last().expect("a table has nodes"),
        )
    }

    /// The measured displacement X = dD + f/k at every node, for a series
    /// transducer of stiffness k at `pressure` (X = dD without one, k = 0).
    pub fn node_displacements(&self, series_stiffness: f64, pressure: f64) -> Vec<f64> {
        let scale = pressure / self.pressure;
        self.deflection
            .iter()
            .zip(&self.force)
            .map(|(d, f)| {
                if series_stiffness > 0.0 {
                    d + scale * f / series_stiffness
                } else {
                    *d
                }
            })
            .collect()
    }

    /// The carried derivatives at dD in interval `index`, rescaled to
    /// `pressure` (at fixed dD the closure's derivatives scale with dp where
    /// the table does); None without them.
    #[inline]
    pub(super) fn cell_derivatives(
        &self,
        index: usize,
        deflection: f64,
        pressure: f64,
    ) -> Option<CellDerivatives> {
        let (a, b) = (
            self.uncertainty.get(index)?,
            self.uncertainty.get(index + 1)?,
        );
        let (x0, x1) = (self.deflection[index], self.deflection[index + 1]);
        let t = (deflection - x0) / (x1 - x0);
        let scale = pressure / self.pressure;
        let mut out = [0.0; 10];
        for i in 0..out.len() {
            out[i] = ((1.0 - t) * a[i] + t * b[i]) * scale;
        }
        Some(out)
    }

    /// Bound on the linear spring's error relative to its own force, in the
    /// interval of dD.
    #[inline]
    pub(super) fn linear_relative_error(&self, index: usize) -> f64 {
        self.linear_error[index]
    }
}

/// A table lookup.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableValue {
    pub(super) index: usize,
    pub force: f64,
    pub stiffness: f64,
    pub contact_radius: f64,
    pub tension: f64,
    pub curvature_radius: f64,
    pub projection_length: f64,
    pub error_bound: f64,
}

/// A table build for one pressure, to run anywhere (it is `Send`): the node
/// runs these on a thread of its own, so that a pressure change never waits
/// for a table.
#[derive(Clone, Debug)]
pub struct TableJob {
    pub(super) scene: crate::model::ModelScene,
    pub(super) pressure: f64,
    /// The uncertainties whose derivatives the table carries, and the
    /// piezo's sign.
    pub(super) sigmas: Sigmas,
    pub(super) piezo_sign: f64,
    pub(super) table_options: TableOptions,
    pub(super) solve_options: SolveOptions,
}

impl TableJob {
    /// The pressure (Pa) the table is for.
    pub fn pressure(&self) -> f64 {
        self.pressure
    }

    /// Builds the table (tens of ms).
    pub fn run(&self) -> Result<Table, ModelError> {
        let q = quadrature(&self.scene, self.pressure, self.solve_options)?;
        let solver = Solver::new(&self.scene, self.pressure, self.solve_options)?;
        let propagation = Propagation::for_quadrature(&q, &self.sigmas, self.piezo_sign)?;
        Table::build_with(
            &q,
            &solver,
            q.zero_force_geometry().k_eq29(),
            self.table_options,
            propagation.as_ref(),
        )
    }
}
