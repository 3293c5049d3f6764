//! Double-double arithmetic (value = hi + lo, about 32 significant digits) and a
//! compensated dot-product accumulator: the one home of extended precision.
//!
//! Two users need it. Iterative refinement of linear least squares only helps when
//! the residual of the current solution is computed more accurately than the solve
//! itself (the accumulator, Ogita-Rump-Oishi Dot2). NIST's zero-residual Lanczos1
//! problem has residuals ~1e-13 on data of size ~1, so data and model must be
//! carried beyond double precision for its residual sum of squares to come out to
//! more than ~3 digits (the number type, with exp and exact decimal parsing).
//! Algorithms after Dekker (1971), Knuth (TwoSum) and the QD library (Hida, Li &
//! Bailey 2001).

/// Error-free sum: returns (s, e) with s = fl(a + b) and a + b = s + e exactly.
#[inline]
pub(crate) fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    let e = (a - (s - bb)) + (b - bb);
    (s, e)
}

/// Error-free product: returns (p, e) with p = fl(a b) and a b = p + e exactly.
#[inline]
pub(crate) fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// Sum of a and b when |a| >= |b|, normalised to a double-double.
fn quick_two_sum(a: f64, b: f64) -> Dd {
    let s = a + b;
    Dd {
        hi: s,
        lo: b - (s - a),
    }
}

/// A double-double number `hi + lo` with `|lo| <= ulp(hi) / 2`.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Dd {
    pub hi: f64,
    pub lo: f64,
}

const LN2: Dd = Dd {
    hi: std::f64::consts::LN_2,
    lo: 2.319_046_813_846_299_6e-17,
};

impl Dd {
    /// Exact conversion of a double.
    pub(crate) fn from_f64(x: f64) -> Self {
        Dd { hi: x, lo: 0.0 }
    }

    pub(crate) fn add(self, y: Dd) -> Dd {
        let (s, e) = two_sum(self.hi, y.hi);
        let (t, f) = two_sum(self.lo, y.lo);
        let d = quick_two_sum(s, e + t);
        quick_two_sum(d.hi, d.lo + f)
    }

    pub(crate) fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }

    pub(crate) fn sub(self, y: Dd) -> Dd {
        self.add(y.neg())
    }

    pub(crate) fn mul(self, y: Dd) -> Dd {
        let p = self.hi * y.hi;
        let e = self.hi.mul_add(y.hi, -p) + (self.hi * y.lo + self.lo * y.hi);
        quick_two_sum(p, e)
    }

    pub(crate) fn mul_f(self, b: f64) -> Dd {
        self.mul(Dd::from_f64(b))
    }

    pub(crate) fn div_f(self, d: f64) -> Dd {
        let q1 = self.hi / d;
        let p = q1 * d;
        let e = q1.mul_add(d, -p);
        let q2 = (((self.hi - p) - e) + self.lo) / d;
        quick_two_sum(q1, q2)
    }

    fn scale(self, f: f64) -> Dd {
        Dd {
            hi: self.hi * f,
            lo: self.lo * f,
        }
    }

    /// exp, relative error ~1e-30 for arguments that neither overflow nor underflow.
    pub(crate) fn exp(self) -> Dd {
        if self.hi < -708.0 {
            return Dd::from_f64(0.0);
        }
        let k = (self.hi / LN2.hi).round();
        // Reduce: r = (x - k ln2) / 1024, |r| < 3.4e-4, then undo by squaring.
        let r = self.sub(LN2.mul_f(k)).scale(1.0 / 1024.0);
        let mut term = r;
        let mut s = r;
        for i in 2..=11 {
            term = term.mul(r).div_f(i as f64);
            s = s.add(term);
        }
        for _ in 0..10 {
            // (1 + s)^2 - 1 = 2 s + s^2, kept in the "minus one" form for accuracy.
            s = s.scale(2.0).add(s.mul(s));
        }
        s.add(Dd::from_f64(1.0)).scale(2f64.powi(k as i32))
    }

    /// Parse a decimal like `-2.513400000000E+00` exactly to double-double
    /// precision (mantissa of at most 15 digits, |exponent| <= 22); `None` otherwise.
    pub(crate) fn parse(token: &str) -> Option<Dd> {
        let t = token.trim();
        let (mant, exp) = match t.find(['E', 'e']) {
            Some(i) => (&t[..i], t[i + 1..].parse::<i32>().ok()?),
            None => (t, 0),
        };
        let (neg, mant) = match mant.strip_prefix('-') {
            Some(m) => (true, m),
            None => (false, mant.strip_prefix('+').unwrap_or(mant)),
        };
        let (int, frac) = mant.split_once('.').unwrap_or((mant, ""));
        let digits = format!("{int}{frac}");
        if digits.is_empty() || digits.len() > 15 || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        let m = digits.parse::<u64>().ok()? as f64;
        let e10 = exp - frac.len() as i32;
        if e10.abs() > 22 {
            return None;
        }
        let p = 10f64.powi(e10.abs());
        let v = if e10 >= 0 {
            Dd::from_f64(m).mul_f(p)
        } else {
            Dd::from_f64(m).div_f(p)
        };
        Some(if neg { v.neg() } else { v })
    }
}

/// Accumulator for a sum of products in double-double (Ogita-Rump-Oishi Dot2).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Acc {
    s: f64,
    c: f64,
}

impl Acc {
    /// Add a plain double.
    #[inline]
    pub(crate) fn add(&mut self, a: f64) {
        let (s, e) = two_sum(self.s, a);
        self.s = s;
        self.c += e;
    }

    /// Add a b exactly (up to the final rounding of the compensation term).
    #[inline]
    pub(crate) fn add_prod(&mut self, a: f64, b: f64) {
        let (p, e) = two_prod(a, b);
        self.add(p);
        self.c += e;
    }

    /// Add (a_hi + a_lo) b, where a_lo is the low part of a double-double.
    #[inline]
    pub(crate) fn add_dd_prod(&mut self, a_hi: f64, a_lo: f64, b: f64) {
        self.add_prod(a_hi, b);
        self.c += a_lo * b;
    }

    /// The accumulated value rounded to double.
    #[inline]
    pub(crate) fn value(&self) -> f64 {
        self.s + self.c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_exp_are_beyond_double_precision() {
        // 0.1 = hi + lo with lo = 0.1 - fl(0.1) = -5.551115123125783e-18.
        let x = Dd::parse("1.000000000000E-01").unwrap();
        assert_eq!(x.hi, 0.1);
        assert!((x.lo + 5.551_115_123_125_783e-18).abs() < 1e-32);
        // exp(1) = 2.718281828459045 + 1.4456468917292502e-16.
        let e = Dd::from_f64(1.0).exp();
        assert_eq!(e.hi, std::f64::consts::E);
        assert!((e.lo - 1.445_646_891_729_250_2e-16).abs() < 1e-30);
        // exp(a) exp(-a) = 1 to ~30 digits.
        let a = Dd::parse("3.725000000000E+00").unwrap();
        let one = a.exp().mul(a.neg().exp()).sub(Dd::from_f64(1.0));
        assert!(one.hi.abs() < 1e-29);
    }
}
