use bfp_force::model::*;
use bfp_force::scene::Params;
fn main() {
    let p = Params::default();
    let t = std::time::Instant::now();
    let s = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).unwrap();
    println!("new {:?}", t.elapsed());
    let z = s.zero_force();
    println!("zero: iters={} evals={} mesh={}", z.solution.iterations, z.solution.evaluations, z.solution.mesh.len());
    for d in [1e-8, 1e-7, 4e-7, 8e-7] {
        let t = std::time::Instant::now();
        let st = s.solve_displacement(d, None).unwrap();
        println!("d={d:e} f={:e} k={:e} psi={} {:?} it={} ev={} mesh={}", st.force, st.stiffness, st.contact_angle, t.elapsed(), st.solution.iterations, st.solution.evaluations, st.solution.mesh.len());
    }
    let t = std::time::Instant::now();
    let l = s.force_limit().unwrap();
    println!("fmax={:e} dD={:e} psi={} end={:?} {:?}", l.state.force, l.state.deflection, l.state.contact_angle, s.pull_end(), t.elapsed());
}
