use bfp_force::model::*;
use bfp_force::model::shooting::*;
use bfp_force::model::dopri5::Tolerance;
use bfp_force::scene::Params;
fn main() {
    let p = Params::default();
    let s = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).unwrap();
    let lim = s.force_limit().unwrap().state.clone();
    let a = 3e-6;
    let cell = p.cell();
    let prob = ShapeProblem { pipette_radius: 1.25/3.0, area: cell.area()/(a*a), volume: cell.volume()/a.powi(3), contact: ContactLaw::Fixed{contact_radius:0.25}, area_law: AreaLaw::Constant };
    let mut sol = lim.solution.clone();
    let mut psi = sol.shot.x[2];
    println!("end {:?}", s.pull_end());
    for _ in 0..60 {
        psi += 0.03;
        let guess = sol.shot.x;
        match prob.solve(Target::ContactParameter(psi), guess, Tolerance::default(), Some(&sol)) {
            Ok(n) => { sol = n; let sh = &sol.shot; println!("psi={:.3} R={:.4} L={:.4} D={:.5} f={:.5e} k={:.4e} lp={:.4}", psi, sh.x[0], sh.x[1], sh.extension, sh.force, sol.stiffness, sh.projection_length); }
            Err(e) => { println!("psi={psi} fail {e:?}"); break; }
        }
    }
}
