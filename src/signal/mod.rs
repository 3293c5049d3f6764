//! Signal facts read straight off a recorded channel, before any model: its
//! noise floor and its dominant frequency. The fitter uses them for weights and
//! starting values; the adequacy layer for its verdicts.

/// Noise standard deviation of a channel from its high-frequency content:
/// the robust (MAD) scale of third differences, divided by sqrt(20) (the
/// standard deviation of a third difference of white noise). Valid when the
/// signal is smooth over four samples (here: bounce at 1.5 Hz sampled at 100 Hz
/// changes its third difference by ~(2 pi 1.5 / 100)^3 A = 8e-4 A). Drop-outs
/// do not inflate it (median based). `None` for fewer than 10 samples.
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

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
    }
}
