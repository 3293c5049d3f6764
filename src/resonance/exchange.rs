//! Energy exchange between bounce and swing in a run: the mode energies, their
//! slow envelopes, the exchange period (spacing of the swing-energy envelope's
//! maxima) and whether an exchange happened.

use super::floquet::radial_potential;
use crate::model::SpringPendulum;
use crate::signal::median;

/// Energies of the two modes at one state [J].
///
/// Swing: E_theta = 1/2 M L^2 theta'^2 + mu g L (1 - cos theta), L = l + r.
/// Bounce: E_r = 1/2 M r'^2 + U(r) - U(rs), U the radial potential (spring
/// minus weight), zero at rest at the static stretch. M = m + m_s/3, mu = m + m_s/2.
pub fn mode_energies(model: &SpringPendulum, p: &[f64], x: &[f64; 4]) -> (f64, f64) {
    let get = |n: &str| crate::model::Model::param_index(model, n).map_or(0.0, |i| p[i]);
    let big_m = get("m") + get("m_s") / 3.0;
    let mu = get("m") + get("m_s") / 2.0;
    let (g, l) = (get("g"), get("l"));
    let rs = model.static_stretch(p);
    let [r, th, rd, thd] = *x;
    let len = l + r;
    let swing = 0.5 * big_m * len * len * thd * thd + mu * g * len * (1.0 - th.cos());
    let bounce =
        0.5 * big_m * rd * rd + radial_potential(model, p, r) - radial_potential(model, p, rs);
    (bounce, swing)
}

/// Centred moving average of `y` over a time window `width` [s] (trapezoid
/// integral, so irregular sampling is weighted by time). Near the record's ends
/// the window is cut to the record.
pub fn moving_average(t: &[f64], y: &[f64], width: f64) -> Vec<f64> {
    let n = t.len();
    let mut cum = vec![0.0; n];
    for i in 1..n {
        cum[i] = cum[i - 1] + 0.5 * (y[i] + y[i - 1]) * (t[i] - t[i - 1]);
    }
    let integral_at = |s: f64| -> f64 {
        // Integral from t[0] to s (s clamped to the record).
        let s = s.clamp(t[0], t[n - 1]);
        let k = t.partition_point(|&ti| ti <= s).clamp(1, n - 1);
        let (t0, t1) = (t[k - 1], t[k]);
        let w = if t1 > t0 { (s - t0) / (t1 - t0) } else { 0.0 };
        let ys = y[k - 1] + w * (y[k] - y[k - 1]);
        cum[k - 1] + 0.5 * (y[k - 1] + ys) * (s - t0)
    };
    (0..n)
        .map(|i| {
            let a = (t[i] - width / 2.0).max(t[0]);
            let b = (t[i] + width / 2.0).min(t[n - 1]);
            if b > a {
                (integral_at(b) - integral_at(a)) / (b - a)
            } else {
                y[i]
            }
        })
        .collect()
}

/// The slow envelope of a mode energy: two passes of a moving average over one
/// swing period, which removes the ripple at the swing and bounce frequencies
/// and leaves the exchange.
pub fn slow_envelope(t: &[f64], energy: &[f64], swing_period_s: f64) -> Vec<f64> {
    let once = moving_average(t, energy, swing_period_s);
    moving_average(t, &once, swing_period_s)
}

/// Times [s] of the maxima of a slow envelope that are real exchange maxima:
/// interior (at least `margin_s` from either end of the record, where the
/// smoothing window is cut) and prominent (the envelope falls by at least
/// `min_drop` of the maximum's height on both sides before rising above it).
/// Each time is refined by a parabola through the neighbouring samples.
pub fn envelope_maxima(t: &[f64], env: &[f64], margin_s: f64, min_drop: f64) -> Vec<f64> {
    let n = t.len();
    if n < 3 {
        return vec![];
    }
    let mut out = vec![];
    for i in 1..n - 1 {
        if !(env[i] > env[i - 1] && env[i] >= env[i + 1]) {
            continue;
        }
        if t[i] - t[0] < margin_s || t[n - 1] - t[i] < margin_s {
            continue;
        }
        let height = env[i];
        let side_low = |range: &mut dyn Iterator<Item = usize>| -> f64 {
            let mut low = height;
            for j in range {
                if env[j] > height {
                    break;
                }
                low = low.min(env[j]);
            }
            low
        };
        let left = side_low(&mut (0..i).rev());
        let right = side_low(&mut (i + 1..n));
        if height - left.max(right) < min_drop * height.abs() {
            continue;
        }
        // Parabola through (i-1, i, i+1).
        let (y0, y1, y2) = (env[i - 1], env[i], env[i + 1]);
        let denom = y0 - 2.0 * y1 + y2;
        let shift = if denom < 0.0 {
            (0.5 * (y0 - y2) / denom).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        let dt = if shift >= 0.0 {
            t[i + 1] - t[i]
        } else {
            t[i] - t[i - 1]
        };
        out.push(t[i] + shift * dt);
    }
    out
}

/// Mean spacing of successive maxima [s], its standard error (spread of the
/// spacings over their number's square root; none from a single spacing) and
/// the number of spacings.
pub fn mean_spacing(maxima: &[f64]) -> Option<(f64, Option<f64>, usize)> {
    if maxima.len() < 2 {
        return None;
    }
    let d: Vec<f64> = maxima.windows(2).map(|w| w[1] - w[0]).collect();
    let n = d.len();
    let mean = d.iter().sum::<f64>() / n as f64;
    let se = (n >= 2).then(|| {
        let var = d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        (var / n as f64).sqrt()
    });
    Some((mean, se, n))
}

/// The state of a run at each sample time, as the exchange analysis needs it.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSeries {
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// r [m] (the static stretch where the run recorded no stretch).
    pub r: Vec<f64>,
    /// theta [rad].
    pub theta: Vec<f64>,
    /// r' [m/s] (`None` where the run recorded no stretch).
    pub r_dot: Option<Vec<f64>>,
    /// theta' [rad/s].
    pub theta_dot: Vec<f64>,
}

/// Running median of `width` (odd) samples: removes isolated drop-outs.
pub fn running_median(y: &[f64], width: usize) -> Vec<f64> {
    let half = width / 2;
    let n = y.len();
    (0..n)
        .map(|i| {
            let a = i.saturating_sub(half);
            let b = (i + half + 1).min(n);
            median(&y[a..b])
        })
        .collect()
}

/// Value and slope at each sample from a least-squares quadratic through the
/// samples within `half_width` [s] (after a 5-sample running median against
/// drop-outs): the recorded angle and stretch and their rates.
pub fn local_quadratic(t: &[f64], y: &[f64], half_width: f64) -> (Vec<f64>, Vec<f64>) {
    let clean = running_median(y, 5);
    let n = t.len();
    let mut values = vec![0.0; n];
    let mut slopes = vec![0.0; n];
    let mut a = 0usize;
    let mut b = 0usize;
    for i in 0..n {
        while t[i] - t[a] > half_width {
            a += 1;
        }
        while b < n && t[b] - t[i] <= half_width {
            b += 1;
        }
        // Normal equations in s = (t - t_i)/h (well scaled).
        let mut ata = nalgebra::Matrix3::<f64>::zeros();
        let mut atb = nalgebra::Vector3::<f64>::zeros();
        for j in a..b {
            let s = (t[j] - t[i]) / half_width;
            let row = nalgebra::Vector3::new(1.0, s, s * s);
            ata += row * row.transpose();
            atb += row * clean[j];
        }
        match ata.cholesky() {
            Some(ch) if b - a >= 3 => {
                let c = ch.solve(&atb);
                values[i] = c[0];
                slopes[i] = c[1] / half_width;
            }
            _ => {
                values[i] = clean[i];
                slopes[i] = 0.0;
            }
        }
    }
    (values, slopes)
}

/// What one run's motion shows about the exchange.
#[derive(Debug, Clone, PartialEq)]
pub struct ExchangeTrace {
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// Slow envelope of the bounce energy [J] (`None` without a stretch record).
    pub bounce_energy_j: Option<Vec<f64>>,
    /// Slow envelope of the swing energy [J].
    pub swing_energy_j: Vec<f64>,
    /// Times of the swing-energy envelope's maxima [s].
    pub maxima_s: Vec<f64>,
    /// Mean spacing of the maxima, its standard error, number of spacings.
    pub period: Option<(f64, Option<f64>, usize)>,
    /// Most negative and most positive angle [rad].
    pub theta_range_rad: (f64, f64),
    /// Swing amplitude at release, sqrt(theta0^2 + (theta0'/omega_theta)^2) [rad].
    pub release_swing_rad: f64,
    /// Why `exchange` is what it is.
    pub evidence: ExchangeEvidence,
}

/// The tests behind the exchange verdict.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct ExchangeEvidence {
    /// Largest |theta| over the release swing amplitude.
    pub swing_growth: f64,
    /// Lowest bounce energy over its release value, corrected for the radial
    /// damping's exponential decay exp(-c_r t / M) (`None`: no stretch record,
    /// or the bounce carried under a tenth of the energy at release).
    pub bounce_energy_left: Option<f64>,
    /// Largest bounce energy over the swing's release energy, for releases
    /// where the swing carried over nine tenths of the energy (`None` otherwise).
    pub bounce_share_of_swing: Option<f64>,
    /// How far the swing's share of the two modes' energy goes back and forth:
    /// the largest rise followed by a fall (or fall followed by a rise), the
    /// smaller of the two legs. Damping alone moves the share one way only.
    pub partition_swing: Option<f64>,
    /// Exchange: the swing grows past twice its release amplitude, or the bounce
    /// loses more than half its energy beyond what radial damping explains, or
    /// (swing-first release) the bounce takes more than half the swing's
    /// energy, or the energy share swings back and forth by more than 0.2.
    pub exchange: bool,
}

/// Options of the exchange analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExchangeOptions {
    /// Linearised swing frequency omega_theta [rad/s] (smoothing window and release amplitude).
    pub omega_theta: f64,
    /// Radial damping c_r [N s/m] the bounce energy is corrected for.
    pub c_r: f64,
    /// Effective radial mass M [kg].
    pub big_m: f64,
    /// The release state r, theta, r', theta' (the swing amplitude at release
    /// comes from it, not from the first, noisiest samples).
    pub release: [f64; 4],
    /// Mean energy the measurement noise adds to the swing energy [J] (0 for a
    /// simulation): maxima and growth must stand out of it.
    pub noise_energy_j: f64,
}

/// Analyse a state series: slow mode-energy envelopes, exchange maxima and verdict.
pub fn analyse(
    model: &SpringPendulum,
    p: &[f64],
    states: &StateSeries,
    opt: &ExchangeOptions,
) -> ExchangeTrace {
    let t = &states.time_s;
    let n = t.len();
    let swing_period = std::f64::consts::TAU / opt.omega_theta;
    let mut e_bounce = Vec::with_capacity(n);
    let mut e_swing = Vec::with_capacity(n);
    for k in 0..n {
        let rd = states.r_dot.as_ref().map_or(0.0, |v| v[k]);
        let (b, s) = mode_energies(
            model,
            p,
            &[states.r[k], states.theta[k], rd, states.theta_dot[k]],
        );
        e_bounce.push(b);
        e_swing.push(s);
    }
    let swing_env = slow_envelope(t, &e_swing, swing_period);
    let bounce_env = states
        .r_dot
        .as_ref()
        .map(|_| slow_envelope(t, &e_bounce, swing_period));
    // Two passes of one period: the envelope is complete a period from each end.
    // A maximum must stand out of the noise energy as well as of its neighbours.
    let maxima: Vec<f64> = envelope_maxima(t, &swing_env, swing_period, 0.1)
        .into_iter()
        .filter(|&tm| {
            let k = t.partition_point(|&s| s < tm).min(n - 1);
            swing_env[k] > 10.0 * opt.noise_energy_j
        })
        .collect();
    let period = mean_spacing(&maxima);
    let (lo, hi) = states
        .theta
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let [_, th0, _, thd0] = opt.release;
    let release_swing_rad = (th0.powi(2) + (thd0 / opt.omega_theta).powi(2)).sqrt();
    // Growth from the slow envelope (less the noise energy) as a swing
    // amplitude: E = mu g L (1 - cos A) at the turning point. The raw extremes
    // of a noisy record would grow with the noise.
    let get = |name: &str| crate::model::Model::param_index(model, name).map_or(0.0, |i| p[i]);
    let weight_len =
        (get("m") + get("m_s") / 2.0) * get("g") * (get("l") + model.static_stretch(p));
    let env_amplitude = |e: f64| {
        let c = (1.0 - (e - opt.noise_energy_j).max(0.0) / weight_len).clamp(-1.0, 1.0);
        c.acos()
    };

    // Energies at release from the first full window.
    let start = t.partition_point(|&ti| ti - t[0] < swing_period).min(n - 1);
    let end = t
        .partition_point(|&ti| ti <= t[n - 1] - swing_period)
        .max(start + 1)
        .min(n);
    let largest_swing = (start..end)
        .map(|k| env_amplitude(swing_env[k]))
        .fold(0.0, f64::max);
    let swing_growth = largest_swing / release_swing_rad.max(1e-12);
    let (mut bounce_left, mut bounce_share) = (None, None);
    let mut partition_swing = None;
    if let Some(env) = &bounce_env {
        let total = env[start] + swing_env[start];
        if total > 0.0 && env[start] >= 0.1 * total {
            let decay = opt.c_r / opt.big_m;
            bounce_left = (start..end)
                .map(|k| env[k] * (decay * (t[k] - t[start])).exp() / env[start])
                .reduce(f64::min);
        }
        if total > 0.0 && swing_env[start] >= 0.9 * total {
            bounce_share = (start..end)
                .map(|k| env[k] / swing_env[start])
                .reduce(f64::max);
        }
        let fraction: Vec<f64> = (start..end)
            .map(|k| {
                let sw = (swing_env[k] - opt.noise_energy_j).max(0.0);
                sw / (sw + env[k]).max(1e-300)
            })
            .collect();
        partition_swing = Some(back_and_forth(&fraction));
    }
    let exchange = swing_growth > 2.0
        || bounce_left.is_some_and(|v| v < 0.5)
        || bounce_share.is_some_and(|v| v > 0.5)
        || partition_swing.is_some_and(|v| v > 0.2);
    ExchangeTrace {
        time_s: t.clone(),
        bounce_energy_j: bounce_env,
        swing_energy_j: swing_env,
        maxima_s: maxima,
        period,
        theta_range_rad: (lo, hi),
        release_swing_rad,
        evidence: ExchangeEvidence {
            swing_growth,
            bounce_energy_left: bounce_left,
            bounce_share_of_swing: bounce_share,
            partition_swing,
            exchange,
        },
    }
}

/// The largest there-and-back movement of `x`: max over t1 < t2 < t3 of
/// min(|x2 - x1|, |x2 - x3|) with x2 an extreme between them (a peak or a dip).
pub fn back_and_forth(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 3 {
        return 0.0;
    }
    // Running minimum and maximum from the left and from the right.
    let mut left_min = vec![0.0; n];
    let mut left_max = vec![0.0; n];
    let (mut lo, mut hi) = (x[0], x[0]);
    for k in 0..n {
        lo = lo.min(x[k]);
        hi = hi.max(x[k]);
        left_min[k] = lo;
        left_max[k] = hi;
    }
    let (mut lo, mut hi) = (x[n - 1], x[n - 1]);
    let mut best: f64 = 0.0;
    for k in (0..n).rev() {
        lo = lo.min(x[k]);
        hi = hi.max(x[k]);
        let peak = (x[k] - left_min[k]).min(x[k] - lo);
        let dip = (left_max[k] - x[k]).min(hi - x[k]);
        best = best.max(peak).max(dip);
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maxima_of_a_modulated_envelope_are_spaced_by_the_modulation_period() {
        let t: Vec<f64> = (0..6001).map(|i| i as f64 * 0.01).collect();
        let env: Vec<f64> = t
            .iter()
            .map(|&s| 1.0 + (std::f64::consts::TAU * s / 7.3 + 0.4).cos())
            .collect();
        let maxima = envelope_maxima(&t, &env, 1.0, 0.2);
        let (period, se, n) = mean_spacing(&maxima).unwrap();
        assert!((period - 7.3).abs() < 1e-3, "{period}");
        assert!(se.unwrap() < 1e-3 && n >= 6);
    }

    #[test]
    fn local_quadratic_recovers_a_sine_and_its_rate_through_drop_outs() {
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 0.01).collect();
        let w = 4.9;
        let mut y: Vec<f64> = t.iter().map(|&s| 0.2 * (w * s).sin()).collect();
        y[500] = 5.0;
        y[1200] = -5.0;
        let (v, d) = local_quadratic(&t, &y, 0.05);
        for k in (10..1990).step_by(37) {
            assert!((v[k] - 0.2 * (w * t[k]).sin()).abs() < 2e-3, "{k}");
            assert!((d[k] - 0.2 * w * (w * t[k]).cos()).abs() < 2e-2, "{k}");
        }
    }

    #[test]
    fn moving_average_of_a_full_period_removes_a_sine() {
        let t: Vec<f64> = (0..3001).map(|i| i as f64 * 0.01).collect();
        let y: Vec<f64> = t.iter().map(|&s| 2.0 + (5.0 * s).sin()).collect();
        let avg = moving_average(&t, &y, std::f64::consts::TAU / 5.0);
        for k in 200..2800 {
            assert!((avg[k] - 2.0).abs() < 1e-3, "{k}: {}", avg[k]);
        }
    }
}
