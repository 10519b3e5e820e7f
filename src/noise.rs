//! A small deterministic Gaussian source (xorshift64* and Box-Muller) for
//! the simulated instruments (`--demo`, `bfp load`) and the tests' synthetic
//! runs: the same stream on every run and machine, no dependency, no
//! cryptography.

/// xorshift64* uniforms, Box-Muller Gaussians.
#[derive(Clone, Debug)]
pub struct Noise(u64);

impl Noise {
    /// The generator from `seed` (0, xorshift's fixed point, is taken as 1).
    pub fn new(seed: u64) -> Noise {
        Noise(seed.max(1))
    }

    /// Uniform in (0, 1), never 0 (so `ln` is finite).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal.
    pub fn gaussian(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniforms_in_the_open_interval_and_gaussians_of_unit_variance() {
        let mut n = Noise::new(0);
        let u: Vec<f64> = (0..10_000).map(|_| n.uniform()).collect();
        assert!(u.iter().all(|&x| x > 0.0 && x < 1.0));
        let g: Vec<f64> = (0..20_000).map(|_| n.gaussian()).collect();
        let mean = g.iter().sum::<f64>() / g.len() as f64;
        let var = g.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / g.len() as f64;
        assert!(
            mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
            "{mean} {var}"
        );
        // Seeded: the same stream again.
        let (mut a, mut b) = (Noise::new(7), Noise::new(7));
        assert!((0..100).all(|_| a.gaussian() == b.gaussian()));
    }
}
