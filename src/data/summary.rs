//! What `springid check` prints: runs, channels, durations, sample rates, gaps.

use super::types::{Dataset, RigConstants, Run, RunKind};
use super::Channel;
use serde::Serialize;

/// Summary of one run's sampling.
#[derive(Debug, Clone, Serialize, PartialEq, schemars::JsonSchema)]
pub struct RunSummary {
    /// Run name.
    pub name: String,
    /// Declared kind, if any.
    pub kind: Option<RunKind>,
    /// Channels present (`stretch_m`, `angle_rad`).
    pub channels: Vec<Channel>,
    /// Whether they were converted from volts.
    pub from_volts: bool,
    /// Samples.
    pub samples: usize,
    /// Last minus first time [s].
    pub duration_s: f64,
    /// 1 / median sample interval [Hz].
    pub median_rate_hz: f64,
    /// Standard deviation of the sample interval [s] (sampling jitter).
    pub interval_sd_s: f64,
    /// Intervals longer than 1.5 x the median.
    pub gaps: usize,
    /// Longest interval [s].
    pub longest_interval_s: f64,
    /// Camera runs: frames where the tracker leapt (see [`tracker_jumps`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracker_jumps: Option<Vec<usize>>,
    /// The frames before a hand release, when the run starts in the
    /// experimenter's hand (see [`super::release`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hand_start: Option<super::release::HandStart>,
}

/// Multiple of the robust spread of the prediction errors beyond which a
/// frame counts as a tracker jump.
pub const JUMP_THRESHOLD: f64 = 8.0;

/// Frames (0-based data rows) where a camera track leapt: the marker is far
/// from where its four neighbours put it. Each coordinate is predicted by the
/// cubic through frames k-2, k-1, k+1, k+2 at their own times (Lagrange; on
/// an even clock `(-p[k-2] + 4 p[k-1] + 4 p[k+1] - p[k+2]) / 6`), exact for
/// motion that is locally cubic (a smooth swing sampled at 25-60 frames/s
/// leaves an error far below a millimetre). The times matter: with frames
/// missing (a gap, which `check` counts apart) the even-clock weights would
/// predict the wrong instant and report the gap as a jump. A jump is a frame
/// whose error exceeds [`JUMP_THRESHOLD`] times the errors' robust standard
/// deviation (1.4826 MAD) and is the largest of its neighbourhood (a jump
/// also disturbs the predictions of the frames beside it, by 2/3 and 1/6).
pub fn tracker_jumps(t: &[f64], x: &[f64], y: &[f64]) -> Vec<usize> {
    let n = t.len().min(x.len()).min(y.len());
    if n < 9 {
        return vec![];
    }
    // Lagrange weights of the four neighbours for the value at t[k].
    let weights = |k: usize| -> [f64; 4] {
        let nodes = [k - 2, k - 1, k + 1, k + 2];
        let mut w = [1.0; 4];
        for (i, &a) in nodes.iter().enumerate() {
            for &b in nodes.iter().filter(|&&b| b != a) {
                w[i] *= (t[k] - t[b]) / (t[a] - t[b]);
            }
        }
        w
    };
    let err = |p: &[f64], k: usize, w: &[f64; 4]| -> f64 {
        p[k] - (w[0] * p[k - 2] + w[1] * p[k - 1] + w[2] * p[k + 1] + w[3] * p[k + 2])
    };
    let e: Vec<f64> = (2..n - 2)
        .map(|k| {
            let w = weights(k);
            err(x, k, &w).hypot(err(y, k, &w))
        })
        .collect();
    // |e| of 2-D Gaussian errors is Rayleigh: its median is 1.1774 sigma.
    let sigma = crate::signal::median(&e) / 1.1774;
    if sigma.is_nan() || sigma <= 0.0 {
        return vec![];
    }
    let limit = JUMP_THRESHOLD * sigma;
    (0..e.len())
        .filter(|&i| {
            e[i] > limit && (i.saturating_sub(2)..(i + 3).min(e.len())).all(|j| e[j] <= e[i])
        })
        .map(|i| i + 2)
        .collect()
}

/// Summary of a dataset.
#[derive(Debug, Clone, Serialize, PartialEq, schemars::JsonSchema)]
pub struct DatasetSummary {
    /// Dataset name.
    pub name: String,
    /// Rig constants present, by rig.toml name (e.g. `mass_kg`).
    pub rig: std::collections::BTreeMap<String, f64>,
    /// Pull-test points.
    pub pull_test_points: usize,
    /// Sensor tables.
    pub sensor_tables: Vec<String>,
    /// Runs.
    pub runs: Vec<RunSummary>,
    /// Warnings found while loading.
    pub warnings: Vec<String>,
}

impl Run {
    /// Channels present, in the order of [`Channel::ALL`].
    pub fn channels(&self) -> Vec<Channel> {
        Channel::ALL
            .into_iter()
            .filter(|&c| self.channel(c).is_some())
            .collect()
    }
    /// A channel's values, when recorded.
    pub fn channel(&self, channel: Channel) -> Option<&[f64]> {
        match channel {
            Channel::Stretch => self.stretch_m.as_deref(),
            Channel::Angle => self.angle_rad.as_deref(),
            Channel::ThetaDot => self.theta_dot_rad_s.as_deref(),
            Channel::X => self.x_m.as_deref(),
            Channel::Y => self.y_m.as_deref(),
        }
    }
    /// Whether the run is a camera track (`x_m`, `y_m`).
    pub fn is_camera(&self) -> bool {
        self.x_m.is_some()
    }
    /// Median sample interval [s].
    pub fn median_interval_s(&self) -> f64 {
        let mut dt: Vec<f64> = self.time_s.windows(2).map(|w| w[1] - w[0]).collect();
        dt.sort_by(f64::total_cmp);
        dt[dt.len() / 2]
    }
}

impl RigConstants {
    /// The listed constants, or an error naming the missing ones.
    pub fn require(&self, which: &[&str]) -> Result<Vec<f64>, String> {
        let mut out = vec![];
        let mut missing = vec![];
        for w in which {
            let v = match *w {
                "mass_kg" => self.mass_kg,
                "spring_mass_kg" => self.spring_mass_kg,
                "unstretched_length_m" => self.unstretched_length_m,
                "gravity_m_s2" => self.gravity_m_s2,
                _ => None,
            };
            match v {
                Some(v) => out.push(v),
                None => missing.push(format!("[rig] {w}")),
            }
        }
        if missing.is_empty() {
            Ok(out)
        } else {
            Err(format!("rig.toml lacks {}", missing.join(", ")))
        }
    }
}

/// Summarise a loaded dataset.
pub fn summarise(ds: &Dataset) -> DatasetSummary {
    let mut rig = std::collections::BTreeMap::new();
    for (k, v) in [
        ("mass_kg", ds.rig.mass_kg),
        ("spring_mass_kg", ds.rig.spring_mass_kg),
        ("unstretched_length_m", ds.rig.unstretched_length_m),
        ("gravity_m_s2", ds.rig.gravity_m_s2),
    ] {
        if let Some(v) = v {
            rig.insert(k.to_string(), v);
        }
    }
    let hand_starts = ds.detect_hand_starts();
    let runs = ds
        .runs
        .iter()
        .map(|run| {
            let dt: Vec<f64> = run.time_s.windows(2).map(|w| w[1] - w[0]).collect();
            let median = run.median_interval_s();
            let mean = dt.iter().sum::<f64>() / dt.len() as f64;
            let sd = (dt.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / dt.len() as f64).sqrt();
            RunSummary {
                name: run.name.clone(),
                kind: run.meta.kind,
                channels: run.channels(),
                from_volts: run.from_volts,
                samples: run.time_s.len(),
                duration_s: run.time_s[run.time_s.len() - 1] - run.time_s[0],
                median_rate_hz: 1.0 / median,
                interval_sd_s: sd,
                gaps: dt.iter().filter(|&&d| d > 1.5 * median).count(),
                longest_interval_s: dt.iter().cloned().fold(0.0, f64::max),
                tracker_jumps: match (&run.x_m, &run.y_m) {
                    (Some(x), Some(y)) => Some(tracker_jumps(&run.time_s, x, y)),
                    _ => None,
                },
                hand_start: hand_starts.iter().find(|h| h.run == run.name).cloned(),
            }
        })
        .collect();
    DatasetSummary {
        name: ds.name.clone(),
        rig,
        pull_test_points: ds.pull_test.as_ref().map_or(0, Vec::len),
        sensor_tables: ds
            .sensor_tables
            .iter()
            .map(|t| {
                format!(
                    "{} ({}, {} rows)",
                    t.path.display(),
                    t.unit.as_str(),
                    t.volts.len()
                )
            })
            .collect(),
        runs,
        warnings: ds
            .warnings
            .iter()
            .cloned()
            .chain(
                ds.bob
                    .may_swing()
                    .then(|| super::release::HOOK_HAND_RELEASE_NOTE.to_string()),
            )
            .collect(),
    }
}

impl DatasetSummary {
    /// Readable table.
    pub fn render_text(&self) -> String {
        let mut s = format!("dataset {}\n", self.name);
        if self.rig.is_empty() {
            s.push_str("  rig constants: none\n");
        }
        for (k, v) in &self.rig {
            s.push_str(&format!("  {k:<22} {v}\n"));
        }
        s.push_str(&format!("  pull-test points: {}\n", self.pull_test_points));
        for t in &self.sensor_tables {
            s.push_str(&format!("  sensor table: {t}\n"));
        }
        s.push_str(&format!(
            "  {:<16} {:<13} {:<24} {:>7} {:>8} {:>8} {:>10} {:>5}\n",
            "run", "kind", "channels", "samples", "dur [s]", "rate[Hz]", "jitter[s]", "gaps"
        ));
        for r in &self.runs {
            let names: Vec<&str> = r.channels.iter().map(|c| c.as_str()).collect();
            let mut ch = names.join("+");
            if r.from_volts {
                ch.push_str(" (V)");
            }
            s.push_str(&format!(
                "  {:<16} {:<13} {:<24} {:>7} {:>8.2} {:>8.1} {:>10.2e} {:>5}\n",
                r.name,
                r.kind.map_or("-", RunKind::as_str),
                ch,
                r.samples,
                r.duration_s,
                r.median_rate_hz,
                r.interval_sd_s,
                r.gaps
            ));
        }
        for r in &self.runs {
            if let Some(jumps) = &r.tracker_jumps {
                s.push_str(&format!(
                    "  camera run {}: {:.2} frames/s, {} gaps, {} tracker jump{}{}\n",
                    r.name,
                    r.median_rate_hz,
                    r.gaps,
                    jumps.len(),
                    if jumps.len() == 1 { "" } else { "s" },
                    if jumps.is_empty() {
                        String::new()
                    } else {
                        format!(
                            " (data rows {}; fit with --robust huber to down-weight them)",
                            jumps
                                .iter()
                                .map(|k| k.to_string())
                                .collect::<Vec<_>>()
                                .join(", ")
                        )
                    }
                ));
            }
        }
        for h in self.runs.iter().filter_map(|r| r.hand_start.as_ref()) {
            s.push_str(&format!("  hand release: {}\n", h.check_sentence()));
        }
        for w in &self.warnings {
            s.push_str(&format!("  warning: {w}\n"));
        }
        s
    }
}
