//! Every case without a solution (issue 2, item 7) gives an error, not a
//! number: the right `ModelError` / `ParamError` variant, with a message that
//! names the quantity and the limit it broke. Also the tiers' `Estimate` for
//! unusable or out-of-domain inputs, and `Params::set` refusing bad values.

use bfp_force::model::{Cell, Contact, ModelError, ModelScene, SolveOptions, Solver};
use bfp_force::scene::{ParamError, ParamValue, Params, Tier};
use bfp_force::tiers::{Estimator, Status};

/// The paper's example cell, written out here rather than taken from
/// `Params::default()` so the test pins the geometry it reasons about.
fn example() -> Params {
    Params {
        contact: Contact::Fixed,
        pipette_radius: 1.25e-6,
        cell_radius: 3.0e-6,
        contact_radius: 0.75e-6,
        projection_length: 4.0e-6,
        reference_pressure: 245.16625,
        pressure: 245.16625,
        ..Params::default()
    }
}

fn free() -> Params {
    Params {
        contact: Contact::Free,
        contact_radius: 0.0,
        ..example()
    }
}

fn adhesive() -> Params {
    Params {
        adhesion_energy: 2e-6,
        ..free()
    }
}

/// A result, short: a `State` carries its whole solution mesh in `{:?}`.
fn brief(r: &Result<bfp_force::model::State, ModelError>) -> String {
    match r {
        Ok(s) => format!(
            "Ok(f = {:e} N, dD = {:e} m, psi_c = {}, Rc = {:e}, Lp = {:e}, k = {:e}, past f_max = {})",
            s.force, s.deflection, s.contact_angle, s.contact_radius, s.projection_length, s.stiffness, s.past_force_maximum
        ),
        Err(e) => format!("Err({e:?})"),
    }
}

fn solver(p: &Params) -> Solver {
    Solver::new(&p.model_scene(), p.pressure, SolveOptions::default())
        .expect("a valid scene solves at f = 0")
}

fn scene_with(cell: Cell, contact: Contact, adhesion: f64) -> ModelScene {
    ModelScene {
        cell,
        contact,
        reference_pressure: 245.16625,
        area_modulus: 0.0,
        adhesion_energy: adhesion,
        series_stiffness: 0.0,
    }
}

fn example_cell() -> Cell {
    Cell {
        pipette_radius: 1.25e-6,
        cell_radius: 3.0e-6,
        contact_radius: 0.75e-6,
        projection_length: 4.0e-6,
    }
}

/// `Solver::new` on a scene that bypasses `Params::validate` must refuse it
/// with `InvalidInput` for `quantity`, and the message must name it and the
/// quantity it is compared with (`mentions`).
fn assert_invalid_model(scene: ModelScene, pressure: f64, quantity: &str, mentions: &[&str]) {
    match Solver::new(&scene, pressure, SolveOptions::default()) {
        Err(ModelError::InvalidInput {
            quantity: q, limit, ..
        }) => {
            assert_eq!(q, quantity, "wrong quantity named (limit: {limit})");
            let e = Solver::new(&scene, pressure, SolveOptions::default()).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.contains(quantity),
                "message {msg:?} does not name {quantity}"
            );
            for m in mentions {
                assert!(msg.contains(m), "message {msg:?} does not mention {m:?}");
            }
        }
        Err(other) => panic!("expected InvalidInput({quantity}), got {other:?}"),
        Ok(s) => panic!(
            "expected InvalidInput({quantity}), got a solver with f = 0 state {:?}",
            s.zero_force().force
        ),
    }
}

/// The same scene through the params layer: `validate` refuses it as
/// `ParamError::Invalid` naming `name`.
fn assert_invalid_params(p: &Params, name: &str, mentions: &[&str]) {
    match p.validate() {
        Err(ParamError::Invalid {
            name: n, reason, ..
        }) => {
            assert_eq!(n, name, "wrong parameter named ({reason})");
            assert!(!reason.is_empty());
            let msg = p.validate().unwrap_err().to_string();
            assert!(msg.contains(name), "{msg:?} does not name {name}");
            for m in mentions {
                assert!(msg.contains(m), "message {msg:?} does not mention {m:?}");
            }
        }
        other => panic!("expected ParamError::Invalid({name}), got {other:?}"),
    }
}

// ---------------------------------------------------------------- geometry

#[test]
fn pipette_radius_not_below_cell_radius() {
    for rp in [3.0e-6, 3.5e-6] {
        let cell = Cell {
            pipette_radius: rp,
            ..example_cell()
        };
        assert_invalid_model(
            scene_with(cell, Contact::Fixed, 0.0),
            245.0,
            "pipette_radius",
            &["cell_radius"],
        );
        assert_invalid_params(
            &Params {
                pipette_radius: rp,
                ..example()
            },
            "pipette_radius",
            &["cell_radius"],
        );
    }
}

#[test]
fn contact_radius_not_below_cell_radius() {
    for rc in [3.0e-6, 4.0e-6] {
        let cell = Cell {
            contact_radius: rc,
            ..example_cell()
        };
        for contact in [Contact::Fixed, Contact::Free] {
            assert_invalid_model(
                scene_with(cell, contact, 0.0),
                245.0,
                "contact_radius",
                &["cell_radius"],
            );
            assert_invalid_params(
                &Params {
                    contact_radius: rc,
                    contact,
                    ..example()
                },
                "contact_radius",
                &["cell_radius"],
            );
        }
    }
}

/// Sets one length of a cell.
type SetLength = fn(&mut Cell, f64);

#[test]
fn negative_lengths() {
    let cases: [(&str, SetLength); 4] = [
        ("pipette_radius", |c, x| c.pipette_radius = x),
        ("cell_radius", |c, x| c.cell_radius = x),
        ("contact_radius", |c, x| c.contact_radius = x),
        ("projection_length", |c, x| c.projection_length = x),
    ];
    for (name, set) in cases {
        for x in [-1e-6, f64::NAN, f64::NEG_INFINITY] {
            let mut cell = example_cell();
            set(&mut cell, x);
            let scene = scene_with(cell, Contact::Fixed, 0.0);
            match Solver::new(&scene, 245.0, SolveOptions::default()) {
                Err(ModelError::InvalidInput { quantity, .. }) => {
                    assert_eq!(quantity, name, "{name} = {x}");
                }
                other => panic!(
                    "{name} = {x}: expected InvalidInput, got {:?}",
                    other.map(|s| s.zero_force().force)
                ),
            }
            let mut p = example();
            match name {
                "pipette_radius" => p.pipette_radius = x,
                "cell_radius" => p.cell_radius = x,
                "contact_radius" => p.contact_radius = x,
                _ => p.projection_length = x,
            }
            assert_invalid_params(&p, name, &[]);
        }
    }
}

#[test]
fn projection_shorter_than_pipette_radius() {
    let cell = Cell {
        projection_length: 1.0e-6,
        ..example_cell()
    };
    assert_invalid_model(
        scene_with(cell, Contact::Fixed, 0.0),
        245.0,
        "projection_length",
        &["pipette_radius"],
    );
    assert_invalid_params(
        &Params {
            projection_length: 1.0e-6,
            ..example()
        },
        "projection_length",
        &["pipette_radius"],
    );
}

#[test]
fn fixed_contact_needs_a_contact_radius() {
    let cell = Cell {
        contact_radius: 0.0,
        ..example_cell()
    };
    assert_invalid_model(
        scene_with(cell, Contact::Fixed, 0.0),
        245.0,
        "contact_radius",
        &["fixed"],
    );
    assert_invalid_params(
        &Params {
            contact_radius: 0.0,
            ..example()
        },
        "contact_radius",
        &["fixed"],
    );
    // A free contact may be measured as a point.
    assert!(Solver::new(
        &scene_with(cell, Contact::Free, 0.0),
        245.0,
        SolveOptions::default()
    )
    .is_ok());
}

#[test]
fn adhesion_needs_free_contact() {
    assert_invalid_model(
        scene_with(example_cell(), Contact::Fixed, 1e-6),
        245.0,
        "adhesion_energy",
        &["free"],
    );
    assert_invalid_params(
        &Params {
            adhesion_energy: 1e-6,
            ..example()
        },
        "adhesion_energy",
        &["free"],
    );
}

#[test]
fn adhesion_beyond_young_dupre() {
    // Young-Dupre (Eq. 18) needs gamma <= 2 sigma; sigma0 from Eq. 12 at f = 0.
    let (r0, rp, dp) = (3.0e-6, 1.25e-6, 245.16625);
    let sigma0 = 0.5 * dp * r0 * rp / (r0 - rp);
    let scene = scene_with(
        Cell {
            contact_radius: 0.0,
            ..example_cell()
        },
        Contact::Free,
        2.5 * sigma0,
    );
    match Solver::new(&scene, dp, SolveOptions::default()) {
        Err(
            e @ ModelError::InvalidInput {
                quantity: "adhesion_energy",
                ..
            },
        ) => {
            assert!(e.to_string().contains("sigma"), "{e}");
        }
        other => panic!(
            "expected InvalidInput(adhesion_energy), got {:?}",
            other.map(|s| s.zero_force().force)
        ),
    }
}

// ---------------------------------------------------------------- pressure

#[test]
fn pressure_must_be_finite_and_positive() {
    for dp in [
        0.0,
        -1.0,
        -245.0,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ] {
        assert_invalid_model(
            scene_with(example_cell(), Contact::Fixed, 0.0),
            dp,
            "pressure",
            &[],
        );
        assert_invalid_params(
            &Params {
                pressure: dp,
                ..example()
            },
            "pressure",
            &[],
        );
    }
    // K_A needs a reference pressure to fix A_ref.
    let mut scene = scene_with(example_cell(), Contact::Fixed, 0.0);
    scene.area_modulus = 0.5;
    scene.reference_pressure = f64::NAN;
    assert_invalid_model(scene, 245.0, "reference_pressure", &[]);
}

// ---------------------------------------------------------------- forces and deflections

#[test]
fn force_beyond_force_maximum() {
    let s = solver(&example());
    let fmax = s
        .force_limit()
        .expect("a fixed contact has a force maximum")
        .state
        .force;
    assert!(fmax > 0.0 && fmax.is_finite());
    // Just below is a solution, with a positive deflection.
    let below = s.solve_force(0.999 * fmax).expect("below f_max");
    assert!(below.deflection > 0.0 && !below.past_force_maximum);
    for f in [1.001 * fmax, 2.0 * fmax, 1e-6] {
        match s.solve_force(f) {
            Err(e @ ModelError::BeyondForceMaximum { .. }) => {
                let ModelError::BeyondForceMaximum {
                    force,
                    force_maximum,
                } = e
                else {
                    unreachable!()
                };
                assert_eq!(force, f);
                assert_eq!(force_maximum, fmax);
                let msg = e.to_string();
                assert!(
                    msg.contains("f_max") && msg.contains(&format!("{fmax:e}")),
                    "{msg}"
                );
            }
            other => panic!(
                "f = {f:e}: expected BeyondForceMaximum, got {}",
                brief(&other)
            ),
        }
    }
    // And the maximum is one: nowhere along the pulling branch is f larger.
    let end = s.pull_end().expect("pull end");
    let mut near = None;
    for i in 1..=40 {
        let d = end * 0.999 * i as f64 / 40.0;
        let st = s
            .solve_displacement(d, near.as_ref())
            .expect("inside the branch");
        assert!(
            st.force <= fmax * (1.0 + 1e-9),
            "f({d:e}) = {:e} > f_max {fmax:e}",
            st.force
        );
        near = Some(st);
    }
}

#[test]
fn force_beyond_unbinding() {
    let s = solver(&adhesive());
    let limit = s.force_limit().expect("adhesion has an unbinding bound");
    let fstar = limit.state.force;
    assert!(fstar > 0.0 && fstar.is_finite());
    assert!(s.solve_force(0.99 * fstar).is_ok());
    for f in [1.001 * fstar, 10.0 * fstar] {
        match s.solve_force(f) {
            Err(e @ ModelError::BeyondUnbinding { .. }) => {
                let msg = e.to_string();
                assert!(
                    msg.contains("f*") && msg.contains(&format!("{fstar:e}")),
                    "{msg}"
                );
            }
            other => panic!("f = {f:e}: expected BeyondUnbinding, got {}", brief(&other)),
        }
    }
    // Just past the deflection of f*: the contact would have to shrink below R_c*.
    let d_star = limit.state.deflection;
    match s.solve_displacement(1.01 * d_star, None) {
        Err(ModelError::BeyondUnbinding { .. }) | Err(ModelError::BeyondDomain { .. }) => {}
        other => panic!(
            "deflection 1.01 dD*: expected BeyondUnbinding, got {}",
            brief(&other)
        ),
    }
}

#[test]
fn deflection_far_beyond_unbinding() {
    let s = solver(&adhesive());
    let d_star = s.force_limit().expect("f*").state.deflection;
    for m in [1.1, 2.0, 5.0] {
        match s.solve_displacement(m * d_star, None) {
            Err(ModelError::BeyondUnbinding { .. }) | Err(ModelError::BeyondDomain { .. }) => {}
            other => panic!(
                "deflection {m} dD*: expected BeyondUnbinding/BeyondDomain, got {}",
                brief(&other)
            ),
        }
    }
}

#[test]
fn free_contact_cannot_pull() {
    for p in [
        free(),
        Params {
            contact_radius: 0.75e-6,
            ..free()
        },
    ] {
        let s = solver(&p);
        assert!(
            s.force_limit().is_none(),
            "no pulling bound without adhesion"
        );
        for f in [1e-15, 1e-12, 1e-9] {
            match s.solve_force(f) {
                Err(
                    e @ ModelError::FreeContactCannotPull {
                        quantity: "force", ..
                    },
                ) => {
                    assert!(e.to_string().contains("force"), "{e}");
                }
                other => panic!(
                    "f = {f:e}: expected FreeContactCannotPull, got {}",
                    brief(&other)
                ),
            }
        }
        for d in [1e-12, 1e-8] {
            for r in [s.solve_displacement(d, None), s.solve_deflection(d, None)] {
                match r {
                    Err(
                        e @ ModelError::FreeContactCannotPull {
                            quantity: "deflection",
                            ..
                        },
                    ) => {
                        assert!(e.to_string().contains("deflection"), "{e}");
                    }
                    other => panic!(
                        "dD = {d:e}: expected FreeContactCannotPull, got {}",
                        brief(&other)
                    ),
                }
            }
        }
        // Pushing is fine.
        assert!(s.solve_force(-1e-11).is_ok());
    }
}

/// sin(psi_p) by Eq. 11 at the pipette, from a state's force, tension and
/// curvature radius alone: Rp/R + c/Rp with c = f / (2 pi sigma). The
/// solver finds the face limit from the integrated meridian angle instead,
/// so the two meet only if the meridian is right.
fn face_sine(st: &bfp_force::model::State, rp: f64) -> f64 {
    let c = st.force / (2.0 * std::f64::consts::PI * st.tension);
    rp / st.curvature_radius + c / rp
}

fn assert_push_limit(p: &Params) {
    let s = solver(p);
    let rp = p.pipette_radius;
    let limit = s.push_limit().expect("free contact has a push limit");
    assert_eq!(limit.kind, bfp_force::model::LimitKind::PushLimit);
    assert!(
        face_sine(&limit.state, rp).abs() <= 1e-7,
        "the push limit is the pipette face, sin(psi_p) = 0: {:e}",
        face_sine(&limit.state, rp)
    );
    if p.adhesion_energy == 0.0 {
        // psi_c = 0: the face is reached exactly where Rc = Rp.
        assert!(
            (limit.state.contact_radius - rp).abs() <= 1e-6 * rp,
            "the push limit is where Rc = Rp: {:e}",
            limit.state.contact_radius
        );
    }
    let (fl, dl) = (limit.state.force, limit.state.displacement);
    assert!(fl < 0.0 && dl < 0.0);
    let inside = s.solve_force(0.99 * fl).expect("inside the push range");
    assert!(face_sine(&inside, rp) > 0.0);
    for f in [1.01 * fl, 10.0 * fl] {
        match s.solve_force(f) {
            Err(
                e @ ModelError::PushLimit {
                    quantity: "force", ..
                },
            ) => {
                let ModelError::PushLimit {
                    limit,
                    pipette_radius,
                    ..
                } = e
                else {
                    unreachable!()
                };
                assert_eq!(limit, fl);
                assert_eq!(pipette_radius, rp);
                let msg = e.to_string();
                assert!(
                    msg.contains("Rp") && msg.contains(&format!("{fl:e}")),
                    "{msg}"
                );
            }
            other => panic!("f = {f:e}: expected PushLimit, got {}", brief(&other)),
        }
    }
    for d in [1.01 * dl, 3.0 * dl] {
        match s.solve_displacement(d, None) {
            // Far out the projection may run out first: also an error naming its limit.
            Err(
                e @ (ModelError::PushLimit {
                    quantity: "deflection",
                    ..
                }
                | ModelError::ProjectionExhausted {
                    quantity: "deflection",
                    ..
                }),
            ) => {
                assert!(
                    e.to_string().contains("deflection") && e.to_string().contains("Rp"),
                    "{e}"
                );
            }
            other => panic!("dD = {d:e}: expected PushLimit, got {}", brief(&other)),
        }
    }
}

#[test]
fn free_contact_reaches_pipette_radius() {
    assert_push_limit(&free());
}

#[test]
fn adhesive_contact_reaches_pipette_radius() {
    assert_push_limit(&adhesive());
}

/// The example cell on a flat rod (glued, f < 0): the membrane reaches the
/// pipette face (sin psi_p = 0) at psi_c near -29 deg, long before the rod
/// would wrap (psi_c = -90 deg).
#[test]
fn glued_push_stops_at_the_pipette_face() {
    let p = example();
    let s = solver(&p);
    let limit = s.push_limit().expect("a flat rod has a push limit");
    assert_eq!(limit.kind, bfp_force::model::LimitKind::PushLimit);
    assert!(
        face_sine(&limit.state, p.pipette_radius).abs() < 1e-7,
        "sin(psi_p) = {:e} at the limit",
        face_sine(&limit.state, p.pipette_radius)
    );
    assert!(
        limit.state.contact_angle > -std::f64::consts::FRAC_PI_2,
        "the face comes before the rod wraps: psi_c = {}",
        limit.state.contact_angle
    );
    let (fl, dl) = (limit.state.force, limit.state.displacement);
    assert!(fl < 0.0 && dl < 0.0);
    let inside = s.solve_force(0.99 * fl).expect("inside");
    assert!(face_sine(&inside, p.pipette_radius) > 0.0);
    assert!(s.solve_displacement(0.99 * dl, None).is_ok());
    // The force the issue found accepted past the face (-1.2 nN).
    for f in [1.01 * fl, -1.2e-9, 5.0 * fl] {
        match s.solve_force(f) {
            Err(
                e @ ModelError::PushLimit {
                    quantity: "force", ..
                },
            ) => assert!(e.to_string().contains(&format!("{fl:e}")), "{e}"),
            other => panic!("f = {f:e}: expected PushLimit, got {}", brief(&other)),
        }
    }
    for d in [1.01 * dl, 2.0 * dl] {
        match s.solve_displacement(d, None) {
            Err(
                e @ (ModelError::PushLimit {
                    quantity: "deflection",
                    ..
                }
                | ModelError::BeyondDomain {
                    quantity: "deflection",
                    ..
                }),
            ) => assert!(e.to_string().contains("deflection"), "{e}"),
            other => panic!("dD = {d:e}: expected PushLimit, got {}", brief(&other)),
        }
    }
}

/// A thin rod (Rc 0.3 um on the example cell) wraps before the face: by
/// Eq. 11 at psi_c = -90 deg, sin(psi_p) = ((Rp^2 - Rc^2)/R - Rc)/Rp > 0.
#[test]
fn indentation_past_rod_limit() {
    let p = Params {
        contact_radius: 0.3e-6,
        ..example()
    };
    let s = solver(&p);
    let limit = s.push_limit().expect("a flat rod has an indentation limit");
    // c = Rc (sin psi_c - Rc/R) is stationary at psi_c = -90 deg: the force
    // has its minimum a hair before the wrap, and the push ends there.
    assert!(
        matches!(
            limit.kind,
            bfp_force::model::LimitKind::IndentationLimit | bfp_force::model::LimitKind::BranchEnd
        ),
        "{:?}",
        limit.kind
    );
    assert!(
        (limit.state.contact_angle + std::f64::consts::FRAC_PI_2).abs() < 3e-3,
        "the rod limit is psi_c = -90 deg, got {}",
        limit.state.contact_angle
    );
    assert!(face_sine(&limit.state, p.pipette_radius) > 0.0);
    let (fl, dl) = (limit.state.force, limit.state.displacement);
    assert!(fl < 0.0 && dl < 0.0);
    assert!(s.solve_force(0.99 * fl).is_ok());
    assert!(s.solve_displacement(0.99 * dl, None).is_ok());
    for f in [1.01 * fl, 5.0 * fl] {
        match s.solve_force(f) {
            Err(
                e @ (ModelError::IndentationLimit {
                    quantity: "force", ..
                }
                | ModelError::BeyondDomain {
                    quantity: "force", ..
                }),
            ) => {
                assert!(e.to_string().contains(&format!("{fl:e}")), "{e}");
            }
            other => panic!(
                "f = {f:e}: expected IndentationLimit, got {}",
                brief(&other)
            ),
        }
    }
    for d in [1.01 * dl, 2.0 * dl] {
        match s.solve_displacement(d, None) {
            Err(
                e @ (ModelError::IndentationLimit {
                    quantity: "deflection",
                    ..
                }
                | ModelError::BeyondDomain {
                    quantity: "deflection",
                    ..
                }),
            ) => {
                assert!(e.to_string().contains("deflection"), "{e}");
            }
            other => panic!(
                "dD = {d:e}: expected IndentationLimit, got {}",
                brief(&other)
            ),
        }
    }
}

#[test]
fn deflection_beyond_largest_with_a_solution() {
    let s = solver(&example());
    let end = s.pull_end().expect("a fixed pull ends somewhere");
    let fold = s.force_limit().expect("f_max").state.deflection;
    assert!(end > fold, "the branch continues past the fold");
    // Just short of the end, on the branch through the fold (warm-started
    // from the fold: a cold solve there can land elsewhere, see
    // tests/extremes.rs `cold_deflection_solve_stays_on_the_branch`).
    let at_fold = s.force_limit().expect("f_max").state.clone();
    let past = s
        .solve_displacement(0.99 * end, Some(&at_fold))
        .expect("just short of the end");
    assert!(
        past.past_force_maximum && past.force > 0.0 && past.stiffness < 0.0,
        "{}",
        brief(&Ok(past.clone()))
    );
    assert_beyond_domain(&s, &[1.01 * end, 2.0 * end]);
}

fn assert_beyond_domain(s: &Solver, deflections: &[f64]) {
    let end = s.pull_end().expect("pull end");
    for &d in deflections {
        match s.solve_displacement(d, None) {
            Err(
                e @ ModelError::BeyondDomain {
                    quantity: "deflection",
                    ..
                },
            ) => {
                let ModelError::BeyondDomain { limit, .. } = e else {
                    unreachable!()
                };
                assert_eq!(limit, end);
                assert!(e.to_string().contains(&format!("{end:e}")), "{e}");
            }
            other => panic!(
                "dD = {d:e} (end {end:e}): expected BeyondDomain, got {}",
                brief(&other)
            ),
        }
    }
}

#[test]
fn deflection_far_beyond_largest_with_a_solution() {
    let s = solver(&example());
    assert_beyond_domain(&s, &[5e-6, 1e-5, 1e-4]);
}

/// A short projection (Lp0 = 1.5 Rp, Rp = 0.1 R0): it runs out long before
/// the fold or the rod's indentation limit.
fn short_projection() -> Params {
    Params {
        cell_radius: 1e-5,
        pipette_radius: 1e-6,
        contact_radius: 2e-6,
        projection_length: 1.5e-6,
        pressure: 1.0,
        reference_pressure: 1.0,
        ..example()
    }
}

#[test]
fn projection_running_out() {
    // Pulling on, the cell would leave the pipette.
    let p = short_projection();
    let s = solver(&p);
    let mut refused = 0;
    for f in [2e-12, 5e-12, 1e-11] {
        match s.solve_force(f) {
            Ok(st) => assert!(
                st.projection_length >= p.pipette_radius,
                "f = {f:e}: {}",
                brief(&Ok(st.clone()))
            ),
            Err(
                e @ (ModelError::ProjectionExhausted { .. }
                | ModelError::BeyondForceMaximum { .. }
                | ModelError::IndentationLimit { .. }),
            ) => {
                refused += 1;
                let msg = e.to_string();
                assert!(
                    msg.contains("Rp") || msg.contains("f_max") || msg.contains("indentation"),
                    "{msg}"
                );
            }
            other => panic!("f = {f:e}: {}", brief(&other)),
        }
    }
    assert!(
        refused > 0,
        "some of these forces need more membrane than the projection holds"
    );
    match s.solve_displacement(5e-6, None) {
        Err(
            e @ (ModelError::ProjectionExhausted {
                quantity: "deflection",
                ..
            }
            | ModelError::BeyondDomain { .. }),
        ) => {
            assert!(e.to_string().contains("deflection"), "{e}");
        }
        other => panic!(
            "dD = 5 um: expected the projection to run out, got {}",
            brief(&other)
        ),
    }
}

#[test]
fn rod_push_until_the_projection_runs_out() {
    let p = short_projection();
    let s = solver(&p);
    for f in [-3e-12, -1e-11] {
        match s.solve_force(f) {
            Ok(st) => assert!(
                st.projection_length >= p.pipette_radius,
                "f = {f:e}: {}",
                brief(&Ok(st.clone()))
            ),
            // With Rc > Rp the face comes at a tiny push (c = -Rp^2/R,
            // -0.35 pN here), before the projection or the rod.
            Err(
                e @ (ModelError::ProjectionExhausted { .. }
                | ModelError::IndentationLimit { .. }
                | ModelError::PushLimit { .. }),
            ) => {
                assert!(e.to_string().contains(&format!("{f:e}")), "{e}");
            }
            other => panic!("f = {f:e}: {}", brief(&other)),
        }
    }
}

#[test]
fn non_finite_targets() {
    let s = solver(&example());
    for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(matches!(
            s.solve_force(x),
            Err(ModelError::InvalidInput {
                quantity: "force",
                ..
            })
        ));
        assert!(matches!(
            s.solve_displacement(x, None),
            Err(ModelError::InvalidInput {
                quantity: "deflection",
                ..
            })
        ));
        assert!(matches!(
            s.solve_deflection(x, None),
            Err(ModelError::InvalidInput {
                quantity: "deflection",
                ..
            })
        ));
    }
}

// ---------------------------------------------------------------- tiers

const TIERS: [Tier; 4] = [Tier::Linear, Tier::Table, Tier::Exact, Tier::Auto];

fn assert_invalid_estimate(e: &bfp_force::tiers::Estimate, status: Status, what: &str) {
    assert!(!e.valid, "{what}: marked valid: {e:?}");
    assert_eq!(e.status, status, "{what}: {e:?}");
    assert!(
        e.force.is_nan(),
        "{what}: a force in an invalid estimate: {e:?}"
    );
    assert!(!e.message.is_empty(), "{what}: no reason given");
}

#[test]
fn estimate_of_non_finite_displacement() {
    let mut est = Estimator::new(&example()).expect("estimator");
    for tier in TIERS {
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let e = est.estimate_with(x, tier);
            assert_invalid_estimate(&e, Status::BadInput, &format!("{tier} at {x}"));
        }
    }
    // The configured tier, through `estimate`.
    let e = est.estimate(f64::NAN);
    assert_invalid_estimate(&e, Status::BadInput, "estimate(NaN)");
    // A valid sample afterwards is unaffected.
    let ok = est.estimate(1e-8);
    assert!(ok.valid && ok.force > 0.0 && ok.force.is_finite());
}

fn beyond_domain(p: &Params) -> Vec<f64> {
    let s = solver(p);
    let mut out = Vec::new();
    if let Some(end) = s.pull_end() {
        out.push(1.05 * end);
    }
    if let Some(limit) = s.push_limit() {
        out.push(1.05 * limit.state.displacement);
    }
    if p.contact == Contact::Free && p.adhesion_energy == 0.0 {
        out.push(1e-8);
    }
    out
}

fn assert_no_solution_beyond_domain(scenes: &[Params], tiers: &[Tier]) {
    for p in scenes {
        let xs = beyond_domain(p);
        assert!(!xs.is_empty());
        for &tier in tiers {
            let mut est = Estimator::new(&Params { tier, ..p.clone() }).expect("estimator");
            for &x in &xs {
                let e = est.estimate(x);
                assert_invalid_estimate(
                    &e,
                    Status::NoSolution,
                    &format!("{:?} contact, {tier} tier at {x:e}", p.contact),
                );
            }
        }
    }
}

#[test]
fn estimate_beyond_domain() {
    assert_no_solution_beyond_domain(&[example(), free(), adhesive()], &TIERS);
}

// ---------------------------------------------------------------- Params::set

#[test]
fn params_set_refuses_bad_values() {
    let bad: Vec<(&str, ParamValue)> = vec![
        ("pressure", ParamValue::Double(f64::NAN)),
        ("pressure", ParamValue::Double(0.0)),
        ("pressure", ParamValue::Double(-1.0)),
        ("pressure", ParamValue::Double(f64::INFINITY)),
        ("pipette_radius", ParamValue::Double(3.0e-6)),
        ("pipette_radius", ParamValue::Double(-1e-6)),
        ("cell_radius", ParamValue::Double(1.0e-6)),
        ("contact_radius", ParamValue::Double(0.0)),
        ("contact_radius", ParamValue::Double(3.0e-6)),
        ("projection_length", ParamValue::Double(1.0e-6)),
        ("area_modulus", ParamValue::Double(-0.1)),
        ("adhesion_energy", ParamValue::Double(1e-6)),
        ("series_stiffness", ParamValue::Double(-1.0)),
        ("error_budget", ParamValue::Double(0.0)),
        ("piezo_sign", ParamValue::Double(0.5)),
        ("contact", ParamValue::String("glued".into())),
        ("tier", ParamValue::String("fast".into())),
        ("input_qos", ParamValue::String("best_effort".into())),
        ("pressure", ParamValue::String("high".into())),
        ("contact", ParamValue::Double(1.0)),
    ];
    for (name, value) in bad {
        let mut p = example();
        let before = p.clone();
        match p.set(name, value.clone()) {
            Err(ParamError::Invalid {
                name: n, reason, ..
            }) => {
                assert!(!reason.is_empty(), "{name} = {value}: no reason");
                // The parameter named is the one set, or the one it conflicts with.
                assert!(PARAMS_NAMES.contains(&n.as_str()), "{n}");
                let msg = p.set(name, value.clone()).unwrap_err().to_string();
                assert!(msg.contains(&n), "{msg}");
            }
            other => panic!("{name} = {value}: expected Invalid, got {other:?}"),
        }
        assert_eq!(
            p, before,
            "{name} = {value}: refused but changed the params"
        );
    }
    // An unknown name.
    let mut p = example();
    assert_eq!(
        p.set("cell_radiuss", ParamValue::Double(1.0)),
        Err(ParamError::Unknown("cell_radiuss".into()))
    );
    assert_eq!(p, example());
    // A good value is taken, and validation sees the whole set: making the
    // contact free first lets Rc = 0 and adhesion through.
    p.set("pressure", ParamValue::Double(490.0))
        .expect("a good pressure");
    assert_eq!(p.pressure, 490.0);
    p.set("contact", ParamValue::String("free".into())).unwrap();
    p.set("contact_radius", ParamValue::Double(0.0)).unwrap();
    p.set("adhesion_energy", ParamValue::Double(1e-6)).unwrap();
    assert_eq!(
        (p.contact, p.contact_radius, p.adhesion_energy),
        (Contact::Free, 0.0, 1e-6)
    );
    // Going back to fixed now conflicts with both; refused, nothing changes.
    let before = p.clone();
    assert!(p
        .set("contact", ParamValue::String("fixed".into()))
        .is_err());
    assert_eq!(p, before);
}

const PARAMS_NAMES: [&str; 19] = [
    "contact",
    "pipette_radius",
    "cell_radius",
    "contact_radius",
    "projection_length",
    "reference_pressure",
    "pressure",
    "area_modulus",
    "adhesion_energy",
    "series_stiffness",
    "tier",
    "error_budget",
    "piezo_joint",
    "piezo_zero",
    "piezo_sign",
    "pressure_offset",
    "pressure_tolerance",
    "input_qos",
    "record",
];
