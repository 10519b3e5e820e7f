use bfp_force::tiers::*;
use bfp_force::scene::*;
fn main() {
    let mut p = Params::default();
    p.tier = Tier::Auto;
    let t = std::time::Instant::now();
    let mut e = Estimator::new(&p).unwrap();
    let tab = e.table().unwrap();
    println!("build {:?} nodes {} range {:?}", t.elapsed(), tab.len(), tab.range());
    let fmax = e.solver().force_limit().unwrap().state.clone();
    // dense sweep: compare table vs exact
    let n = 400;
    let (lo, hi) = (0.0, fmax.deflection);
    let mut worst = 0.0f64; let mut worst_bound_ratio = 0.0f64;
    for i in 1..n {
        let d = lo + (hi - lo) * i as f64 / n as f64;
        let ex = e.estimate_with(d, Tier::Exact);
        let tb = e.estimate_with(d, Tier::Table);
        let rel = (tb.force - ex.force).abs() / ex.force.abs();
        if ex.force < 0.95 * fmax.force { worst = worst.max(rel); }
        worst_bound_ratio = worst_bound_ratio.max((tb.force - ex.force).abs() / tb.error_bound);
        let au = e.estimate_with(d, Tier::Auto);
        assert!((au.force - ex.force).abs() <= 1e-3 * ex.force.abs(), "auto {d}");
    }
    println!("table max rel err {worst:e}, max err/bound {worst_bound_ratio}");
    let xs: Vec<f64> = (0..100000).map(|i| 1e-6 * (i as f64 / 100000.0)).collect();
    for tier in [Tier::Linear, Tier::Table, Tier::Auto, Tier::Exact] {
        let m = if tier == Tier::Exact { 2000 } else { 100000 };
        let t = std::time::Instant::now();
        let mut acc = 0.0;
        for x in &xs[..m] { acc += e.estimate_with(*x, tier).force; }
        println!("{tier}: {:?}/sample {acc:e}", t.elapsed() / m as u32);
    }
}
