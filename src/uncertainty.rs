//! Calibration uncertainty: how far the exact model's force moves within the
//! errors of the measured inputs (the `*_sigma` scene keys), by linear
//! propagation at the measured displacement,
//!
//!   sigma_f^2 = sum_theta (df/dtheta sigma_theta)^2,
//!
//! with df/dtheta at fixed measured X (with a series transducer, at fixed
//! X = dD + f/k). This is not the tier's numerical bound (`error_bound`): that
//! says how far an answer may be from the exact model, this how far the exact
//! model moves when the geometry was measured a pixel off. It is systematic:
//! the same error of Rp moves every sample of a session the same way, so it
//! does not average away over events.
//!
//! Derivatives (all at fixed cell deflection dD first, then composed with the
//! series spring and the piezo zero by the chain rule, [`Propagation::compose`]):
//! - pipette, cell and contact radius, projection length, K_A, gamma (and the
//!   pressure offset and the length scale where the shape does not scale):
//!   the implicit function theorem at the solved state, df/dtheta =
//!   df/dtheta|_x - grad_x f J^-1 dG/dtheta|_x, J the Jacobian of the
//!   solver's equations G in its unknowns x, dG/dtheta|_x a central
//!   difference of G at the solved x with the perturbed scene (no extra
//!   solve). The exact tier and the table take it on the quadrature
//!   ([`Roulette::linear_response`], [`Propagation::for_quadrature`]): x =
//!   (R, p), G = [F; D - D0 - dD] (the area residual and Eq. 3's extension),
//!   J exact from the dual numbers, and for most inputs only the closure's
//!   algebra moves (src/model/roulette/linear.rs says which). The
//!   shooting's ([`Solver::linear_response`], [`Propagation::new`]): x =
//!   (R, l, p), G its closure and the deflection target, J the converged
//!   Jacobian, the residuals from closed forms and, where the contact edge
//!   moves, the meridian's variational columns; kept as the independent
//!   check (tests/uncertainty.rs compares the two and both with re-solves);
//! - pressure offset (fixed area, no adhesion: the shape depends on f/dp
//!   only, f = dp R0^2 phi(dD/R0), so df/d(dp) = f/dp at fixed dD, whatever
//!   the reference pressure) and length scale (same scenes: d f/d ln(lambda)
//!   = 2 f - dD df/dD, lambda moving Rp, R0, Rc, Lp0 together, the measured
//!   dD not);
//! - series stiffness: X = dD + f/k fixed gives df/dk = (f k_c/k^2) / (1 +
//!   k_c/k), k_c = df/dD of the cell;
//! - piezo zero: X = s (z - z0) gives df/dz0 = -s df/dX = -s k_c / (1 + k_c/k).

use serde::Serialize;

use crate::model::roulette::{Roulette, RoulettePerturbation, RouletteState};
use crate::model::{Contact, ModelError, ModelScene, Perturbation, SolveOptions, Solver, State};
use crate::noise::Noise;
use crate::scene::Params;
/// The inputs and their sigmas are scene keys (`*_sigma`); named here too,
/// where they are propagated.
pub use crate::scene::{Input, Sigmas};

/// Relative step of the central differences of the closure's residuals:
/// their truncation (step^2) and rounding (1e-13 / step, the f = 0 solves'
/// residual floor) both stay below 1e-7 relative (tests/uncertainty.rs
/// checks by halving it).
const STEP: f64 = 1e-4;

/// A perturbed scene as one of the two exact methods sees it.
#[derive(Clone, Debug)]
enum Perturbed {
    /// The ODE shooting ([`Solver::perturbation`]).
    Shooting(Perturbation),
    /// The quadrature ([`Roulette::perturbation`]).
    Quadrature(RoulettePerturbation),
}

impl Perturbed {
    fn k_eq29(&self) -> f64 {
        match self {
            Perturbed::Shooting(p) => p.k_eq29(),
            Perturbed::Quadrature(p) => p.k_eq29(),
        }
    }

    /// At suction pressures `ratio` times its own (a scene that scales).
    fn rescaled(&self, ratio: f64) -> Perturbed {
        match self {
            Perturbed::Shooting(p) => Perturbed::Shooting(p.at_pressure(p.pressure() * ratio)),
            Perturbed::Quadrature(p) => Perturbed::Quadrature(p.at_pressure(p.pressure() * ratio)),
        }
    }
}

/// How an input's derivative at fixed dD is found.
#[derive(Clone, Debug)]
enum Route {
    /// The implicit function theorem on the solver's equations between the
    /// scenes at +step and -step: the quadrature's
    /// ([`crate::model::roulette::RouletteResponse::force_derivative`]) or
    /// the shooting's ([`crate::model::LinearResponse::force_derivative`]).
    Closure {
        step: f64,
        plus: Box<Perturbed>,
        minus: Box<Perturbed>,
    },
    /// f = dp R0^2 phi(dD/R0) (fixed area, no adhesion): df/d(dp) = f/dp.
    PressureScaling,
    /// The same law, lengths times lambda: df/d(ln lambda) = 2 f - dD df/dD.
    LengthScaling,
    /// Not at fixed dD: composed per sample (series stiffness, piezo zero).
    Measured,
}

/// The signed contributions df/dtheta sigma_theta (N) of every input with a
/// sigma, and their root sum of squares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Budget {
    /// Per [`Input::ALL`] position; 0 for inputs without a sigma.
    contributions: [f64; 10],
    given: [bool; 10],
    /// sqrt(sum of squares), N (1 sigma).
    pub force_uncertainty: f64,
}

impl Budget {
    /// (input, df/dtheta sigma_theta in N) for every input with a sigma.
    pub fn entries(&self) -> impl Iterator<Item = (Input, f64)> + '_ {
        Input::ALL
            .into_iter()
            .enumerate()
            .filter(|&(i, _)| self.given[i])
            .map(|(i, input)| (input, self.contributions[i]))
    }

    /// The contribution of one input (0 without a sigma).
    pub fn contribution(&self, input: Input) -> f64 {
        self.contributions[input as usize]
    }
}

/// Derivatives df/dtheta at fixed cell deflection dD of the inputs that
/// need a solve's closure, per [`Input::ALL`] position (0 elsewhere): what a
/// table carries per node.
pub type CellDerivatives = [f64; 10];

/// The linear propagation for one solver (a scene at one pressure): the
/// perturbed scenes of each input, built once.
#[derive(Clone, Debug)]
pub struct Propagation {
    sigmas: Sigmas,
    routes: Vec<(Input, f64, Route)>,
    series_stiffness: f64,
    piezo_sign: f64,
    pressure: f64,
    /// f_max (or f*) and the push limit's force: where a sigma that reaches
    /// them is no longer a linear one.
    force_maximum: Option<f64>,
    force_minimum: Option<f64>,
}

/// `scene` at `pressure` with input `input` moved by `h` (relative for the
/// length scale). The pressure offset moves the reference pressure with the
/// suction: the reference geometry was measured at a reading with the same
/// offset.
pub fn moved(scene: &ModelScene, pressure: f64, input: Input, h: f64) -> (ModelScene, f64) {
    let mut s = *scene;
    let mut p = pressure;
    match input {
        Input::PipetteRadius => s.cell.pipette_radius += h,
        Input::CellRadius => s.cell.cell_radius += h,
        Input::ContactRadius => s.cell.contact_radius += h,
        Input::ProjectionLength => s.cell.projection_length += h,
        Input::Pressure => {
            p += h;
            s.reference_pressure += h;
        }
        Input::AreaModulus => s.area_modulus += h,
        Input::AdhesionEnergy => s.adhesion_energy += h,
        Input::SeriesStiffness => s.series_stiffness += h,
        Input::PiezoZero => {}
        Input::LengthScale => {
            let lambda = 1.0 + h;
            s.cell.pipette_radius *= lambda;
            s.cell.cell_radius *= lambda;
            s.cell.contact_radius *= lambda;
            s.cell.projection_length *= lambda;
        }
    }
    (s, p)
}

/// The natural size of an input, for its difference step.
fn scale(scene: &ModelScene, pressure: f64, input: Input) -> f64 {
    match input {
        Input::PipetteRadius => scene.cell.pipette_radius,
        Input::CellRadius => scene.cell.cell_radius,
        Input::ContactRadius => scene.cell.contact_radius,
        Input::ProjectionLength => scene.cell.projection_length,
        Input::Pressure => pressure,
        Input::AreaModulus => scene.area_modulus,
        Input::AdhesionEnergy => scene.adhesion_energy,
        Input::SeriesStiffness => scene.series_stiffness,
        Input::PiezoZero => scene.cell.cell_radius,
        Input::LengthScale => 1.0,
    }
}

impl Propagation {
    /// The propagation of `sigmas` for the shooting `solver`'s scene and
    /// pressure, its derivatives the shooting's ([`Propagation::budget`]);
    /// None when no sigma is set. `piezo_sign` maps the piezo to the
    /// displacement (X = sign (z - z0)).
    pub fn new(
        solver: &Solver,
        sigmas: &Sigmas,
        piezo_sign: f64,
    ) -> Result<Option<Propagation>, ModelError> {
        let scene = solver.scene();
        let limits = || {
            let force_maximum = match scene.contact {
                Contact::Free if scene.adhesion_energy == 0.0 => None,
                _ => solver.force_limit().map(|l| l.state.force),
            };
            (force_maximum, solver.push_limit().map(|l| l.state.force))
        };
        Propagation::build(
            scene,
            solver.pressure(),
            sigmas,
            piezo_sign,
            |s, p| Ok(Perturbed::Shooting(solver.perturbation(s, p)?)),
            limits,
        )
    }

    /// The same for the quadrature `q`, its derivatives the quadrature's
    /// ([`Propagation::quadrature_budget`]): no shooting is needed, and
    /// each perturbed scene costs its f = 0 sphere.
    pub fn for_quadrature(
        q: &Roulette,
        sigmas: &Sigmas,
        piezo_sign: f64,
    ) -> Result<Option<Propagation>, ModelError> {
        let scene = q.scene();
        let limits = || {
            let force_maximum = match scene.contact {
                Contact::Free if scene.adhesion_energy == 0.0 => None,
                _ => q.pull_limit().map(|(_, s)| s.force),
            };
            (force_maximum, q.push_limit().map(|s| s.force))
        };
        Propagation::build(
            scene,
            q.pressure(),
            sigmas,
            piezo_sign,
            |s, p| Ok(Perturbed::Quadrature(q.perturbation(s, p)?)),
            limits,
        )
    }

    fn build(
        scene: &ModelScene,
        pressure: f64,
        sigmas: &Sigmas,
        piezo_sign: f64,
        perturbation: impl Fn(&ModelScene, f64) -> Result<Perturbed, ModelError>,
        limits: impl FnOnce() -> (Option<f64>, Option<f64>),
    ) -> Result<Option<Propagation>, ModelError> {
        if !sigmas.any() {
            return Ok(None);
        }
        let scales = scene.shape_scales_with_pressure();
        let mut routes = Vec::new();
        for (input, sigma) in sigmas.given() {
            let route = match input {
                Input::SeriesStiffness | Input::PiezoZero => Route::Measured,
                Input::Pressure if scales => Route::PressureScaling,
                Input::LengthScale if scales => Route::LengthScaling,
                _ => {
                    let step = STEP * scale(scene, pressure, input);
                    let side = |h: f64| {
                        let (s, p) = moved(scene, pressure, input, h);
                        perturbation(&s, p).map(Box::new)
                    };
                    Route::Closure {
                        step,
                        plus: side(step)?,
                        minus: side(-step)?,
                    }
                }
            };
            routes.push((input, sigma, route));
        }
        let (force_maximum, force_minimum) = limits();
        Ok(Some(Propagation {
            sigmas: *sigmas,
            routes,
            series_stiffness: scene.series_stiffness,
            piezo_sign,
            pressure,
            force_maximum,
            force_minimum,
        }))
    }

    /// The same (shooting) propagation for `solver` at another pressure: a
    /// rescaling where the shape scales with dp (nothing is solved), else
    /// built anew.
    pub fn at_pressure(&self, solver: &Solver) -> Result<Option<Propagation>, ModelError> {
        if !solver.scene().shape_scales_with_pressure() {
            return Propagation::new(solver, &self.sigmas, self.piezo_sign);
        }
        Ok(Some(self.rescaled(solver.pressure())))
    }

    /// The same (quadrature) propagation for `q` at another pressure: a
    /// rescaling where the shape scales with dp, else built anew (the
    /// perturbed scenes' f = 0 spheres, microseconds).
    pub fn at_quadrature_pressure(&self, q: &Roulette) -> Result<Option<Propagation>, ModelError> {
        if !q.scene().shape_scales_with_pressure() {
            return Propagation::for_quadrature(q, &self.sigmas, self.piezo_sign);
        }
        Ok(Some(self.rescaled(q.pressure())))
    }

    /// At suction `pressure`, for a scene whose shape scales with dp.
    fn rescaled(&self, pressure: f64) -> Propagation {
        let ratio = pressure / self.pressure;
        let routes = self
            .routes
            .iter()
            .map(|(input, sigma, route)| {
                let route = match route {
                    Route::Closure { step, plus, minus } => Route::Closure {
                        step: *step,
                        plus: Box::new(plus.rescaled(ratio)),
                        minus: Box::new(minus.rescaled(ratio)),
                    },
                    other => other.clone(),
                };
                (*input, *sigma, route)
            })
            .collect();
        Propagation {
            routes,
            pressure,
            force_maximum: self.force_maximum.map(|f| f * ratio),
            force_minimum: self.force_minimum.map(|f| f * ratio),
            ..self.clone()
        }
    }

    pub fn sigmas(&self) -> &Sigmas {
        &self.sigmas
    }

    /// df/dtheta at fixed dD at `state` (of `solver`, the shooting this
    /// propagation was made for by [`Propagation::new`]) for the inputs
    /// that need the closure; None where the closure gives none (where D
    /// turns), or for a propagation made for the quadrature.
    pub fn cell_derivatives(&self, solver: &Solver, state: &State) -> Option<CellDerivatives> {
        let mut out = [0.0; 10];
        let mut response = None;
        for (input, _, route) in &self.routes {
            if let Route::Closure { step, plus, minus } = route {
                let (Perturbed::Shooting(plus), Perturbed::Shooting(minus)) = (&**plus, &**minus)
                else {
                    return None;
                };
                let r = response.get_or_insert_with(|| solver.linear_response(state));
                out[*input as usize] = r.force_derivative(plus, minus, *step)?;
            }
        }
        Some(out)
    }

    /// [`Propagation::cell_derivatives`] at `state` of the quadrature `q`
    /// (this propagation made for it by [`Propagation::for_quadrature`]):
    /// the implicit function theorem on F = 0 and the deflection, the
    /// perturbed scenes evaluated at the state's (R, p); None where J is
    /// singular (where D turns), or for a propagation made for the
    /// shooting.
    pub fn quadrature_cell_derivatives(
        &self,
        q: &Roulette,
        state: &RouletteState,
    ) -> Option<CellDerivatives> {
        let mut out = [0.0; 10];
        let mut response = None;
        for (input, _, route) in &self.routes {
            if let Route::Closure { step, plus, minus } = route {
                let (Perturbed::Quadrature(plus), Perturbed::Quadrature(minus)) =
                    (&**plus, &**minus)
                else {
                    return None;
                };
                let r = response.get_or_insert_with(|| q.linear_response(state));
                out[*input as usize] = r.force_derivative(plus, minus, *step)?;
            }
        }
        Some(out)
    }

    /// The budget at a state of force `force` (N), cell stiffness df/dD
    /// `stiffness` (N/m) and deflection dD `deflection` (m), with the closure
    /// derivatives `cell` (at fixed dD): the chain rule to fixed measured X.
    pub fn compose(
        &self,
        force: f64,
        stiffness: f64,
        deflection: f64,
        cell: &CellDerivatives,
    ) -> Budget {
        let k = self.series_stiffness;
        // At fixed X = dD + f/k a change df|_dD of the cell's force is
        // shared with the spring: df|_X = df|_dD / (1 + k_c/k).
        let share = if k > 0.0 {
            1.0 / (1.0 + stiffness / k)
        } else {
            1.0
        };
        let mut contributions = [0.0; 10];
        let mut given = [false; 10];
        let mut sum = 0.0;
        for (input, sigma, route) in &self.routes {
            let at_deflection = match route {
                Route::Closure { .. } => cell[*input as usize],
                Route::PressureScaling => force / self.pressure,
                Route::LengthScaling => 2.0 * force - deflection * stiffness,
                Route::Measured => match input {
                    Input::SeriesStiffness => stiffness * force / (k * k),
                    _ => -self.piezo_sign * stiffness,
                },
            };
            let c = share * at_deflection * sigma;
            contributions[*input as usize] = c;
            given[*input as usize] = true;
            sum += c * c;
        }
        Budget {
            contributions,
            given,
            force_uncertainty: sum.sqrt(),
        }
    }

    /// The budget at an exact state of the shooting `solver`; None where
    /// the closure gives no derivative.
    pub fn budget(&self, solver: &Solver, state: &State) -> Option<Budget> {
        let cell = self.cell_derivatives(solver, state)?;
        Some(self.compose(state.force, state.stiffness, state.deflection, &cell))
    }

    /// The budget at a state of the quadrature `q`; None where the closure
    /// gives no derivative.
    pub fn quadrature_budget(&self, q: &Roulette, state: &RouletteState) -> Option<Budget> {
        let cell = self.quadrature_cell_derivatives(q, state)?;
        Some(self.compose(state.force, state.stiffness, state.deflection, &cell))
    }

    /// The budget of k_eq29 (N/m; contributions dk/dtheta sigma_theta):
    /// Eq. 29 at the perturbed scenes' f = 0 states, differenced; k dp/dp
    /// and k (times the relative length error) where the shape scales; 0
    /// for the series stiffness and the piezo zero, which the cell's own
    /// spring does not see.
    pub fn stiffness_budget(&self, k_eq29: f64) -> Budget {
        let mut contributions = [0.0; 10];
        let mut given = [false; 10];
        let mut sum = 0.0f64;
        for (input, sigma, route) in &self.routes {
            let dk = match route {
                Route::Closure { step, plus, minus } => {
                    (plus.k_eq29() - minus.k_eq29()) / (2.0 * step)
                }
                // k = dp R0 kappa(geometry / R0).
                Route::PressureScaling => k_eq29 / self.pressure,
                Route::LengthScaling => k_eq29,
                Route::Measured => 0.0,
            };
            contributions[*input as usize] = dk * sigma;
            given[*input as usize] = true;
            sum += (dk * sigma).powi(2);
        }
        Budget {
            contributions,
            given,
            force_uncertainty: sum.sqrt(),
        }
    }

    /// `report` with its k_eq29 uncertainty and budget filled in.
    pub fn fill_stiffness(&self, report: &mut crate::model::StiffnessReport) {
        let b = self.stiffness_budget(report.k_eq29);
        report.k_eq29_uncertainty = Some(b.force_uncertainty);
        report.k_eq29_uncertainty_budget = b
            .entries()
            .map(|(i, c)| (i.name().to_string(), c))
            .collect();
    }

    /// Whether a force `force` with uncertainty `sigma` reaches, within two
    /// sigma, the force maximum (or f*) or the push limit: there the force
    /// is no linear function of the inputs over their spread (past f_max a
    /// cell has no state; `bfp solve --monte-carlo` shows how far off).
    pub fn near_limit(&self, force: f64, sigma: f64) -> Option<&'static str> {
        if let Some(max) = self.force_maximum {
            if force > 0.0 && force + 2.0 * sigma >= max {
                return Some("the calibration uncertainty reaches the force maximum (within 2 sigma): its linear propagation is not trustworthy here");
            }
        }
        if let Some(min) = self.force_minimum {
            if force < 0.0 && force - 2.0 * sigma <= min {
                return Some("the calibration uncertainty reaches the push limit (within 2 sigma): its linear propagation is not trustworthy here");
            }
        }
        None
    }
}

impl Serialize for Budget {
    /// As `uncertainty_budget` in `bfp solve --json`: an object, input name
    /// -> signed contribution (N), one entry per input with a sigma.
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = serializer.serialize_map(None)?;
        for (input, c) in self.entries() {
            map.serialize_entry(input.name(), &c)?;
        }
        map.end()
    }
}

/// The nonlinear check of the linear propagation: forces of the exact model
/// at one measured displacement over draws of the inputs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MonteCarlo {
    /// Draws asked for.
    pub mc_draws: usize,
    /// Over the draws with a state: mean, standard deviation, 2.5 and 97.5
    /// percentiles of the force (N); NaN (null) when none has one.
    pub mc_mean: f64,
    pub mc_std: f64,
    pub mc_p2_5: f64,
    pub mc_p97_5: f64,
    /// Draws refused as unphysical (a scene the parameters refuse, or one
    /// with no f = 0 state).
    pub mc_refused: usize,
    /// Draws whose scene has no state at that displacement (past a limit).
    pub mc_no_state: usize,
}

/// `params` with every input with a sigma drawn from its normal (from
/// `noise`, ten draws per call whatever the sigmas, so a seed's stream does
/// not depend on which are set), and the displacement the measured
/// `displacement` means then (the piezo zero moved). The length scale is
/// one factor on all four lengths, applied after their own errors.
pub fn draw(params: &Params, displacement: f64, noise: &mut Noise) -> (Params, f64) {
    let s = &params.sigmas;
    let g: [f64; 10] = std::array::from_fn(|_| noise.gaussian());
    let mut q = Params {
        reference_pressure: params.reference_pressure(),
        sigmas: Sigmas::default(),
        ..params.clone()
    };
    let at = |i: Input| s.get(i) * g[i as usize];
    q.pipette_radius += at(Input::PipetteRadius);
    q.cell_radius += at(Input::CellRadius);
    q.contact_radius += at(Input::ContactRadius);
    q.projection_length += at(Input::ProjectionLength);
    q.pressure += at(Input::Pressure);
    q.reference_pressure += at(Input::Pressure);
    q.area_modulus += at(Input::AreaModulus);
    q.adhesion_energy += at(Input::AdhesionEnergy);
    q.series_stiffness += at(Input::SeriesStiffness);
    let lambda = 1.0 + at(Input::LengthScale);
    q.pipette_radius *= lambda;
    q.cell_radius *= lambda;
    q.contact_radius *= lambda;
    q.projection_length *= lambda;
    // X = sign (z - z0): a true zero z0 + e means X - sign e.
    let x = displacement - params.piezo_sign * at(Input::PiezoZero);
    (q, x)
}

/// `draws` exact solves at measured displacement `displacement` with the
/// inputs drawn from independent normals of `params.sigmas` (seeded);
/// `tick` is called after each draw (a progress bar).
pub fn monte_carlo(
    params: &Params,
    displacement: f64,
    draws: usize,
    seed: u64,
    options: SolveOptions,
    mut tick: impl FnMut(),
) -> MonteCarlo {
    let mut noise = Noise::new(seed);
    let mut forces = Vec::with_capacity(draws);
    let (mut refused, mut no_state) = (0, 0);
    for _ in 0..draws {
        let (q, x) = draw(params, displacement, &mut noise);
        // A sphere past its own pipette, a negative K_A, an adhesion past
        // Young-Dupre: no such cell.
        let solver = match q
            .validate()
            .ok()
            .and_then(|_| Solver::new(&q.model_scene(), q.pressure, options).ok())
        {
            Some(s) => s,
            None => {
                refused += 1;
                tick();
                continue;
            }
        };
        match solver.solve_displacement(x, None) {
            Ok(s) if s.force.is_finite() => forces.push(s.force),
            _ => no_state += 1,
        }
        tick();
    }
    forces.sort_by(f64::total_cmp);
    let n = forces.len();
    let mean = forces.iter().sum::<f64>() / n as f64;
    let std = if n > 1 {
        (forces.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        f64::NAN
    };
    MonteCarlo {
        mc_draws: draws,
        mc_mean: mean,
        mc_std: std,
        mc_p2_5: percentile(&forces, 0.025),
        mc_p97_5: percentile(&forces, 0.975),
        mc_refused: refused,
        mc_no_state: no_state,
    }
}

/// The q-quantile of sorted `x`, linear between order statistics; NaN for
/// no data.
fn percentile(x: &[f64], q: f64) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    let pos = q * (x.len() - 1) as f64;
    let (i, t) = (pos.floor() as usize, pos.fract());
    if i + 1 < x.len() {
        x[i] * (1.0 - t) + x[i + 1] * t
    } else {
        x[i]
    }
}

/// Where the Monte Carlo and the linear propagation disagree by more than
/// their statistics allow (the std by more than 10 % plus three of its
/// standard errors, or the mean off the force by more than a fifth of
/// sigma plus three standard errors), a note saying so; also when draws had
/// no state (a limit inside the spread).
pub fn disagreement(mc: &MonteCarlo, force: f64, sigma: f64) -> Option<String> {
    let n = (mc.mc_draws - mc.mc_refused - mc.mc_no_state) as f64;
    if mc.mc_no_state > 0 {
        return Some(format!(
            "{} of {} draws have no state at this displacement (a limit inside the spread): the linear uncertainty is not trustworthy here",
            mc.mc_no_state, mc.mc_draws
        ));
    }
    if !(n > 1.0) {
        return None;
    }
    let std_off = (mc.mc_std / sigma - 1.0).abs() > 0.1 + 3.0 / (2.0 * n).sqrt();
    let mean_off = (mc.mc_mean - force).abs() > sigma * (0.2 + 3.0 / n.sqrt());
    (std_off || mean_off).then(|| {
        format!(
            "Monte Carlo and linear propagation disagree (std {:.4e} N against {:.4e} N, mean {:.4e} N against {:.4e} N): the force is not linear in the inputs over their spread",
            mc.mc_std, sigma, mc.mc_mean, force
        )
    })
}
