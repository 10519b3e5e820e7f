//! The exact model against values that do not come from it: the f = 0
//! sphere, the paper's numbers, Eq. 29 as the slope at f = 0, the f/dp
//! scaling of the constant-area model, Eqs. 15 and 20-21 at the contact,
//! convergence under a tightened tolerance, continuity through psi_c = 90 deg.

use std::f64::consts::PI;

use bfp_force::model::roulette::Roulette;
use bfp_force::model::{Contact, ModelError, SolveOptions, Solver};
use bfp_force::scene::{Params, CMH2O};

fn solver(params: &Params, tolerance: f64) -> Solver {
    Solver::new(
        &params.model_scene(),
        params.pressure,
        SolveOptions { tolerance },
    )
    .expect("scene solves")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Eq. 12.
fn tension(dp: f64, r: f64, rp: f64) -> f64 {
    0.5 * dp * r * rp / (r - rp)
}

#[test]
fn zero_force_shape_is_the_reference_sphere() {
    let p = Params::default();
    let z = solver(&p, 1e-13).zero_force();
    // D of a sphere of radius R0 cut at Rc and Rp, from Pythagoras.
    let d0 = (9.0f64 - 0.5625).sqrt() * 1e-6 + (9.0f64 - 1.5625).sqrt() * 1e-6;
    assert!(
        rel(z.curvature_radius, 3e-6) < 1e-12,
        "R = {:e}",
        z.curvature_radius
    );
    assert!(
        rel(z.extension, d0) < 1e-12,
        "D0 = {:e} vs {d0:e}",
        z.extension
    );
    // Lp comes from the integrated volume: it closes only if the ODE's V1 is the sphere's.
    assert!(
        rel(z.projection_length, 4e-6) < 1e-12,
        "Lp = {:e}",
        z.projection_length
    );
    assert!(rel(z.contact_angle, (0.75f64 / 3.0).asin()) < 1e-12);
    assert!(rel(z.tension, tension(p.pressure, 3e-6, 1.25e-6)) < 1e-12);
}

#[test]
fn example_cell_area_and_volume_are_the_papers() {
    let cell = Params::default().cell();
    // "A0 ~ 140 um^2 and V0 ~ 130 um^3" (paper, numerical results).
    assert!(rel(cell.area(), 140e-12) < 0.01, "A0 = {:e}", cell.area());
    assert!(
        rel(cell.volume(), 130e-18) < 0.01,
        "V0 = {:e}",
        cell.volume()
    );
}

#[test]
fn eq29_is_the_slope_at_zero_force() {
    let p = Params::default();
    let s = solver(&p, 1e-12);
    let k29 = s.zero_force_geometry().k_eq29();
    // Central differences at h and h/2, Richardson-extrapolated: O(h^4).
    let slope = |h: f64| {
        let up = s.solve_displacement(h, None).expect("pull").force;
        let down = s.solve_displacement(-h, None).expect("push").force;
        (up - down) / (2.0 * h)
    };
    let h = 6e-9;
    let k = (4.0 * slope(h / 2.0) - slope(h)) / 3.0;
    assert!(
        rel(k, k29) < 1e-7,
        "numerical slope {k:e} vs Eq. 29 {k29:e}: {:e}",
        rel(k, k29)
    );
}

#[test]
fn eq30_and_evans_against_eq29() {
    let s = solver(&Params::default(), 1e-10);
    let g = s.zero_force_geometry();
    let (k29, k30, ke) = (g.k_eq29(), g.k_eq30(), g.k_evans());
    assert!(
        rel(k30, k29) < 1e-3,
        "Eq. 30 deviates {:e} from Eq. 29",
        rel(k30, k29)
    );
    let below = 1.0 - ke / k29;
    assert!(
        (0.2..=0.4).contains(&below),
        "Evans is {below:.3} below Eq. 29"
    );
}

#[test]
fn constant_area_shape_depends_on_force_over_pressure() {
    // Fig. 3: same initial geometry, dD = 437 nm at 2.5 and 7.5 cmH2O: dp/f constant.
    let low = Params {
        pressure: 2.5 * CMH2O,
        ..Params::default()
    };
    let mut high = low.clone();
    high.pressure = 7.5 * CMH2O;
    let (sl, sh) = (solver(&low, 1e-11), solver(&high, 1e-11));
    let f = 2.0e-10;
    let dl = sl.solve_force(f).expect("low").deflection;
    let dh = sh.solve_force(3.0 * f).expect("high").deflection;
    assert!(rel(dh, dl) < 1e-9, "{dl:e} vs {dh:e}");
    let fl = sl.solve_displacement(437e-9, None).expect("low").force;
    let fh = sh.solve_displacement(437e-9, None).expect("high").force;
    assert!(rel(fh, 3.0 * fl) < 1e-9, "{fl:e} x 3 vs {fh:e}");
    // The paper's Fig. 3 pairs dD = 437 nm with about 250 pN at 2.5 cmH2O.
    assert!(rel(fl, 250e-12) < 0.01, "f(437 nm) = {fl:e}");
}

#[test]
fn tightening_the_tolerance_converges() {
    let p = Params::default();
    let forces = [-6e-10, -1e-10, 1e-11, 2.5e-10, 6e-10];
    let tight = solver(&p, 1e-13);
    let best: Vec<f64> = forces
        .iter()
        .map(|&f| tight.solve_force(f).expect("tight").extension)
        .collect();
    let mut last = f64::INFINITY;
    for tol in [1e-6, 1e-8, 1e-10, 1e-12] {
        let s = solver(&p, tol);
        let worst = forces
            .iter()
            .zip(&best)
            .map(|(&f, &b)| rel(s.solve_force(f).expect("solve").extension, b))
            .fold(0.0, f64::max);
        eprintln!("tolerance {tol:e}: worst relative error of D {worst:e}");
        assert!(
            worst < last,
            "error {worst:e} at tolerance {tol:e} did not shrink (was {last:e})"
        );
        assert!(worst < 100.0 * tol, "error {worst:e} at tolerance {tol:e}");
        last = worst;
    }
    assert!(last < 1e-11);
}

/// The free contact's radius and the sign of Eq. 15. The shooting sets its
/// contact through Eq. 11 itself, so the check is the second method's
/// radius at the same force (the quadrature derives the contact from Eq. 11
/// on its own), and the printed form of Eq. 15, whose radicand is negative
/// for every push.
#[test]
fn free_contact_radius_follows_the_corrected_eq15() {
    let p = Params {
        contact: Contact::Free,
        ..Params::default()
    };
    let s = solver(&p, 1e-11);
    let q = Roulette::new(&p.model_scene(), p.pressure).expect("quadrature");
    for f in [-1e-12, -5e-11, -2e-10, -6e-10] {
        let st = s.solve_force(f).expect("push");
        let qt = q.solve_force(f).expect("push");
        assert!(
            rel(st.contact_radius, qt.contact_radius) < 1e-8,
            "f = {f:e}: Rc {:e} vs quadrature {:e}",
            st.contact_radius,
            qt.contact_radius
        );
        assert_eq!(st.contact_angle, 0.0);
        // Eq. 15 as printed, radicand f (R - Rp) / (pi dp Rp) < 0 for f < 0:
        // no real radius; the derivation from Eq. 11 flips its sign.
        let (r, rp, dp) = (qt.curvature_radius, p.pipette_radius, p.pressure);
        assert!((f * (r - rp) / (PI * dp * rp)).sqrt().is_nan());
        assert!(rel((-f * (r - rp) / (PI * dp * rp)).sqrt(), qt.contact_radius) < 1e-8);
    }
    // At f = 0 the contact is a point and the free part a sphere touching the plane.
    let z = s.zero_force();
    assert_eq!(z.contact_radius, 0.0);
    let r = z.curvature_radius;
    let d = r + (r * r - p.pipette_radius.powi(2)).sqrt();
    assert!(
        rel(z.extension, d) < 1e-9,
        "D0 {:e} vs sphere {d:e}",
        z.extension
    );
}

/// Adhesion's unbinding bound f* (Eq. 20) where Rc = R_c* (Eq. 21): the
/// shooting's limit against the quadrature's (which finds it as the margin
/// Rc - R sin(psi_c)/2 crossing zero along its own branch).
#[test]
fn unbinding_bound_is_eq20_and_eq21() {
    let p = Params {
        contact: Contact::Free,
        adhesion_energy: 2e-6,
        ..Params::default()
    };
    let s = solver(&p, 1e-11);
    let q = Roulette::new(&p.model_scene(), p.pressure).expect("quadrature");
    let limit = s.force_limit().expect("adhesion has f*").state.clone();
    let ql = q.force_maximum().expect("the quadrature's f*");
    for (key, a, b) in [
        ("f*", limit.force, ql.force),
        ("Rc*", limit.contact_radius, ql.contact_radius),
        ("psi_c", limit.contact_angle, ql.contact_angle),
        ("R", limit.curvature_radius, ql.curvature_radius),
    ] {
        assert!(rel(a, b) < 1e-8, "{key}: {a:e} vs quadrature {b:e}");
    }
    let f_star = ql.force;
    assert!(matches!(
        s.solve_force(1.001 * f_star),
        Err(ModelError::BeyondUnbinding { .. })
    ));
    let below = s.solve_force(0.999 * f_star).expect("below f*");
    assert!(below.contact_radius > limit.contact_radius);
    // At f = 0 with adhesion: the quadrature's truncated sphere.
    let (z, qz) = (s.zero_force(), q.zero_force());
    assert!(rel(z.contact_radius, qz.contact_radius) < 1e-9);
    assert!(rel(z.contact_angle, qz.contact_angle) < 1e-9);
}

#[test]
fn pulling_through_psi_c_90_degrees_is_continuous() {
    let p = Params::default();
    let s = solver(&p, 1e-10);
    let fold = s
        .force_limit()
        .expect("fixed contact has f_max")
        .state
        .clone();
    // f_max sits where the contact angle passes 90 degrees (DESIGN.md).
    assert!(
        (fold.contact_angle - PI / 2.0).abs() < 0.01,
        "psi_c at f_max = {}",
        fold.contact_angle
    );
    let (a, b) = (0.7 * fold.deflection, 1.04 * fold.deflection);
    let n = 200;
    let mut prev = s.solve_displacement(a, None).expect("start");
    let mut crossed = false;
    let mut f_seen: f64 = 0.0;
    for i in 1..=n {
        let d = a + (b - a) * i as f64 / n as f64;
        let st = s
            .solve_displacement(d, Some(&prev))
            .expect("branch continues past the fold");
        let step = d - prev.deflection;
        assert!(
            st.contact_angle > prev.contact_angle,
            "psi_c must grow along the branch"
        );
        let jump = (st.force - prev.force).abs();
        assert!(
            jump <= 2.0 * prev.stiffness.abs().max(st.stiffness.abs()) * step + 1e-18,
            "jump {jump:e} at {d:e}"
        );
        crossed |= prev.contact_angle < PI / 2.0 && st.contact_angle >= PI / 2.0;
        assert_eq!(st.past_force_maximum, st.stiffness < 0.0);
        f_seen = f_seen.max(st.force);
        prev = st;
    }
    assert!(crossed, "the sweep crosses psi_c = 90 deg");
    assert!(prev.past_force_maximum);
    assert!(f_seen <= fold.force * (1.0 + 1e-9) && f_seen > fold.force * (1.0 - 1e-4));
    assert!(matches!(
        s.solve_force(1.001 * fold.force),
        Err(ModelError::BeyondForceMaximum { .. })
    ));
}

#[test]
fn area_stretch_at_the_reference_pressure_keeps_the_reference_state() {
    let p = Params {
        area_modulus: 0.5,
        ..Params::default()
    };
    let z = solver(&p, 1e-12).zero_force();
    assert!(rel(z.curvature_radius, p.cell_radius) < 1e-10);
    assert!(rel(z.area, p.cell().area()) < 1e-12);
    // At twice the pressure the tension doubles about, and the area grows by sigma/K_A.
    let mut q = p.clone();
    q.pressure = 2.0 * p.pressure;
    let z2 = solver(&q, 1e-12).zero_force();
    let sigma0 = tension(p.pressure, p.cell_radius, p.pipette_radius);
    let a_ref = p.cell().area() / (1.0 + sigma0 / p.area_modulus);
    assert!(rel(z2.area, a_ref * (1.0 + z2.tension / p.area_modulus)) < 1e-10);
    assert!(z2.area > z.area);
}

#[test]
fn small_pushes_on_a_free_contact_converge_with_the_tolerance() {
    // The contact is a boundary layer as wide as Rc: tiny pushes must still
    // resolve it (a step mesh made for another Rc must not be reused).
    let p = Params {
        contact: Contact::Free,
        ..Params::default()
    };
    let (coarse, fine) = (solver(&p, 1e-10), solver(&p, 1e-13));
    for d in [-1e-9, -1e-8, -1e-7] {
        let a = coarse.solve_displacement(d, None).expect("push").force;
        let b = fine.solve_displacement(d, None).expect("push").force;
        assert!(rel(a, b) < 1e-6, "dD = {d:e}: {a:e} vs {b:e}");
        // Warm-started from a very different push, the same answer.
        let far = coarse.solve_displacement(-5e-7, None).expect("push");
        let warm = coarse
            .solve_displacement(d, Some(&far))
            .expect("push")
            .force;
        assert!(rel(warm, b) < 1e-6, "warm dD = {d:e}: {warm:e} vs {b:e}");
    }
}

#[test]
fn far_warm_starts_stay_on_the_branch() {
    // Near the end of a pull the family folds back in D: a solve warm-started
    // from far away must not land on the other branch.
    let p = Params::default();
    let s = solver(&p, 1e-10);
    let end = s.pull_end().expect("the pull branch ends");
    let far = s.solve_displacement(-1e-6, None).expect("indentation");
    let mut prev = s.zero_force();
    let n = 400;
    for i in 1..=n {
        let d = 0.995 * end * i as f64 / n as f64;
        prev = s.solve_displacement(d, Some(&prev)).expect("sweep");
        if i % 50 == 0 {
            let cold = s.solve_displacement(d, None).expect("cold");
            let warm = s.solve_displacement(d, Some(&far)).expect("warm from far");
            assert!(
                rel(cold.force, prev.force) < 1e-8,
                "cold at {d:e}: {:e} vs {:e}",
                cold.force,
                prev.force
            );
            assert!(
                rel(warm.force, prev.force) < 1e-8,
                "warm at {d:e}: {:e} vs {:e}",
                warm.force,
                prev.force
            );
        }
    }
}
