//! Signal facts read straight off a recorded channel, before any model: its
//! noise floor and its dominant frequency. The fitter uses them for weights and
//! starting values; the adequacy layer for its verdicts.

pub mod grid;

/// Noise standard deviation of a channel from its high-frequency content:
/// the robust (MAD) scale of third differences, divided by sqrt(20) (the
/// standard deviation of a third difference of white noise). Valid when the
/// signal is smooth over four samples (here: bounce at 1.5 Hz sampled at 100 Hz
/// changes its third difference by ~(2 pi 1.5 / 100)^3 A = 8e-4 A). Drop-outs
/// do not inflate it (median based). `None` for fewer than 10 samples.
///
/// It sets the fitter's weights. [`crate::adequacy::estimate_noise_floor`] is
/// a different statistic, kept apart for that reason: it takes the median of
/// |D - median D| (centred MAD; averaged middle pair for even counts) of
/// differences of a chosen order, or their RMS, and reports a standard error.
/// This one takes the median of |D| about zero (upper middle), with its own
/// rounding of the Gaussian constant. The two agree for white noise on a
/// smooth signal but not to the bit, so swapping one for the other would move
/// every fit.
pub fn noise_floor(_time_s: &[f64], values: &[f64]) -> Option<f64> {
    if values.len() < 10 {
        return None;
    }
    let mut d: Vec<f64> = values
        .windows(4)
        .map(|w| (w[3] - 3.0 * w[2] + 3.0 * w[1] - w[0]).abs())
        .collect();
    d.sort_by(f64::total_cmp);
    // MAD of a zero-mean normal = 0.6745 sigma.
    let sigma = d[d.len() / 2] / 0.674_489_75 / 20f64.sqrt();
    (sigma > 0.0 && sigma.is_finite()).then_some(sigma)
}

/// Median of `values` (the mean of the middle pair for an even count; NaN for
/// none), from a copy: see [`median_in_place`].
pub fn median(values: &[f64]) -> f64 {
    median_in_place(&mut values.to_vec())
}

/// Median of `values` (the mean of the middle pair for an even count; NaN for
/// none) by selection, O(n); `values` is reordered. NaN-free input.
pub fn median_in_place(values: &mut [f64]) -> f64 {
    let n = values.len();
    if n == 0 {
        return f64::NAN;
    }
    let (below, &mut upper, _) = values.select_nth_unstable_by(n / 2, f64::total_cmp);
    if n % 2 == 1 {
        upper
    } else {
        // The lower middle is the largest of the elements below the upper one.
        let lower = below.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lower + upper)
    }
}

/// Frequency [Hz] of the largest spectral peak within `band` (Hz) of a channel,
/// from a Hann-windowed FFT of the mean-removed signal on its median sample
/// interval, refined by parabolic interpolation of the log amplitude.
pub fn dominant_frequency_hz(time_s: &[f64], values: &[f64], band: (f64, f64)) -> Option<f64> {
    use rustfft::num_complex::Complex;
    let n = values.len();
    if n < 16 || time_s.len() != n {
        return None;
    }
    let mut dt: Vec<f64> = time_s.windows(2).map(|w| w[1] - w[0]).collect();
    dt.sort_by(f64::total_cmp);
    let dt = dt[dt.len() / 2];
    let mean = values.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<Complex<f64>> = values
        .iter()
        .enumerate()
        .map(|(k, v)| {
            let w = 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / (n - 1) as f64).cos();
            Complex::new((v - mean) * w, 0.0)
        })
        .collect();
    rustfft::FftPlanner::new()
        .plan_fft_forward(n)
        .process(&mut buf);
    let df = 1.0 / (n as f64 * dt);
    let amp: Vec<f64> = buf[..n / 2].iter().map(|c| c.norm()).collect();
    let lo = ((band.0 / df).ceil() as usize).max(1);
    let hi = ((band.1 / df).floor() as usize).min(amp.len().saturating_sub(2));
    let k = (lo..=hi).max_by(|&a, &b| amp[a].total_cmp(&amp[b]))?;
    let (a, b, c) = (
        amp[k - 1].max(1e-300).ln(),
        amp[k].max(1e-300).ln(),
        amp[k + 1].max(1e-300).ln(),
    );
    let denom = a - 2.0 * b + c;
    let shift = if denom.abs() > 0.0 {
        0.5 * (a - c) / denom
    } else {
        0.0
    };
    Some((k as f64 + shift.clamp(-0.5, 0.5)) * df)
}

/// Indices of samples that leave the signal's own course: sensor drop-outs
/// (an ultrasonic reading zero or full scale) and other spikes.
///
/// Each sample is compared with the least-squares quadratic through its six
/// nearest unflagged neighbours (within 12 samples), and flagged when it misses
/// by more than `threshold` times the prediction's own standard deviation
/// sigma sqrt(1 + h) (h: the leverage of the centre, from a solve of the 3x3
/// normal matrix). Flags are refined until they stop changing, so a run of
/// adjacent drop-outs does not drag its clean neighbours along. The quadratic
/// follows the rig's motion to well under sigma at 100 Hz (third-derivative
/// error ~(omega h)^3 A ~ 1e-3 A); a white-noise sample passes 8 sigma with
/// probability 1 - 1e-15. Depends on the data only, so every model sees the
/// same list.
pub fn spikes(time_s: &[f64], values: &[f64], sigma: f64, threshold: f64) -> Vec<usize> {
    let n = values.len();
    if n < 7 || sigma <= 0.0 {
        return vec![];
    }
    let misses = |k: usize, flagged: &[bool]| -> bool {
        let mut idx: Vec<usize> = (k.saturating_sub(12)..=(k + 12).min(n - 1))
            .filter(|&j| j != k && !flagged[j])
            .collect();
        idx.sort_by_key(|&j| j.abs_diff(k));
        idx.truncate(6);
        if idx.len() < 4 {
            // Too few clean neighbours to judge: keep the current verdict.
            return flagged[k];
        }
        let t0 = time_s[k];
        let mut ata = nalgebra::Matrix3::<f64>::zeros();
        let mut atb = nalgebra::Vector3::<f64>::zeros();
        for &j in &idx {
            let dt = time_s[j] - t0;
            let row = nalgebra::Vector3::new(1.0, dt, dt * dt);
            ata += row * row.transpose();
            atb += row * values[j];
        }
        // 3x3 and well scaled (dt ~ 10 ms): Cholesky of the normal matrix is exact enough here.
        let Some(chol) = ata.cholesky() else {
            return false;
        };
        let c = chol.solve(&atb);
        let h = chol.solve(&nalgebra::Vector3::new(1.0, 0.0, 0.0))[0];
        (values[k] - c[0]).abs() > threshold * sigma * (1.0 + h).sqrt()
    };
    let mut flagged = vec![false; n];
    for _ in 0..10 {
        let next: Vec<bool> = (0..n).map(|k| misses(k, &flagged)).collect();
        if next == flagged {
            break;
        }
        flagged = next;
    }
    (0..n).filter(|&k| flagged[k]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn median_is_the_middle_value_or_the_mean_of_the_middle_pair() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(median(&[5.0, 5.0, -1.0, 7.0, 5.0, 0.0]), 5.0);
        assert!(median(&[]).is_nan());
        let mut v = vec![9.0, -2.0, 4.0, 4.5];
        assert_eq!(median_in_place(&mut v), 4.25);
    }

    #[test]
    fn noise_floor_and_frequency_of_a_noisy_bounce() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let noise = Normal::new(0.0, 3e-4).unwrap();
        let t: Vec<f64> = (0..6000).map(|i| i as f64 * 0.01).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|t| {
                0.07 + 0.04 * (std::f64::consts::TAU * 1.553 * t).cos() + noise.sample(&mut rng)
            })
            .collect();
        let s = noise_floor(&t, &y).unwrap();
        assert!((s / 3e-4 - 1.0).abs() < 0.05, "sigma {s}");
        let f = dominant_frequency_hz(&t, &y, (0.3, 10.0)).unwrap();
        // Bin width 1/60 Hz; interpolation brings it well inside a bin.
        assert!((f - 1.553).abs() < 0.005, "f {f}");
        // No white-noise sample is a spike at 8 sigma; injected drop-outs are.
        assert!(spikes(&t, &y, s, 8.0).is_empty());
        let mut z = y.clone();
        for (k, v) in [(100, 0.2064), (101, 0.2064), (3000, -0.079), (5999, 0.2064)] {
            z[k] = v;
        }
        assert_eq!(spikes(&t, &z, s, 8.0), vec![100, 101, 3000, 5999]);
    }
}
