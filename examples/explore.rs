use bfp_force::model::*;
use bfp_force::scene::Params;
fn main() {
    let p = Params::default();
    let s = Solver::new(&p.model_scene(), p.pressure, SolveOptions::default()).unwrap();
    let t = std::time::Instant::now();
    let l = s.force_limit().unwrap();
    println!("limits {:?} fmax={:e}", t.elapsed(), l.state.force);
    let mut prev = s.solve_displacement(1e-7, None).unwrap();
    let n = 2000;
    let t = std::time::Instant::now();
    let mut it = 0; let mut ev = 0;
    for i in 0..n {
        let d = 1e-7 + (i as f64) * 1e-9;
        let st = s.solve_displacement(d, Some(&prev)).unwrap();
        it += st.solution.iterations; ev += st.solution.evaluations;
        prev = st;
    }
    println!("warm 1nm steps: {:?}/solve, it {} ev {}", t.elapsed() / n, it as f64 / n as f64, ev as f64 / n as f64);
    let t = std::time::Instant::now();
    for i in 0..200 {
        let d = 1e-7 + (i as f64) * 1e-9;
        let _ = s.solve_displacement(d, None).unwrap();
    }
    println!("cold: {:?}/solve", t.elapsed() / 200);
    // eval cost
    let t = std::time::Instant::now();
    let y = nalgebra::SVector::<f64,5>::new(0.5, 0.7, 0.0, 0.0, 0.0);
    let eq = bfp_force::model::shape::ShapeEquation { inv_curvature_radius: 1.0, c: 0.01 };
    let mut acc = 0.0;
    for i in 0..1_000_000 { let mut yy = y; yy[1] += i as f64 * 1e-9; acc += eq.rhs(&yy).unwrap()[3]; }
    println!("rhs {:?} {acc}", t.elapsed() / 1_000_000);
}
