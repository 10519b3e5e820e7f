//! The figures the README and docs/physics.md state (the CLI examples, the
//! limits table), each computed by the shooting and by the quadrature (the
//! exact tier's method, src/model/roulette/), which must agree
//! to 1e-8, and each equal to the printed digits.

use bfp_force::model::roulette::{Roulette, RouletteLimit};
use bfp_force::model::{Contact, LimitKind, ModelScene, SolveOptions, Solver};
use bfp_force::scene::{Params, CMH2O};

fn example() -> Params {
    Params::default()
}

fn with(f: impl FnOnce(&mut Params)) -> Params {
    let mut p = example();
    f(&mut p);
    p
}

fn both(p: &Params) -> (Solver, Roulette) {
    let scene: ModelScene = p.model_scene();
    (
        Solver::new(&scene, p.pressure, SolveOptions::default()).expect("shooting"),
        Roulette::new(&scene, p.pressure).expect("quadrature"),
    )
}

/// `a` and `b` agree to 1e-8 and round to `printed` at its number of digits.
fn pinned(what: &str, a: f64, b: f64, printed: f64, digits: i32) {
    assert!(
        (a - b).abs() <= 1e-8 * b.abs(),
        "{what}: shooting {a:e}, quadrature {b:e}"
    );
    let unit = 10f64.powi(-digits);
    assert!(
        (b - printed).abs() <= 0.5 * unit,
        "{what}: {b} does not print as {printed}"
    );
}

#[test]
fn fig3_forces_at_437_nm() {
    for (cmh2o, printed) in [(2.5, 250.216), (7.5, 750.649)] {
        let p = with(|p| p.pressure = cmh2o * CMH2O);
        let (s, q) = both(&p);
        let a = s.solve_displacement(437e-9, None).unwrap().force * 1e12;
        let b = q.solve_deflection(437e-9).unwrap().force * 1e12;
        pinned(&format!("f(437 nm) at {cmh2o} cmH2O, pN"), a, b, printed, 3);
    }
}

#[test]
fn example_cell_force_maximum_and_pull_end() {
    let (s, q) = both(&example());
    let fmax = s.force_limit().unwrap();
    assert_eq!(fmax.kind, LimitKind::ForceMaximum);
    let qmax = q.force_maximum().unwrap();
    pinned(
        "f_max, pN",
        fmax.state.force * 1e12,
        qmax.force * 1e12,
        887.542,
        3,
    );
    // The fold is flat in psi_c: the angle is known to about 1e-6 there.
    assert!((fmax.state.contact_angle - qmax.contact_angle).abs() < 1e-5);
    assert!((qmax.contact_angle.to_degrees() - 89.91).abs() < 0.005);
    // At a fold f is quadratic in dD: locating it to 1e-12 in f places it
    // to about 1e-6 in dD.
    let (a, b) = (fmax.state.deflection, qmax.deflection);
    assert!((a - b).abs() < 1e-6 * b, "dD at f_max: {a:e} vs {b:e}");
    assert!((b * 1e9 - 2982.4).abs() < 0.05);
    // The largest deflection with a solution (where dD itself turns): the
    // quadrature past it has none.
    let end = s.pull_end().unwrap() * 1e9;
    assert!((end - 3180.8).abs() < 0.05, "pull end {end} nm");
    assert!(q.solve_deflection(0.999 * end * 1e-9).is_ok());
    assert!(q.solve_deflection(1.001 * end * 1e-9).is_err());
}

#[test]
fn push_limits_of_every_contact() {
    // (scene, kind, force pN printed, deflection nm printed)
    let cases: [(Params, LimitKind, RouletteLimit, f64, f64); 4] = [
        (
            example(),
            LimitKind::PushLimit,
            RouletteLimit::PipetteFace,
            -989.19,
            -1214.9,
        ),
        (
            with(|p| p.contact = Contact::Free),
            LimitKind::PushLimit,
            RouletteLimit::PipetteFace,
            -992.92,
            -1205.3,
        ),
        (
            with(|p| {
                p.contact = Contact::Free;
                p.adhesion_energy = 2e-6;
            }),
            LimitKind::PushLimit,
            RouletteLimit::PipetteFace,
            -992.28,
            -1191.5,
        ),
        (
            with(|p| {
                p.contact = Contact::Free;
                p.adhesion_energy = 3e-5;
            }),
            LimitKind::PushLimit,
            RouletteLimit::PipetteFace,
            -975.19,
            -1031.6,
        ),
    ];
    for (p, kind, qkind, force, deflection) in cases {
        let (s, q) = both(&p);
        let l = s.push_limit().unwrap();
        assert_eq!(l.kind, kind, "{p:?}");
        assert_eq!(q.push_limit_kind(), Some(qkind));
        let ql = q.push_limit().unwrap();
        pinned(
            "push limit, pN",
            l.state.force * 1e12,
            ql.force * 1e12,
            force,
            2,
        );
        pinned(
            "push limit dD, nm",
            l.state.deflection * 1e9,
            ql.deflection * 1e9,
            deflection,
            1,
        );
    }
    // For psi_c = 0 the face is exactly Rc = Rp.
    let (s, _) = both(&with(|p| p.contact = Contact::Free));
    let l = s.push_limit().unwrap();
    assert!((l.state.contact_radius - 1.25e-6).abs() < 1e-12);
}

#[test]
fn adhesion_unbinding_bounds() {
    for (gamma, printed, rc0) in [(2e-6, 18.809, None), (3e-5, 274.968, Some(1.3995))] {
        let p = with(|p| {
            p.contact = Contact::Free;
            p.adhesion_energy = gamma;
        });
        let (s, q) = both(&p);
        let l = s.force_limit().unwrap();
        assert_eq!(l.kind, LimitKind::Unbinding);
        let ql = q.force_maximum().unwrap();
        pinned("f*, pN", l.state.force * 1e12, ql.force * 1e12, printed, 3);
        if let Some(rc0) = rc0 {
            // Wider than the pipette (1.25 um) at f = 0: accepted.
            let z = s.zero_force().contact_radius * 1e6;
            pinned(
                "Rc at f = 0, um",
                z,
                q.zero_force().contact_radius * 1e6,
                rc0,
                4,
            );
        }
    }
}

#[test]
fn linear_springs_and_their_range() {
    let (s, q) = both(&example());
    let r = s.stiffness_report().unwrap();
    // Eq. 29 against the quadrature's own slope at f = 0 (exact derivatives).
    pinned(
        "Eq. 29, pN/nm",
        r.k_eq29 * 1e3,
        q.zero_force().stiffness * 1e3,
        0.637968,
        6,
    );
    assert!(((r.k_eq30 / r.k_eq29 - 1.0) * 100.0 - -0.076).abs() < 0.0005);
    assert!(((r.k_evans / r.k_eq29 - 1.0) * 100.0 - -29.1).abs() < 0.05);
    // Within 1 % of the quadrature's force up to the range, not beyond.
    let range = r.linear_range;
    assert!((range * 1e9 - 41.0).abs() < 0.5, "linear range {range:e}");
    for side in [1.0, -1.0] {
        let inside = q.solve_deflection(side * 0.99 * range).unwrap().force;
        assert!((r.k_eq29 * side * 0.99 * range - inside).abs() <= 0.01 * inside.abs());
    }
    let outside: Vec<f64> = [1.0, -1.0]
        .iter()
        .map(|side| {
            let f = q.solve_deflection(side * 1.05 * range).unwrap().force;
            (r.k_eq29 * side * 1.05 * range - f).abs() / f.abs()
        })
        .collect();
    assert!(outside.iter().any(|&e| e > 0.01), "{outside:?}");
}

#[test]
fn a_thin_rod_ends_where_it_wraps() {
    let p = with(|p| p.contact_radius = 0.3e-6);
    let (s, q) = both(&p);
    let l = s.push_limit().unwrap();
    let ql = q.push_limit().unwrap();
    pinned(
        "thin rod push limit, pN",
        l.state.force * 1e12,
        ql.force * 1e12,
        -567.32,
        2,
    );
    assert!((l.state.contact_angle.to_degrees() - -90.0).abs() < 0.2);
}

/// README: the exact tier's bound at the Fig. 3 point is 1e-12 of the force
/// (printed 9.7e-13), and the force is within it of the shooting's within
/// the shooting's own bound (the other method).
#[test]
fn exact_tier_bound_at_437_nm() {
    let p = Params {
        tier: bfp_force::scene::Tier::Exact,
        ..example()
    };
    let mut e = bfp_force::tiers::Estimator::new(&p).expect("estimator");
    let est = e.estimate(4.37e-7);
    let relative = est.error_bound / est.force.abs();
    assert!(relative <= 1e-12, "{relative:e}");
    assert_eq!(format!("{relative:.1e}"), "9.7e-13");
    let (shooting, _) = both(&p);
    let s = shooting
        .solve_displacement(4.37e-7, None)
        .expect("shooting");
    let allowed =
        est.error_bound + bfp_force::tiers::exact_error_bound(&shooting, s.force, s.stiffness);
    assert!((est.force - s.force).abs() <= allowed);
}
