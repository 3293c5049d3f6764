//! Unit slips: a channel whose values look like another unit than its header
//! says (millimetres labelled metres, degrees labelled radians, milliseconds
//! labelled seconds). `check` lists them; `fit` and `investigate` stop on them
//! (exit 2) unless the user accepts the units, because a fit to data in the
//! wrong unit runs for minutes and returns confident nonsense (Ft = 1584 N).

use super::Channel;
use super::{Dataset, Run};
use serde::Serialize;
use std::path::PathBuf;

/// Largest |angle| a pendulum's angle in radians can take (a full half-turn);
/// beyond it the column reads like degrees.
const MAX_ANGLE_RAD: f64 = std::f64::consts::PI;

/// Stretch readings outside this range [m] cannot be a bench spring's stretch
/// (a 10 m stretch, a 1 m compression); they read like millimetres. The same
/// limits as the loader's warning, so `check` and `fit` agree.
const STRETCH_RANGE_M: (f64, f64) = (-1.0, 10.0);

/// Swing period assumed when the rig has no unstretched length [s]: the
/// period of a 6 cm pendulum, shorter than any bench rig's.
const SHORTEST_SWING_PERIOD_S: f64 = 0.5;

/// Which unit a channel seems to be in instead of the one it is labelled with.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum UnitSlipKind {
    /// `angle_rad` values beyond pi: degrees.
    DegreesAsRadians {
        /// Largest |value| [the column's number].
        max_abs: f64,
    },
    /// `stretch_m` values outside -1..10 m: millimetres.
    MillimetresAsMetres {
        /// First value outside the range.
        value: f64,
    },
    /// Sample interval longer than half the swing period: milliseconds.
    MillisecondsAsSeconds {
        /// Median sample interval as labelled [s].
        median_interval: f64,
        /// Half the rig's linear swing period [s], the longest interval that
        /// can still resolve the swing.
        half_swing_period_s: f64,
    },
}

/// One unit slip, with the file it is in and a sentence for the user.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct UnitSlip {
    /// File the channel came from.
    pub file: PathBuf,
    /// Column name.
    pub column: String,
    /// What was found.
    pub finding: UnitSlipKind,
    /// The finding in a sentence.
    pub sentence: String,
}

/// Every unit slip of a loaded dataset (runs in order, then the pull test).
pub fn unit_slips(ds: &Dataset) -> Vec<UnitSlip> {
    let mut out = vec![];
    let half_swing = half_swing_period_s(ds);
    for run in &ds.runs {
        run_slips(run, half_swing, &mut out);
    }
    if let Some(points) = &ds.pull_test {
        if let Some(p) = points
            .iter()
            .find(|p| p.extension_m < STRETCH_RANGE_M.0 || p.extension_m > STRETCH_RANGE_M.1)
        {
            out.push(UnitSlip {
                file: ds.root.join("pull-test.csv"),
                column: "extension_m".into(),
                finding: UnitSlipKind::MillimetresAsMetres {
                    value: p.extension_m,
                },
                sentence: format!(
                    "pull-test.csv:{}: extension_m reads {} m, which no bench spring stretches: the values look like millimetres",
                    p.line, p.extension_m
                ),
            });
        }
    }
    out
}

/// Half the linear swing period 2 pi sqrt(L / g) of the rig [s], with L the
/// unstretched length plus the median recorded stretch; the shortest bench
/// period when the rig lacks the length.
fn half_swing_period_s(ds: &Dataset) -> f64 {
    let g = ds.rig.gravity_m_s2.unwrap_or(9.81);
    let Some(l) = ds.rig.unstretched_length_m else {
        return 0.5 * SHORTEST_SWING_PERIOD_S;
    };
    let stretch = ds
        .runs
        .iter()
        .filter_map(|r| r.stretch_m.as_deref())
        .map(crate::signal::median)
        .find(|s| (STRETCH_RANGE_M.0..=STRETCH_RANGE_M.1).contains(s))
        .unwrap_or(0.0)
        .max(0.0);
    let length = (l + stretch).max(0.01);
    std::f64::consts::PI * (length / g).sqrt()
}

fn run_slips(run: &Run, half_swing: f64, out: &mut Vec<UnitSlip>) {
    if let Some(a) = &run.angle_rad {
        let max_abs = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if max_abs > MAX_ANGLE_RAD {
            out.push(UnitSlip {
                file: run.path.clone(),
                column: Channel::Angle.to_string(),
                finding: UnitSlipKind::DegreesAsRadians { max_abs },
                sentence: format!(
                    "{}: angle_rad reaches {max_abs:.3}, beyond pi: the values look like degrees",
                    run.path.display()
                ),
            });
        }
    }
    if let Some(s) = &run.stretch_m {
        if let Some(&value) = s
            .iter()
            .find(|v| **v < STRETCH_RANGE_M.0 || **v > STRETCH_RANGE_M.1)
        {
            out.push(UnitSlip {
                file: run.path.clone(),
                column: Channel::Stretch.to_string(),
                finding: UnitSlipKind::MillimetresAsMetres { value },
                sentence: format!(
                    "{}: stretch_m reads {value} m, which no bench spring stretches: the values look like millimetres",
                    run.path.display()
                ),
            });
        }
    }
    let dts: Vec<f64> = run.time_s.windows(2).map(|w| w[1] - w[0]).collect();
    if !dts.is_empty() {
        let median_interval = crate::signal::median(&dts);
        if median_interval > half_swing {
            out.push(UnitSlip {
                file: run.path.clone(),
                column: "time_s".into(),
                finding: UnitSlipKind::MillisecondsAsSeconds {
                    median_interval,
                    half_swing_period_s: half_swing,
                },
                sentence: format!(
                    "{}: time_s steps by {median_interval} s (median), longer than half the rig's swing period ({:.3} s), \
                     so not one swing could be resolved: the times look like milliseconds ({median_interval} ms is {:.0} Hz)",
                    run.path.display(),
                    half_swing,
                    1e3 / median_interval
                ),
            });
        }
    }
}

/// The error text of `fit` and `investigate` when slips are found.
pub fn unit_slip_message(slips: &[UnitSlip]) -> String {
    format!(
        "the data look like the wrong units, so the fit would be meaningless: {}. Convert the columns (or fix \
         [sensors] units in rig.toml); if the values are right as labelled, rerun with --accept-units",
        slips
            .iter()
            .map(|s| s.sentence.as_str())
            .collect::<Vec<_>>()
            .join("; ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::{RigConstants, RunMeta};

    fn dataset(time_s: Vec<f64>, stretch: Vec<f64>, angle: Vec<f64>) -> Dataset {
        Dataset {
            root: PathBuf::from("ds"),
            name: "t".into(),
            description: String::new(),
            rig: RigConstants {
                mass_kg: Some(1.8),
                spring_mass_kg: None,
                unstretched_length_m: Some(0.333),
                gravity_m_s2: Some(9.81),
            },
            nominal: Default::default(),
            sensors: Default::default(),
            limits: Default::default(),
            camera: Default::default(),
            bob: Default::default(),
            pull_test: None,
            sensor_tables: vec![],
            runs: vec![Run {
                name: "r".into(),
                path: PathBuf::from("ds/runs/r.csv"),
                lines: (2..time_s.len() + 2).collect(),
                time_s,
                stretch_m: Some(stretch),
                angle_rad: Some(angle),
                theta_dot_rad_s: None,
                x_m: None,
                y_m: None,
                from_volts: false,
                meta: RunMeta::default(),
            }],
            warnings: vec![],
            input_sha256: Default::default(),
            hand_starts: vec![],
        }
    }

    #[test]
    fn each_slip_is_found_and_right_units_pass() {
        let n = 600;
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.01).collect();
        let r: Vec<f64> = t.iter().map(|t| 0.07 + 0.01 * (9.4 * t).sin()).collect();
        let th: Vec<f64> = t.iter().map(|t| 0.2 * (4.7 * t).cos()).collect();
        assert!(unit_slips(&dataset(t.clone(), r.clone(), th.clone())).is_empty());
        let mm: Vec<f64> = r.iter().map(|v| v * 1e3).collect();
        let deg: Vec<f64> = th.iter().map(|v| v.to_degrees()).collect();
        let ms: Vec<f64> = t.iter().map(|v| v * 1e3).collect();
        let kinds =
            |d: Dataset| -> Vec<String> { unit_slips(&d).into_iter().map(|s| s.column).collect() };
        assert_eq!(kinds(dataset(t.clone(), mm, th.clone())), ["stretch_m"]);
        assert_eq!(kinds(dataset(t.clone(), r.clone(), deg)), ["angle_rad"]);
        assert_eq!(kinds(dataset(ms, r, th)), ["time_s"]);
    }
}
