//! Numbers with exact first derivatives: what the evaluation needs of a
//! number ([`Num`]), for plain `f64` and for [`Dual`], a value carrying its
//! derivatives in R and p (forward mode).

use std::ops::{Add, Div, Mul, Neg, Sub};

/// What the evaluation needs of a number: plain `f64`, or [`Dual`] carrying
/// d/dR and d/dp.
pub(super) trait Num:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    fn cst(x: f64) -> Self;
    fn v(self) -> f64;
    fn sqrt(self) -> Self;
    fn sin(self) -> Self;
    /// sin(self), given sin and cos of its value (found some cheaper way).
    fn sin_from(self, sin: f64, cos: f64) -> Self;
    fn cos(self) -> Self;
    fn atan2(self, x: Self) -> Self;
    fn recip(self) -> Self;
    /// 1 / sqrt(self).
    fn rsqrt(self) -> Self;
}

impl Num for f64 {
    fn cst(x: f64) -> Self {
        x
    }
    fn v(self) -> f64 {
        self
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn sin_from(self, sin: f64, _cos: f64) -> Self {
        sin
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn atan2(self, x: Self) -> Self {
        f64::atan2(self, x)
    }
    fn recip(self) -> Self {
        1.0 / self
    }
    fn rsqrt(self) -> Self {
        1.0 / f64::sqrt(self)
    }
}

/// A value with its derivatives with respect to R (`r`) and the contact
/// parameter (`p`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Dual {
    pub(super) v: f64,
    pub(super) r: f64,
    pub(super) p: f64,
}

impl Dual {
    pub(super) fn new(v: f64, r: f64, p: f64) -> Dual {
        Dual { v, r, p }
    }
    fn chain(self, v: f64, d: f64) -> Dual {
        Dual::new(v, self.r * d, self.p * d)
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual::new(self.v + o.v, self.r + o.r, self.p + o.p)
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual::new(self.v - o.v, self.r - o.r, self.p - o.p)
    }
}
impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual::new(
            self.v * o.v,
            self.r * o.v + self.v * o.r,
            self.p * o.v + self.v * o.p,
        )
    }
}
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        let q = self.v / o.v;
        Dual::new(q, (self.r - q * o.r) / o.v, (self.p - q * o.p) / o.v)
    }
}
impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual::new(-self.v, -self.r, -self.p)
    }
}
impl Add<f64> for Dual {
    type Output = Dual;
    fn add(self, o: f64) -> Dual {
        Dual::new(self.v + o, self.r, self.p)
    }
}
impl Sub<f64> for Dual {
    type Output = Dual;
    fn sub(self, o: f64) -> Dual {
        Dual::new(self.v - o, self.r, self.p)
    }
}
impl Mul<f64> for Dual {
    type Output = Dual;
    fn mul(self, o: f64) -> Dual {
        Dual::new(self.v * o, self.r * o, self.p * o)
    }
}
impl Div<f64> for Dual {
    type Output = Dual;
    fn div(self, o: f64) -> Dual {
        Dual::new(self.v / o, self.r / o, self.p / o)
    }
}

impl Num for Dual {
    fn cst(x: f64) -> Self {
        Dual::new(x, 0.0, 0.0)
    }
    fn v(self) -> f64 {
        self.v
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s)
    }
    fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(s, c)
    }
    fn sin_from(self, sin: f64, cos: f64) -> Self {
        self.chain(sin, cos)
    }
    fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(c, -s)
    }
    fn atan2(self, x: Self) -> Self {
        let n = x.v * x.v + self.v * self.v;
        Dual::new(
            self.v.atan2(x.v),
            (x.v * self.r - self.v * x.r) / n,
            (x.v * self.p - self.v * x.p) / n,
        )
    }
    fn recip(self) -> Self {
        let q = 1.0 / self.v;
        self.chain(q, -q * q)
    }
    fn rsqrt(self) -> Self {
        let q = 1.0 / self.v.sqrt();
        self.chain(q, -0.5 * q * q * q)
    }
}
