//! Number formatting shared by all reports: significant digits, engineering
//! notation, value ± uncertainty and intervals. One style everywhere: `±`,
//! plain numbers in [1e-3, 1e5), engineering notation (exponent a multiple
//! of 3, so it reads as milli, micro, kilo) outside it, and the unit last.
//!
//! Uncertainties follow the Particle Data Group rounding rule: look at the
//! three leading digits of the uncertainty; 100–354 keep two significant
//! digits, 355–949 keep one, 950–999 round up to 1000 and keep two. The value
//! is then rounded to the same decimal place, so `172.8312 ± 0.1234 N/m`
//! prints as `172.83 ± 0.12 N/m`.

/// Magnitudes at or above this use scientific notation (plain numbers get too long).
const SCI_ABOVE: f64 = 1e5;
/// Non-zero magnitudes below this use scientific notation (too many zeros).
const SCI_BELOW: f64 = 1e-3;

fn non_finite(x: f64) -> Option<String> {
    if x.is_nan() {
        Some("NaN".to_string())
    } else if x.is_infinite() {
        Some(if x > 0.0 { "inf" } else { "-inf" }.to_string())
    } else {
        None
    }
}

fn needs_sci(magnitude: f64) -> bool {
    magnitude != 0.0 && !(SCI_BELOW..SCI_ABOVE).contains(&magnitude)
}

/// Decimal exponent of `x` (`floor(log10 |x|)`), for finite non-zero `x`.
fn exponent(x: f64) -> i32 {
    // Go through Rust's exact scientific formatting rather than log10, which
    // can be off by one right at powers of ten.
    let s = format!("{:e}", x.abs());
    s.split('e')
        .nth(1)
        .and_then(|e| e.parse().ok())
        .unwrap_or(0)
}

/// `x` in scientific notation with `sig` significant digits, e.g.
/// `fmt_sci(0.000012345, 3) == "1.23e-5"` (dimensionless; same unit as `x`).
pub fn fmt_sci(x: f64, sig: usize) -> String {
    if let Some(s) = non_finite(x) {
        return s;
    }
    format!("{:.*e}", sig.max(1) - 1, x)
}

/// The engineering exponent of `x`: its decimal exponent rounded down to a
/// multiple of 3 (`1.2e-5` -> -6, `1.2e5` -> 3).
fn engineering_exponent(x: f64) -> i32 {
    exponent(x).div_euclid(3) * 3
}

/// `x` with `sig` significant digits, plain for magnitudes in [1e-3, 1e5) and
/// in engineering notation otherwise: `fmt_sig(9.7612, 3) == "9.76"`,
/// `fmt_sig(0.00012345, 3) == "123e-6"`, `fmt_sig(0.0, 3) == "0"`.
pub fn fmt_sig(x: f64, sig: usize) -> String {
    if let Some(s) = non_finite(x) {
        return s;
    }
    if x == 0.0 {
        return "0".to_string();
    }
    let sig = sig.max(1);
    // Round first, so that 9.996 -> 10.0 is judged by its rounded magnitude.
    let rounded: f64 = format!("{:.*e}", sig - 1, x).parse().unwrap_or(x);
    if needs_sci(rounded.abs()) {
        let e3 = engineering_exponent(rounded);
        let decimals = (sig as i32 - 1 - (exponent(rounded) - e3)).max(0) as usize;
        return format!("{:.decimals$}e{e3}", rounded / 10f64.powi(e3));
    }
    let decimals = (sig as i32 - 1 - exponent(rounded)).max(0) as usize;
    format!("{rounded:.decimals$}")
}

/// The decimal place (power of ten) to which an uncertainty `sigma` and its
/// value are rounded, by the PDG rule (see the module docs). E.g. 0.1234 -> -2,
/// 0.0456 -> -2, 0.0996 -> -2 (shown as 0.10), 120 -> 1. `sigma` must be finite and > 0.
pub fn uncertainty_place(sigma: f64) -> i32 {
    let e = exponent(sigma);
    let lead = (sigma / 10f64.powi(e - 2)).round();
    if lead >= 1000.0 {
        // Rounding carried into the next decade (e.g. 0.09999 -> 100x).
        return e; // 2 significant digits of the next decade
    }
    if lead <= 354.0 {
        e - 1
    } else {
        e
    }
}

fn fixed_at_place(x: f64, place: i32) -> String {
    if place >= 0 {
        let step = 10f64.powi(place);
        format!("{:.0}", (x / step).round() * step)
    } else {
        let decimals = (-place) as usize;
        format!("{x:.decimals$}")
    }
}

fn with_unit(s: String, unit: &str) -> String {
    if unit.is_empty() {
        s
    } else {
        format!("{s} {unit}")
    }
}

/// `value ± sigma unit` with the uncertainty rounded by the PDG rule and the
/// value to the same place: `fmt_value_unc(172.8312, 0.1234, "N/m") ==
/// "172.83 ± 0.12 N/m"`. Very large or small numbers share one engineering
/// exponent: `"(12.34 ± 0.12)e-6 m"`. A missing (non-finite or negative) uncertainty
/// prints as `± n/a` with the value to 4 significant digits; a zero one as `± 0`.
/// `unit` may be empty.
pub fn fmt_value_unc(value: f64, sigma: f64, unit: &str) -> String {
    if !value.is_finite() || !sigma.is_finite() || sigma < 0.0 {
        return with_unit(format!("{} ± n/a", fmt_sig(value, 4)), unit);
    }
    if sigma == 0.0 {
        return with_unit(format!("{} ± 0", fmt_sig(value, 6)), unit);
    }
    let magnitude = value.abs().max(sigma);
    if needs_sci(magnitude) {
        let e = engineering_exponent(magnitude);
        let scale = 10f64.powi(e);
        let inner = fmt_value_unc(value / scale, sigma / scale, "");
        return with_unit(format!("({inner})e{e}"), unit);
    }
    let place = uncertainty_place(sigma);
    with_unit(
        format!(
            "{} ± {}",
            fixed_at_place(value, place),
            fixed_at_place(sigma, place)
        ),
        unit,
    )
}

/// An interval `[lo, hi] unit` with enough digits to resolve its width (two
/// significant digits of `hi - lo`): `fmt_ci(172.712, 172.951, "N/m") ==
/// "[172.71, 172.95] N/m"`. Very large or small endpoints share one
/// engineering exponent: `"[12.1, 14.6]e-6 s"`. A degenerate or reversed interval prints both ends to 4 significant digits.
pub fn fmt_ci(lo: f64, hi: f64, unit: &str) -> String {
    let width = hi - lo;
    if !(lo.is_finite() && hi.is_finite() && width > 0.0) {
        return with_unit(format!("[{}, {}]", fmt_sig(lo, 4), fmt_sig(hi, 4)), unit);
    }
    let magnitude = lo.abs().max(hi.abs());
    let place = exponent(width) - 1;
    let s = if needs_sci(magnitude) {
        let e3 = engineering_exponent(magnitude);
        let scale = 10f64.powi(e3);
        let decimals = (e3 - place).max(0) as usize;
        format!(
            "[{:.decimals$}, {:.decimals$}]e{e3}",
            lo / scale,
            hi / scale
        )
    } else {
        format!(
            "[{}, {}]",
            fixed_at_place(lo, place.min(0)),
            fixed_at_place(hi, place.min(0))
        )
    };
    with_unit(s, unit)
}

/// A p-value for tables: two significant digits, scientific below 1e-3
/// (`"3.2e-7"`: a probability has no unit to read a prefix of), and
/// `"< 1e-300"` when it underflowed to zero.
pub fn fmt_p_value(p: f64) -> String {
    if p == 0.0 {
        return "< 1e-300".to_string();
    }
    if p.is_finite() && p.abs() < SCI_BELOW {
        return fmt_sci(p, 2);
    }
    fmt_sig(p, 2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_with_uncertainty_follows_pdg_rounding() {
        assert_eq!(fmt_value_unc(172.8312, 0.1234, "N/m"), "172.83 ± 0.12 N/m");
        // 456 -> one significant digit
        assert_eq!(fmt_value_unc(9.7612, 0.0456, "rad/s"), "9.76 ± 0.05 rad/s");
        // 996 -> rounds up to 0.10, two digits
        assert_eq!(fmt_value_unc(1.0, 0.0996, ""), "1.00 ± 0.10");
        // uncertainty above 1: value rounded to tens
        assert_eq!(fmt_value_unc(12345.0, 123.0, "N"), "12350 ± 120 N");
        assert_eq!(fmt_value_unc(1.234e-5, 1.2e-7, "m"), "(12.34 ± 0.12)e-6 m");
        assert_eq!(
            fmt_value_unc(175170.0, 320.0, "N/m"),
            "(175.17 ± 0.32)e3 N/m"
        );
        assert_eq!(fmt_value_unc(4.1e-4, 1.1e-4, "N"), "(410 ± 110)e-6 N");
        assert_eq!(fmt_value_unc(-0.5, 0.25, ""), "-0.50 ± 0.25");
        assert_eq!(fmt_value_unc(2.0, f64::NAN, "kg"), "2.000 ± n/a kg");
    }

    #[test]
    fn significant_digits_and_scientific() {
        assert_eq!(fmt_sig(9.7612, 3), "9.76");
        assert_eq!(fmt_sig(9.996, 3), "10.0");
        assert_eq!(fmt_sig(0.0, 3), "0");
        assert_eq!(fmt_sig(0.00012345, 3), "123e-6");
        assert_eq!(fmt_sig(123456.0, 3), "123e3");
        assert_eq!(fmt_sig(-2.5e-8, 2), "-25e-9");
        assert_eq!(fmt_sig(-0.0123, 2), "-0.012");
        assert_eq!(fmt_sci(0.000012345, 3), "1.23e-5");
        assert_eq!(fmt_sig(f64::INFINITY, 3), "inf");
    }

    #[test]
    fn intervals_resolve_their_width() {
        assert_eq!(fmt_ci(172.712, 172.951, "N/m"), "[172.71, 172.95] N/m");
        assert_eq!(fmt_ci(1.0, 3.0, ""), "[1.0, 3.0]");
        assert_eq!(fmt_ci(1.21e-5, 1.46e-5, "s"), "[12.1, 14.6]e-6 s");
    }

    #[test]
    fn p_values() {
        assert_eq!(fmt_p_value(0.0346), "0.035");
        assert_eq!(fmt_p_value(0.5), "0.50");
        assert_eq!(fmt_p_value(3.21e-7), "3.2e-7");
        assert_eq!(fmt_p_value(0.0), "< 1e-300");
    }
}
