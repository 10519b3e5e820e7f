//! The quadrature solver (src/model/roulette/) against the independent
//! reference solutions, closed forms written here from the problem
//! statement, Eq. 29, and the physics of its limits.

use std::f64::consts::PI;

use bfp_force::model::roulette::{Roulette, RouletteLimit, RouletteState, DEFAULT_TOLERANCE};
use bfp_force::model::stiffness::ZeroForceGeometry;
use bfp_force::model::{Cell, Contact, ModelError, ModelScene};

mod common;
use common::{close, params_of, reference_cases as cases};

/// 2.5 cmH2O, the paper's example pressure.
const DP: f64 = 245.16625;

/// The paper's example cell: R0 3 um, Rp 1.25 um, Rc 0.75 um, Lp0 4 um.
fn example(contact: Contact) -> ModelScene {
    ModelScene {
        cell: Cell {
            pipette_radius: 1.25e-6,
            cell_radius: 3.0e-6,
            contact_radius: 0.75e-6,
            projection_length: 4.0e-6,
        },
        contact,
        reference_pressure: DP,
        area_modulus: 0.0,
        adhesion_energy: 0.0,
        series_stiffness: 0.0,
    }
}

fn with_adhesion(gamma: f64) -> ModelScene {
    ModelScene {
        adhesion_energy: gamma,
        ..example(Contact::Free)
    }
}

fn solver(scene: &ModelScene, pressure: f64) -> Roulette {
    Roulette::new(scene, pressure).unwrap_or_else(|e| panic!("{scene:?}: {e}"))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn every_reference_case_to_1e_8() {
    let all = cases();
    for case in all["cases"].as_array().expect("cases") {
        let name = case["id"].as_str().expect("id");
        let params = params_of(&case["params"]);
        let s = solver(&params.model_scene(), params.pressure);
        let force = case["force"].as_f64().expect("force");
        let state = s
            .solve_force(force)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let got = serde_json::to_value(&state).expect("state serialises");
        for (key, want) in case["expected"].as_object().expect("expected") {
            let g = got[key]
                .as_f64()
                .unwrap_or_else(|| panic!("{name}: no key {key}"));
            close(name, key, g, want.as_f64().expect("number"), 1e-8);
        }
        // The inverse solves give the reference force back.
        if force != 0.0 {
            let d = case["expected"]["deflection"].as_f64().expect("deflection");
            let back = s.solve_deflection(d).expect("inverse solve");
            close(name, "force (deflection)", back.force, force, 1e-8);
            let back = s.solve_displacement(d).expect("inverse solve");
            close(name, "force (displacement)", back.force, force, 1e-8);
        }
    }
}

#[test]
fn reference_tension_and_eq29_slope_at_zero_force() {
    let all = cases();
    let case = &all["stiffness_example_cell_2.5cmH2O"];
    let params = params_of(&case["params"]);
    let z = solver(&params.model_scene(), params.pressure).zero_force();
    close(
        "stiffness",
        "tension",
        z.tension,
        case["tension"].as_f64().unwrap(),
        1e-12,
    );
    // The exact df/dD of the quadrature at f = 0 against the reference's Eq. 29.
    close(
        "stiffness",
        "k_eq29",
        z.stiffness,
        case["k_eq29"].as_f64().unwrap(),
        1e-10,
    );
}

// ---------------------------------------------------------------------------
// The f = 0 sphere, written here from the problem statement.

/// The f = 0 state of `scene` in closed form: (R, D0, Lp), R by bisection
/// of the area condition on [0.8 R0, 1.6 R0].
fn sphere(scene: &ModelScene, dp: f64) -> (f64, f64, f64) {
    let c = scene.cell;
    let (rp, v0, a0) = (c.pipette_radius, c.volume(), c.area());
    let tension = |r: f64, dp: f64| 0.5 * dp * r * rp / (r - rp);
    let a_req = |sigma: f64| {
        if scene.area_modulus > 0.0 {
            let sigma0 = tension(c.cell_radius, scene.reference_pressure);
            a0 / (1.0 + sigma0 / scene.area_modulus) * (1.0 + sigma / scene.area_modulus)
        } else {
            a0
        }
    };
    let state = |r: f64| {
        let sigma = tension(r, dp);
        // Contact edge: its radius and its signed height below the equator.
        let (rc, h_c) = match scene.contact {
            Contact::Fixed => (c.contact_radius, (r * r - c.contact_radius.powi(2)).sqrt()),
            Contact::Free if scene.adhesion_energy > 0.0 => {
                let cos = 1.0 - scene.adhesion_energy / sigma; // Young-Dupre, Eq. 18
                (r * (1.0 - cos * cos).sqrt(), r * cos)
            }
            Contact::Free => (0.0, r),
        };
        let h_p = (r * r - rp * rp).sqrt();
        let d = h_c + h_p;
        let v_free = PI * (r * r * d - (h_c.powi(3) + h_p.powi(3)) / 3.0);
        let lp = (v0 - v_free + PI * rp.powi(3) / 3.0) / (PI * rp * rp);
        let area = PI * rc * rc + 2.0 * PI * r * d + 2.0 * PI * rp * lp;
        (area - a_req(sigma), d, lp)
    };
    let (mut lo, mut hi) = (0.8 * c.cell_radius, 1.6 * c.cell_radius);
    let f_lo = state(lo).0;
    assert!(f_lo * state(hi).0 < 0.0, "no bracket for {scene:?}");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if state(mid).0 * f_lo > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let r = 0.5 * (lo + hi);
    let (_, d, lp) = state(r);
    (r, d, lp)
}

#[test]
fn the_zero_force_sphere_in_closed_form() {
    let stretched = ModelScene {
        area_modulus: 0.5,
        ..example(Contact::Fixed)
    };
    let stretched_free = ModelScene {
        area_modulus: 0.05,
        ..example(Contact::Free)
    };
    let long = ModelScene {
        cell: Cell {
            projection_length: 12e-6,
            ..example(Contact::Free).cell
        },
        adhesion_energy: 2.4e-4,
        ..example(Contact::Free)
    };
    for (name, scene, dp) in [
        ("fixed", example(Contact::Fixed), DP),
        ("fixed at 5 cmH2O", example(Contact::Fixed), 2.0 * DP),
        ("fixed, K_A, 5 cmH2O", stretched, 2.0 * DP),
        ("free", example(Contact::Free), DP),
        ("free, K_A, 1.25 cmH2O", stretched_free, 0.5 * DP),
        ("adhesion 2e-6", with_adhesion(2e-6), DP),
        ("adhesion 3e-5", with_adhesion(3e-5), DP),
        // psi_c = 97 deg: the contact lies past the equator.
        ("adhesion 2.4e-4, Lp0 12 um", long, DP),
    ] {
        let (r, d0, lp) = sphere(&scene, dp);
        let s = solver(&scene, dp);
        let z = s.zero_force();
        for (key, got, want) in [
            ("R", z.curvature_radius, r),
            ("D0", z.extension, d0),
            ("Lp", z.projection_length, lp),
        ] {
            assert!(rel(got, want) < 1e-12, "{name}: {key} {got:e} vs {want:e}");
        }
        // The quadrature at a vanishing force meets the same sphere (for a
        // free point contact the force must be tiny: dD ~ f ln f).
        let tiny = if scene.contact == Contact::Free && scene.adhesion_energy == 0.0 {
            -1e-27
        } else {
            1e-24
        };
        let q = s.solve_force(tiny).expect("a tiny force");
        for (key, got, want) in [
            ("R", q.curvature_radius, r),
            ("D", q.extension, d0),
            ("Lp", q.projection_length, lp),
        ] {
            assert!(
                rel(got, want) < 1e-12,
                "{name} (quadrature): {key} {got:e} vs {want:e}"
            );
        }
    }
}

// ---------------------------------------------------------------------------
// Eq. 29.

#[test]
fn eq29_is_the_slope_at_zero_force_of_a_glued_contact() {
    let thin = ModelScene {
        cell: Cell {
            contact_radius: 0.3e-6,
            ..example(Contact::Fixed).cell
        },
        ..example(Contact::Fixed)
    };
    let narrow = ModelScene {
        cell: Cell {
            pipette_radius: 0.8e-6,
            ..example(Contact::Fixed).cell
        },
        ..example(Contact::Fixed)
    };
    let stretched = ModelScene {
        area_modulus: 0.5,
        ..example(Contact::Fixed)
    };
    for (name, scene, dp) in [
        ("example", example(Contact::Fixed), DP),
        ("thin contact", thin, DP),
        ("narrow pipette, 7.5 cmH2O", narrow, 3.0 * DP),
        ("K_A, 5 cmH2O", stretched, 2.0 * DP),
    ] {
        // Eq. 29 assumes a constant area; with K_A the area follows the
        // tension and the slope is a little lower.
        let (bound, off) = if scene.area_modulus > 0.0 {
            (1e-3, 1e-5)
        } else {
            (1e-6, 0.0)
        };
        let s = solver(&scene, dp);
        let z = s.zero_force();
        let k29 = ZeroForceGeometry {
            cell_radius: z.curvature_radius,
            pipette_radius: scene.cell.pipette_radius,
            contact_radius: scene.cell.contact_radius,
            pressure: dp,
        }
        .k_eq29();
        // Secant slopes through +-h, Richardson-extrapolated in h^2.
        let slope = |h: f64| {
            let up = s.solve_force(h).expect("pull").deflection;
            let down = s.solve_force(-h).expect("push").deflection;
            2.0 * h / (up - down)
        };
        let h = 2e-12;
        let k = (4.0 * slope(h) - slope(2.0 * h)) / 3.0;
        let e = rel(k, k29);
        assert!(
            e < bound && e >= off,
            "{name}: slope {k:e} vs Eq. 29 {k29:e}"
        );
        // The exact derivative at f = 0: Eq. 29 too (and the slope always).
        assert!(
            rel(z.stiffness, k) < 1e-8,
            "{name}: {:e} vs {k:e}",
            z.stiffness
        );
        if off == 0.0 {
            assert!(
                rel(z.stiffness, k29) < 1e-10,
                "{name}: df/dD at f = 0 {:e} vs Eq. 29 {k29:e}",
                z.stiffness
            );
        }
    }
}

#[test]
fn femtonewton_deflections_keep_their_digits() {
    // At 1 fN the deflection is 1.6 pm, a difference of 5.6 um extensions;
    // its odd part must still be the linear response (the cubic term is
    // 1e-12 relative).
    let s = solver(&example(Contact::Fixed), DP);
    let k29 = ZeroForceGeometry {
        cell_radius: 3e-6,
        pipette_radius: 1.25e-6,
        contact_radius: 0.75e-6,
        pressure: DP,
    }
    .k_eq29();
    let f = 1e-15;
    let up = s.solve_force(f).unwrap().deflection;
    let down = s.solve_force(-f).unwrap().deflection;
    let k = 2.0 * f / (up - down);
    assert!(rel(k, k29) < 1e-8, "{k:e} vs {k29:e}");
    // A free point contact at -1 fN (Rc 0.6 nm, the steepest integrand):
    // the default tolerance against a much tighter one.
    let scene = example(Contact::Free);
    let a = solver(&scene, DP).solve_force(-f).unwrap();
    let b = Roulette::with_tolerance(&scene, DP, 1e-14)
        .unwrap()
        .solve_force(-f)
        .unwrap();
    assert!(
        rel(a.deflection, b.deflection) < 1e-8,
        "{:e} vs {:e}",
        a.deflection,
        b.deflection
    );
}

// ---------------------------------------------------------------------------
// The pipette face and the other ends of the pushing branch.

/// sin(psi_p) from the reported R, sigma and f by Eq. 11 at rho = Rp.
fn face_sine(s: &RouletteState, rp: f64) -> f64 {
    rp / s.curvature_radius + s.force / (2.0 * PI * s.tension * rp)
}

#[test]
fn a_free_contact_meets_the_pipette_face_exactly_at_rc_equal_rp() {
    let wide = ModelScene {
        cell: Cell {
            pipette_radius: 1.0e-6,
            ..example(Contact::Free).cell
        },
        area_modulus: 0.5,
        ..example(Contact::Free)
    };
    for (name, scene, dp) in [
        ("example", example(Contact::Free), DP),
        ("Rp 1 um, K_A, 5 cmH2O", wide, 2.0 * DP),
    ] {
        let rp = scene.cell.pipette_radius;
        let s = solver(&scene, dp);
        let limit = s.push_limit().expect("a push limit");
        assert_eq!(
            s.push_limit_kind(),
            Some(RouletteLimit::PipetteFace),
            "{name}"
        );
        assert!(
            rel(limit.contact_radius, rp) < 1e-9,
            "{name}: Rc {:e}",
            limit.contact_radius
        );
        assert!(face_sine(&limit, rp).abs() < 1e-9, "{name}");
        let inside = s
            .solve_force(0.999 * limit.force)
            .expect("inside the limit");
        assert!(
            inside.contact_radius < rp && inside.face_sine > 0.0,
            "{name}"
        );
        assert!(
            matches!(
                s.solve_force(1.001 * limit.force),
                Err(ModelError::PushLimit { .. })
            ),
            "{name}"
        );
    }
    let f = solver(&example(Contact::Free), DP)
        .push_limit()
        .unwrap()
        .force;
    assert!((f + 992.9e-12).abs() < 0.05e-12, "free push limit {f:e} N");
}

#[test]
fn the_glued_example_cell_meets_the_pipette_face_before_the_rod_wraps() {
    let rp = 1.25e-6;
    let s = solver(&example(Contact::Fixed), DP);
    let limit = s.push_limit().expect("a push limit");
    assert_eq!(s.push_limit_kind(), Some(RouletteLimit::PipetteFace));
    assert!(face_sine(&limit, rp).abs() < 1e-10 && limit.face_sine.abs() < 1e-10);
    // Well before the rod wrap, and with Rc (glued, 0.75 um) far from Rp:
    // the face is not Rc = Rp here.
    assert!(limit.contact_angle > -0.6 && limit.contact_angle < -0.4);
    assert_eq!(limit.contact_radius, 0.75e-6);
    assert!(
        (limit.force + 989.19e-12).abs() < 0.01e-12,
        "{:e}",
        limit.force
    );
    assert!(s.solve_force(0.999 * limit.force).unwrap().face_sine > 0.0);
    assert!(s.solve_force(1.001 * limit.force).is_err());
    assert!(s.solve_deflection(1.001 * limit.deflection).is_err());
}

#[test]
fn a_thin_rod_wraps_before_the_face() {
    let thin = ModelScene {
        cell: Cell {
            contact_radius: 0.3e-6,
            ..example(Contact::Fixed).cell
        },
        ..example(Contact::Fixed)
    };
    let s = solver(&thin, DP);
    let limit = s.push_limit().expect("a push limit");
    // The force has its minimum a hair before psi_c = -90 deg (c = Rc (sin
    // psi_c - Rc/R) is stationary in psi_c there): that or the wrap itself.
    let kind = s.push_limit_kind();
    assert!(
        matches!(
            kind,
            Some(RouletteLimit::RodWrap | RouletteLimit::BranchEnd)
        ),
        "{kind:?}"
    );
    assert!(
        (limit.contact_angle + 0.5 * PI).abs() < 3e-3,
        "{}",
        limit.contact_angle
    );
    assert!(face_sine(&limit, 1.25e-6) > 0.1);
    assert!(s.solve_force(0.999 * limit.force).is_ok());
    assert!(matches!(
        s.solve_force(1.001 * limit.force),
        Err(ModelError::IndentationLimit { .. } | ModelError::BeyondDomain { .. })
    ));
}

#[test]
fn with_adhesion_the_face_is_not_rc_equal_rp() {
    let rp = 1.25e-6;
    let s = solver(&with_adhesion(2e-6), DP);
    let limit = s.push_limit().expect("a push limit");
    assert_eq!(s.push_limit_kind(), Some(RouletteLimit::PipetteFace));
    assert!(face_sine(&limit, rp).abs() < 1e-10);
    assert!(
        limit.contact_radius > 1.1 * rp,
        "Rc {:e}",
        limit.contact_radius
    );
    // A contact wider than the pipette short of the face is a state.
    let wide = s.at_contact_parameter(1.3e-6).expect("Rc 1.3 um");
    assert!(wide.force < 0.0 && wide.face_sine > 0.0);
    assert!(s.at_contact_parameter(1.01 * limit.contact_radius).is_err());
}

#[test]
fn strong_adhesion_truncated_spheres_are_states() {
    let rp = 1.25e-6;
    // gamma = 3e-5: the f = 0 contact is wider than the pipette.
    let s = solver(&with_adhesion(3e-5), DP);
    let z = s.zero_force();
    assert!(z.contact_radius > 1.1 * rp, "Rc {:e}", z.contact_radius);
    for f in [100e-12, -500e-12] {
        let st = s.solve_force(f).unwrap();
        let back = s.solve_deflection(st.deflection).unwrap();
        assert!(rel(back.force, f) < 1e-9);
    }
    // gamma = 2.4e-4 with a long projection: psi_c = 97 deg, past the equator.
    let long = ModelScene {
        cell: Cell {
            projection_length: 12e-6,
            ..example(Contact::Free).cell
        },
        adhesion_energy: 2.4e-4,
        ..example(Contact::Free)
    };
    let s = solver(&long, DP);
    let z = s.zero_force();
    assert!(z.contact_angle > 0.5 * PI);
    for f in [100e-12, -200e-12] {
        let st = s.solve_force(f).unwrap();
        assert!(st.contact_angle > 0.5 * PI);
        let back = s.solve_deflection(st.deflection).unwrap();
        assert!(rel(back.force, f) < 1e-9);
    }
}

#[test]
fn a_short_projection_runs_out() {
    let short = ModelScene {
        cell: Cell {
            projection_length: 1.5e-6,
            ..example(Contact::Fixed).cell
        },
        ..example(Contact::Fixed)
    };
    let s = solver(&short, DP);
    assert_eq!(
        s.push_limit_kind(),
        Some(RouletteLimit::ProjectionExhausted)
    );
    assert!(rel(s.push_limit().unwrap().projection_length, 1.25e-6) < 1e-9);
    assert!(s.force_maximum().is_none(), "Lp = Rp comes before the fold");
    assert!(matches!(
        s.solve_force(700e-12),
        Err(ModelError::ProjectionExhausted { .. })
    ));
}

// ---------------------------------------------------------------------------
// The pulling branch.

#[test]
fn the_force_maximum_of_the_example_cell() {
    let s = solver(&example(Contact::Fixed), DP);
    let top = s.force_maximum().expect("a fold");
    // The ODE shooting's figure, to the digits it was given in.
    assert!(
        (top.force - 887.542e-12).abs() < 0.0005e-12,
        "{:e}",
        top.force
    );
    assert!(
        top.stiffness.abs() < 1e-9,
        "df/dD {:e} at the fold",
        top.stiffness
    );
    // It is the maximum of f(psi_c) along the branch.
    let psi = top.contact_angle;
    for dpsi in [-1e-2, -1e-3, 1e-3, 1e-2] {
        let near = s.at_contact_parameter(psi + dpsi).unwrap();
        assert!(
            near.force < top.force,
            "f({:.4}) = {:e}",
            psi + dpsi,
            near.force
        );
    }
    let below = s.solve_force(top.force * (1.0 - 1e-9)).unwrap();
    assert!(below.contact_angle < psi);
    assert!(matches!(
        s.solve_force(top.force * (1.0 + 1e-9)),
        Err(ModelError::BeyondForceMaximum { .. })
    ));
}

#[test]
fn deflection_control_passes_the_fold_and_psi_c_90_deg() {
    let s = solver(&example(Contact::Fixed), DP);
    let top = s.force_maximum().unwrap();
    let past = s.solve_deflection(3.1e-6).expect("past the fold");
    assert!(past.deflection > top.deflection && past.force < top.force);
    assert!(past.contact_angle > 0.5 * PI);
    assert!(past.stiffness < 0.0);
    // The same force is met before the fold under force control.
    let pre = s.solve_force(past.force).unwrap();
    assert!(pre.contact_angle < top.contact_angle && pre.deflection < top.deflection);
    // psi_c = 90 deg, where the contact edge passes the neck, is smooth.
    let q = |p: f64| s.at_contact_parameter(p).unwrap();
    let h = 1e-4;
    let (a, b, c) = (q(0.5 * PI - h), q(0.5 * PI), q(0.5 * PI + h));
    for (key, fa, fb, fc) in [
        ("D", a.extension, b.extension, c.extension),
        (
            "R",
            a.curvature_radius,
            b.curvature_radius,
            c.curvature_radius,
        ),
        (
            "Lp",
            a.projection_length,
            b.projection_length,
            c.projection_length,
        ),
    ] {
        // Second differences O(h^2), first differences O(h).
        assert!((fa - 2.0 * fb + fc).abs() < 1e-6 * fb, "{key}");
        assert!((fc - fa).abs() > 1e-9 * fb || key == "R", "{key}");
    }
    // Under deflection control the branch ends where D turns.
    assert!(matches!(
        s.solve_deflection(3.3e-6),
        Err(ModelError::BeyondDomain { .. })
    ));
}

#[test]
fn adhesion_pulls_end_at_f_star() {
    let s = solver(&with_adhesion(2e-6), DP);
    let top = s.force_maximum().expect("an unbinding state");
    let r_sin = top.curvature_radius * top.contact_angle.sin();
    assert!(rel(top.contact_radius, 0.5 * r_sin) < 1e-9, "Eq. 21");
    // Eq. 20 with the state's own R and sigma.
    let gamma = 2e-6;
    let f_star = PI * top.curvature_radius * gamma * (1.0 - gamma / (2.0 * top.tension));
    assert!(rel(top.force, f_star) < 1e-12);
    assert!(
        (top.force - 18.809e-12).abs() < 0.001e-12,
        "{:e}",
        top.force
    );
    let below = s.solve_force(top.force * (1.0 - 1e-9)).unwrap();
    assert!(below.contact_radius > top.contact_radius);
    assert!(matches!(
        s.solve_force(top.force * (1.0 + 1e-9)),
        Err(ModelError::BeyondUnbinding { .. })
    ));
    // Along the branch R moves, so the force peaks a hair before Rc*:
    // Eq. 20's f* is not quite the branch's largest force.
    let s = solver(&with_adhesion(3e-5), DP);
    let top = s.force_maximum().unwrap();
    let before = s.at_contact_parameter(top.contact_radius * 1.001).unwrap();
    assert!(before.force > top.force);
    assert!(rel(before.force, top.force) < 1e-5);
}

// ---------------------------------------------------------------------------
// Derivatives, inverse solves, boundary conditions.

#[test]
fn stiffness_matches_a_central_difference_along_the_branch() {
    let stretched = ModelScene {
        area_modulus: 0.5,
        ..example(Contact::Free)
    };
    let cases: [(&str, ModelScene, f64, &[f64]); 4] = [
        (
            "fixed",
            example(Contact::Fixed),
            DP,
            &[250e-12, 800e-12, -500e-12],
        ),
        (
            "free",
            example(Contact::Free),
            DP,
            &[-50e-12, -300e-12, -900e-12],
        ),
        ("free, K_A", stretched, 2.0 * DP, &[-300e-12]),
        ("adhesion", with_adhesion(3e-5), DP, &[100e-12, -300e-12]),
    ];
    for (name, scene, dp, forces) in cases {
        let s = solver(&scene, dp);
        for &f in forces {
            let st = s.solve_force(f).unwrap();
            let p = st.contact_parameter;
            let h = 1e-5
                * if scene.contact == Contact::Fixed {
                    1.0
                } else {
                    p
                };
            let (a, b) = (
                s.at_contact_parameter(p + h).unwrap(),
                s.at_contact_parameter(p - h).unwrap(),
            );
            let k = (a.force - b.force) / (a.extension - b.extension);
            assert!(
                rel(st.stiffness, k) < 1e-7,
                "{name} at {f:e}: {:e} vs {k:e}",
                st.stiffness
            );
        }
    }
    // Past the fold too.
    let s = solver(&example(Contact::Fixed), DP);
    let st = s.at_contact_parameter(1.7).unwrap();
    let (a, b) = (
        s.at_contact_parameter(1.7 + 1e-5).unwrap(),
        s.at_contact_parameter(1.7 - 1e-5).unwrap(),
    );
    let k = (a.force - b.force) / (a.extension - b.extension);
    assert!(rel(st.stiffness, k) < 1e-7);
}

#[test]
fn displacement_with_a_series_spring() {
    let k = 2e-3;
    let scene = ModelScene {
        series_stiffness: k,
        ..example(Contact::Fixed)
    };
    let s = solver(&scene, DP);
    for f in [-600e-12, -10e-12, 30e-12, 600e-12] {
        let st = s.solve_force(f).unwrap();
        assert!((st.displacement - st.deflection - f / k).abs() < 1e-20);
        let back = s.solve_displacement(st.displacement).unwrap();
        assert!(rel(back.force, f) < 1e-9, "{f:e}: {:e}", back.force);
        assert!(rel(back.deflection, st.deflection) < 1e-9);
    }
    // A soft spring: X turns past the fold, which ends displacement control.
    let soft = ModelScene {
        series_stiffness: 1e-4,
        ..example(Contact::Fixed)
    };
    let s = solver(&soft, DP);
    assert!(s.solve_displacement(1e-5).is_ok());
    assert!(matches!(
        s.solve_displacement(2e-5),
        Err(ModelError::SnapThrough { .. })
    ));
}

#[test]
fn the_contact_boundary_conditions_hold() {
    // Free contact, psi_c = 0: Rc^2 = -f (R - Rp) / (pi dp Rp), Eq. 15 with
    // the sign the derivation from Eq. 11 gives (as printed it has none, and
    // a push would have no real Rc).
    let rp = 1.25e-6;
    let s = solver(&example(Contact::Free), DP);
    for f in [-10e-12, -400e-12] {
        let st = s.solve_force(f).unwrap();
        let r = st.curvature_radius;
        let rc2 = -f * (r - rp) / (PI * DP * rp);
        assert!(rel(st.contact_radius.powi(2), rc2) < 1e-12);
        assert_eq!(st.contact_angle, 0.0);
    }
    // Adhesion: Young-Dupre (Eq. 18) and the larger root of Eq. 19.
    let gamma = 3e-5;
    let s = solver(&with_adhesion(gamma), DP);
    for f in [50e-12, -400e-12] {
        let st = s.solve_force(f).unwrap();
        let (r, psi) = (st.curvature_radius, st.contact_angle);
        assert!(rel(gamma, st.tension * (1.0 - psi.cos())) < 1e-12);
        let half = 0.5 * r * psi.sin();
        let rc = half + (half * half - f * (r - rp) / (DP * PI * rp)).sqrt();
        assert!(rel(st.contact_radius, rc) < 1e-12);
    }
    // Glued: Eq. 11 at the contact edge, sin(psi_c) = Rc/R + c/Rc.
    let s = solver(&example(Contact::Fixed), DP);
    for f in [-300e-12, 300e-12] {
        let st = s.solve_force(f).unwrap();
        let c = f / (2.0 * PI * st.tension);
        let rc = st.contact_radius;
        assert!((st.contact_angle.sin() - rc / st.curvature_radius - c / rc).abs() < 1e-13);
        // The conserved volume (Eq. 2) and area (Eq. 1 = A0).
        assert!(rel(st.volume, example(Contact::Fixed).cell.volume()) < 1e-13);
        assert!(rel(st.area, example(Contact::Fixed).cell.area()) < 1e-13);
    }
}

// ---------------------------------------------------------------------------
// Convergence and input checks.

/// The numbers of a state's JSON (its flags compared apart).
fn keys(s: &RouletteState) -> Vec<(String, f64)> {
    let v = serde_json::to_value(s).unwrap();
    v.as_object()
        .unwrap()
        .iter()
        .filter_map(|(k, v)| Some((k.clone(), v.as_f64()?)))
        .collect()
}

#[test]
fn halving_the_quadrature_tolerance_changes_nothing() {
    let scenes = [
        (example(Contact::Fixed), [250e-12, -900e-12, 1e-12]),
        (example(Contact::Free), [-300e-12, -1e-12, -990e-12]),
        (with_adhesion(3e-5), [100e-12, -300e-12, 1e-12]),
    ];
    for (scene, forces) in scenes {
        let a = Roulette::with_tolerance(&scene, DP, DEFAULT_TOLERANCE).unwrap();
        let b = Roulette::with_tolerance(&scene, DP, 0.5 * DEFAULT_TOLERANCE).unwrap();
        let tight = Roulette::with_tolerance(&scene, DP, 1e-13).unwrap();
        for f in forces {
            let sa = a.solve_force(f).unwrap();
            for (other, bound) in [(&b, 1e-12), (&tight, 1e-12)] {
                let sb = other.solve_force(f).unwrap();
                assert_eq!(
                    sa.past_force_maximum, sb.past_force_maximum,
                    "{scene:?} at {f:e}"
                );
                for ((key, x), (_, y)) in keys(&sa).into_iter().zip(keys(&sb)) {
                    // Deflections are differences of extensions: compare
                    // against the extension; the stiffness carries the
                    // O(1e-9) of the last Newton step in R.
                    let (scale, bound) = match key.as_str() {
                        "deflection" | "displacement" => (sa.extension, bound),
                        "stiffness" => (y.abs(), 1e-7),
                        _ => (y.abs().max(1e-300), bound),
                    };
                    let err = (x - y).abs() / scale;
                    assert!(err < bound, "{scene:?} at {f:e}: {key} {x:e} vs {y:e}");
                }
            }
        }
    }
}

#[test]
fn bad_input_is_refused_with_its_name() {
    let base = example(Contact::Fixed);
    let refused =
        |scene: ModelScene, pressure: f64, quantity: &str| match Roulette::new(&scene, pressure) {
            Err(ModelError::InvalidInput { quantity: q, .. }) if q == quantity => {}
            other => panic!("{quantity}: {other:?}"),
        };
    refused(base, f64::NAN, "pressure");
    refused(base, -1.0, "pressure");
    let mut s = base;
    s.cell.pipette_radius = 3.0e-6;
    refused(s, DP, "pipette_radius");
    let mut s = base;
    s.cell.contact_radius = 0.0;
    refused(s, DP, "contact_radius");
    let mut s = base;
    s.cell.projection_length = 1.0e-6;
    refused(s, DP, "projection_length");
    refused(
        ModelScene {
            area_modulus: -1.0,
            ..base
        },
        DP,
        "area_modulus",
    );
    refused(
        ModelScene {
            adhesion_energy: 1e-6,
            ..base
        },
        DP,
        "adhesion_energy",
    );
    refused(
        ModelScene {
            series_stiffness: f64::INFINITY,
            ..base
        },
        DP,
        "series_stiffness",
    );
    refused(
        ModelScene {
            reference_pressure: 0.0,
            ..base
        },
        DP,
        "reference_pressure",
    );

    let s = solver(&base, DP);
    assert!(matches!(
        s.solve_force(f64::NAN),
        Err(ModelError::InvalidInput {
            quantity: "force",
            ..
        })
    ));
    let free = solver(&example(Contact::Free), DP);
    assert!(matches!(
        free.solve_force(1e-12),
        Err(ModelError::FreeContactCannotPull { .. })
    ));
    assert!(matches!(
        free.at_contact_parameter(-1e-7),
        Err(ModelError::InvalidInput {
            quantity: "contact_radius",
            ..
        })
    ));
    // The message names the value and the limit.
    let e = s.solve_force(2e-9).unwrap_err().to_string();
    assert!(e.contains("2e-9") && e.contains("8.87"), "{e}");
}

// ---------------------------------------------------------------------------
// Folds in the contact parameter: the branch is followed by arc length in
// (R, p), so where p turns (dp/ds = 0) and f or D keep going, the states
// beyond are on the branch and every solve reaches them.

fn scene(contact: Contact, cell: [f64; 4], dp_ref: f64, options: [f64; 3]) -> ModelScene {
    let [cell_radius, pipette_radius, contact_radius, projection_length] = cell;
    let [area_modulus, adhesion_energy, series_stiffness] = options;
    ModelScene {
        cell: Cell {
            pipette_radius,
            cell_radius,
            contact_radius,
            projection_length,
        },
        contact,
        reference_pressure: dp_ref,
        area_modulus,
        adhesion_energy,
        series_stiffness,
    }
}

/// Found by tests/second_method.rs: a glued push on which psi_c falls, turns
/// at 0.46009 (f = -4.2528e-11 N) and rises again while f keeps falling.
fn folded_push() -> ModelScene {
    scene(
        Contact::Fixed,
        [
            1e-5,
            7.285334110383938e-6,
            4.536747777815393e-6,
            3.4737746994912564e-5,
        ],
        5.0,
        [6.709236427815353e-4, 0.0, 0.0],
    )
}

#[test]
fn a_glued_push_passes_its_fold_in_psi_c_to_the_force_minimum() {
    let s = solver(&folded_push(), 5.0);
    // The end: the pushing force turns (the ODE shooting's figure).
    assert_eq!(s.push_limit_kind(), Some(RouletteLimit::BranchEnd));
    let limit = s.push_limit().unwrap();
    assert!(
        rel(limit.force, -4.98865138e-11) < 1e-7,
        "push limit {:e}",
        limit.force
    );
    let k0 = s.zero_force().stiffness;
    assert!(
        limit.stiffness.abs() < 1e-9 * k0,
        "df/dD {:e}",
        limit.stiffness
    );
    assert!((limit.contact_angle - 0.46387).abs() < 1e-5);
    // A state past the fold (the shooting's numbers).
    let st = s.solve_force(-4.3e-11).expect("past the fold in psi_c");
    assert!(
        (st.contact_angle - 0.4600953).abs() < 1e-6,
        "psi_c {}",
        st.contact_angle
    );
    assert!(
        (st.deflection + 5.9716e-7).abs() < 1e-10,
        "{:e}",
        st.deflection
    );
    // Under deflection and displacement control too.
    for back in [
        s.solve_deflection(st.deflection).unwrap(),
        s.solve_displacement(st.displacement).unwrap(),
    ] {
        assert!(rel(back.force, -4.3e-11) < 1e-9, "{:e}", back.force);
        assert!((back.contact_angle - st.contact_angle).abs() < 1e-9);
    }
    // Along the push f falls monotonically while psi_c falls, turns near
    // 0.46009 and rises: sampled states show the fold.
    let states: Vec<RouletteState> = (1..=60)
        .map(|i| {
            s.solve_force(limit.force * (i as f64 / 60.0) * (1.0 - 1e-6))
                .unwrap()
        })
        .collect();
    let (i_min, psi_min) = states
        .iter()
        .enumerate()
        .map(|(i, q)| (i, q.contact_angle))
        .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    assert!(i_min > 10 && i_min < 59, "fold at sample {i_min}");
    assert!(
        (psi_min - 0.46009).abs() < 2e-5,
        "psi_c at the fold {psi_min}"
    );
    for w in states.windows(2) {
        assert!(w[1].deflection < w[0].deflection);
        assert!(w[1].stiffness > 0.0);
    }
    // Past the fold the contact parameter alone is ambiguous: continuation
    // in psi_c from f = 0 gives the state before the fold.
    let pre = s.at_contact_parameter(st.contact_angle).unwrap();
    assert!(pre.force > -4.2528e-11 && pre.force > st.force);
    // Beyond the force minimum, nothing.
    assert!(matches!(
        s.solve_force(1.001 * limit.force),
        Err(ModelError::BeyondDomain { .. })
    ));
}

#[test]
fn a_free_contact_with_k_a_passes_its_fold_in_rc() {
    // Pushed, Rc grows to 0.3209 Rp and shrinks again before f turns.
    let rp = 1.7533519194652004e-6;
    let free = scene(
        Contact::Free,
        [2.4066870412519737e-6, rp, 0.0, 1.84431108426874e-5],
        18.113308413260057,
        [8.910484072688279e-4, 0.0, 0.0],
    );
    let s = solver(&free, 16.634839765739446);
    assert_eq!(s.push_limit_kind(), Some(RouletteLimit::BranchEnd));
    let limit = s.push_limit().unwrap();
    // The shooting's figure.
    assert!(
        rel(limit.force, -5.242440508765077e-11) < 1e-9,
        "{:e}",
        limit.force
    );
    let rc: Vec<f64> = (1..=40)
        .map(|i| {
            s.solve_force(limit.force * i as f64 / 40.0 * (1.0 - 1e-6))
                .unwrap()
                .contact_radius
        })
        .collect();
    let top = rc.iter().cloned().fold(0.0, f64::max);
    assert!(top > rc[39] * (1.0 + 1e-3) && top < 0.33 * rp, "{rc:?}");
    assert!(limit.contact_radius < top);
}

#[test]
fn a_glued_contact_wider_than_the_pipette_pulls_to_the_neck_at_the_mouth() {
    // Rc > Rp: the pull ends where sin(psi_p) reaches 1 with the pipette at
    // the unduloid's neck; f, D and psi_c all turn there (f_max).
    let wide = scene(Contact::Fixed, [3e-6, 1e-6, 1.5e-6, 4e-6], 245.0, [0.0; 3]);
    let s = solver(&wide, 245.0);
    let (kind, top) = s.pull_limit().unwrap();
    assert_eq!(kind, RouletteLimit::ForceMaximum);
    assert!((top.face_sine - 1.0).abs() < 1e-9);
    // The shooting's figure.
    assert!(
        rel(top.force, 7.696902001292504e-10) < 1e-9,
        "{:e}",
        top.force
    );
    assert!(s.force_maximum().is_some());
    let near = s.solve_force(0.999 * top.force).unwrap();
    assert!(near.contact_angle < top.contact_angle && near.deflection < top.deflection);
    assert!(matches!(
        s.solve_force(1.001 * top.force),
        Err(ModelError::BeyondForceMaximum { .. })
    ));
    assert!(s.solve_deflection(1.01 * top.deflection).is_err());
}

#[test]
fn deflection_control_of_a_push_ends_where_d_turns() {
    // Adhesion and K_A: pushed, D falls to -3.99022 nm at f = -4.80 nN and
    // would rise again while f falls on to its own minimum, -69.0 nN: the
    // push ends where D turns (beyond it, with f still falling, the states
    // are unstable under force control too), for force and deflection
    // control alike.
    let sticky = scene(
        Contact::Free,
        [
            7.893108211106007e-6,
            6.252101652086344e-6,
            0.0,
            8.394742227979514e-5,
        ],
        1652.5409305886612,
        [0.7427106402174343, 3.45590462897449e-4, 0.0],
    );
    let s = solver(&sticky, 1468.9227078665642);
    let limit = s.push_limit().unwrap();
    assert_eq!(s.push_limit_kind(), Some(RouletteLimit::BranchEnd));
    assert!(rel(limit.force, -4.7994497e-9) < 1e-6, "{:e}", limit.force);
    assert!(rel(limit.deflection, -3.990222398e-9) < 1e-8);
    // Force control does not pass the turn of D.
    assert!(s.solve_force(-2e-8).is_err());
    // Deflection control ends at it (the shooting's turn of D: -3.9902224e-9 m).
    let d_min = match s.solve_deflection(-4e-9) {
        Err(ModelError::BeyondDomain { limit, .. }) => limit,
        other => panic!("{other:?}"),
    };
    assert!(rel(d_min, -3.990222398e-9) < 1e-8, "{d_min:e}");
    let before = s.solve_deflection(0.999 * d_min).unwrap();
    assert!(before.force > -4.8e-9 && before.stiffness > 0.0);
}

#[test]
fn a_push_that_lengthens_the_cell_is_inverted_on_the_push_side() {
    // K_A at a pressure far from the reference one: the f = 0 state has a
    // negative stiffness, pushing raises D, and a positive deflection is a
    // push.
    let odd = scene(
        Contact::Fixed,
        [
            1e-5,
            7.97483020570471e-6,
            3.4297484508147383e-6,
            5.433737461365929e-5,
        ],
        5.0,
        [9.84464392586865e-4, 0.0, 0.0],
    );
    let s = solver(&odd, 5.0);
    assert!(s.zero_force().stiffness < 0.0);
    for f in [-2e-11, -1e-10, -1.5e-10] {
        let st = s.solve_force(f).unwrap();
        assert!(st.deflection > 0.0);
        let back = s.solve_deflection(st.deflection).unwrap();
        assert!(rel(back.force, f) < 1e-9, "{f:e}: {:e}", back.force);
        let back = s.solve_displacement(st.displacement).unwrap();
        assert!(rel(back.force, f) < 1e-9, "{f:e}: {:e}", back.force);
    }
}

#[test]
fn the_zero_force_sphere_is_the_root_nearest_r0() {
    // K_A, 0.74 of the reference pressure: the area condition at f = 0 has
    // roots at 0.8915 R0 (reached from R0 by continuation in pressure) and
    // 1.1165 R0 (on the other root's branch); |R - R0| picks the first, as
    // the shooting does.
    let r0 = 3.705986318210274e-6;
    let stretched = scene(
        Contact::Fixed,
        [
            r0,
            2.8456014470522744e-6,
            1.1283526834576841e-6,
            2.8584584073244003e-5,
        ],
        463.12981579729046,
        [0.04694706187912566, 0.0, 0.0],
    );
    let z = solver(&stretched, 342.7461304683765).zero_force();
    assert!(
        rel(z.curvature_radius, 3.30402322657133e-6) < 1e-12,
        "{:e}",
        z.curvature_radius / r0
    );
}

#[test]
fn a_push_may_raise_psi_c() {
    // K_A: the f = 0 state lies just past a fold in psi_c, so pushing this
    // glued contact raises psi_c (from 0.64899 to 0.65588, where the force
    // turns); the side's direction in p comes from the force, not from p.
    let glued = scene(
        Contact::Fixed,
        [
            4.747715831074787e-6,
            3.15126100178547e-6,
            2.7203520720739363e-6,
            3.0292069092983817e-5,
        ],
        806.6629102831098,
        [0.04078497684003944, 0.0, 0.0],
    );
    let s = solver(&glued, 858.8433126800525);
    let z = s.zero_force();
    assert_eq!(s.push_limit_kind(), Some(RouletteLimit::BranchEnd));
    let limit = s.push_limit().unwrap();
    // The shooting's figure.
    assert!(
        rel(limit.force, -1.5378093858048247e-10) < 1e-8,
        "{:e}",
        limit.force
    );
    assert!(limit.contact_angle > z.contact_angle);
    let half = s.solve_force(0.5 * limit.force).unwrap();
    assert!(half.contact_angle > z.contact_angle && half.deflection < 0.0);
    assert!(
        (half.deflection + 4.2137589243e-8).abs() < 1e-16,
        "{:e}",
        half.deflection
    );
    // A pull lowers it.
    assert!(s.solve_force(1e-11).unwrap().contact_angle < z.contact_angle);
}

#[test]
fn two_zero_force_spheres_close_together_are_told_apart() {
    // Adhesion and K_A at 1.56 times the reference pressure: roots of the
    // f = 0 area condition at 0.91388 R0 and 0.91888 R0 (near a fold in
    // pressure), no sign change between samples a coarse scan takes; the
    // nearer to R0 is the state (the shooting's).
    let sticky = scene(
        Contact::Free,
        [
            5.067495016681853e-6,
            3.8101069639559035e-6,
            0.0,
            3.659871787220278e-5,
        ],
        1334.7749783229349,
        [0.8934626377571738, 4.135509027715089e-6, 0.0],
    );
    let s = solver(&sticky, 2086.154646847295);
    let z = s.zero_force();
    assert!(
        rel(z.curvature_radius, 4.656411528793838e-6) < 1e-12,
        "{:e}",
        z.curvature_radius
    );
    // Its stiffness, exact against a secant.
    let h = 1e-13;
    let k =
        2.0 * h / (s.solve_force(h).unwrap().deflection - s.solve_force(-h).unwrap().deflection);
    assert!(rel(z.stiffness, k) < 1e-6, "{:e} vs {k:e}", z.stiffness);
}
