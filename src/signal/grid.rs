//! Quantisation: a channel whose values sit on a grid (a ruler read to the
//! centimetre, an ADC's counts through a linear calibration) cannot show noise
//! below its step. Rounding to a step `q` adds an error uniform on
//! `[-q/2, q/2]`, of standard deviation `q / sqrt(12)`; a noise floor
//! estimated below that (third differences of a rounded slow signal are
//! mostly zero) would weight the fit as if the data were exact.

/// Fraction of a step within which a difference counts as a whole number of
/// steps (the file's printed digits round a grid value a little).
const ON_GRID: f64 = 1e-3;

/// The grid step of `values`, when every change between neighbours is a
/// whole multiple of one step and the channel visits at least two levels:
/// the smallest nonzero change, or a half, third or quarter of it when the
/// smallest change seen is itself a multiple. `None` for a channel off any
/// grid, constant, or shorter than 10 samples.
pub fn grid_step(values: &[f64]) -> Option<f64> {
    if values.len() < 10 || values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let scale = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // Changes below the printed precision of the values are no steps.
    let resolution = scale * 1e-12;
    let changes: Vec<f64> = values
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .filter(|d| *d > resolution)
        .collect();
    let smallest = changes.iter().copied().fold(f64::INFINITY, f64::min);
    if !smallest.is_finite() {
        return None;
    }
    (1..=4).map(|k| smallest / k as f64).find(|&step| {
        // A step at the printed precision is every channel's: no grid.
        step > 1e3 * resolution
            && changes.iter().all(|d| {
                let n = d / step;
                (n - n.round()).abs() < ON_GRID
            })
    })
}

/// The standard deviation that rounding to `step` adds: `step / sqrt(12)`.
pub fn rounding_sd(step: f64) -> f64 {
    step / 12f64.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rounded_sine_sits_on_its_grid_and_a_smooth_one_does_not() {
        let smooth: Vec<f64> = (0..500)
            .map(|i| 0.07 + 0.01 * (0.05 * i as f64).sin())
            .collect();
        assert_eq!(grid_step(&smooth), None);
        let rounded: Vec<f64> = smooth.iter().map(|v| (v * 100.0).round() / 100.0).collect();
        let step = grid_step(&rounded).unwrap();
        assert!((step - 0.01).abs() < 1e-12, "{step}");
        // An ADC grid through a calibration line: counts x gain + offset.
        let adc: Vec<f64> = smooth
            .iter()
            .map(|v| (v / 7.3e-5).round() * 7.3e-5 + 0.0123)
            .collect();
        let step = grid_step(&adc).unwrap();
        assert!((step / 7.3e-5 - 1.0).abs() < 1e-6, "{step}");
        // Changes of two and three steps only: the grid is still found.
        let mut level = 0.0;
        let uneven: Vec<f64> = (0..40)
            .map(|i| {
                level += if i % 2 == 0 { 0.002 } else { -0.003 };
                level
            })
            .collect();
        assert!((grid_step(&uneven).unwrap() - 0.001).abs() < 1e-12);
        assert_eq!(grid_step(&[0.5; 20]), None);
    }

    #[test]
    fn rounding_error_has_the_uniform_sd() {
        // Rounding a dense ramp: the errors are uniform on [-q/2, q/2].
        let q = 0.01;
        let errs: Vec<f64> = (0..100_000)
            .map(|i| {
                let v = i as f64 * 1.234_567e-6;
                (v / q).round() * q - v
            })
            .collect();
        let sd = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
        assert!((sd / rounding_sd(q) - 1.0).abs() < 0.01, "{sd}");
    }
}
