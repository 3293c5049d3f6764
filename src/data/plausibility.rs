//! Plausibility of a dataset that loads: the numbers parse, but do they
//! describe a spring pendulum a bench can hold? Every command loads through
//! here, so what `check` reports, `fit` and `investigate` report too: an
//! impossible value is an error (exit 2), a doubtful one a warning that travels
//! into the fit JSON and the report.
//!
//! The limits are physical, not tuned to a dataset: a coil spring is not
//! stretched beyond [`MAX_STRETCH_PER_LENGTH`] times its own length, a record
//! must sample its fastest mode at least twice per period (Nyquist), a
//! simulated record may span at most [`MAX_PERIODS`] periods of its fastest
//! mode (the integrator's work grows with it).

use super::error::DataError;
use super::toml_lines::TomlTexts;
use super::types::{Dataset, Run};
use super::Channel;
use std::f64::consts::{PI, TAU};
use std::path::PathBuf;

/// Largest spring stretch as a multiple of the unstretched length: beyond it a
/// coil spring is permanently deformed (extension springs are rated for well
/// under this; a value past it is a unit slip: mm or cm written as m).
pub const MAX_STRETCH_PER_LENGTH: f64 = 10.0;

/// Largest stretch [m] accepted when the unstretched length is not given.
pub const MAX_STRETCH_M: f64 = 10.0;

/// Longest record, in periods of the fastest mode, that is simulated: the
/// integrator takes tens of steps per period, so this bounds its work
/// (1e5 periods of a 1.5 Hz bounce are 18 hours).
pub const MAX_PERIODS: f64 = 1e5;

/// Longest record [s] when no period is known (11.6 days).
pub const MAX_DURATION_S: f64 = 1e6;

/// A channel whose spread is below this multiple of its noise floor shows no
/// motion (white noise has a ratio of 1; a mode sampled 5 times per period ~1.8).
pub const MOTION_TO_NOISE: f64 = 1.5;

/// What the checks found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Findings {
    /// Impossible values: the command stops with exit code 2.
    pub errors: Vec<DataError>,
    /// Doubtful values: reported with every result.
    pub warnings: Vec<String>,
}

/// What the rig file and the pull test say, as far as they are given.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RigContext {
    /// Bob mass m [kg].
    pub mass_kg: Option<f64>,
    /// Unstretched length l [m].
    pub length_m: Option<f64>,
    /// Gravity g [m/s^2].
    pub gravity_m_s2: Option<f64>,
    /// Spring constant k [N/m] from `[nominal]` or a line through the pull test.
    pub k_n_per_m: Option<f64>,
    /// Pre-tension Ft [N] from the same source (0 when unknown).
    pub pretension_n: f64,
    /// Where k came from, for messages.
    pub k_source: &'static str,
}

impl RigContext {
    /// The context of a loaded dataset.
    pub fn of(ds: &Dataset) -> Self {
        let mut ctx = RigContext {
            mass_kg: ds.rig.mass_kg,
            length_m: ds.rig.unstretched_length_m,
            gravity_m_s2: ds.rig.gravity_m_s2,
            ..RigContext::default()
        };
        if let Some(k) = ds.nominal.k_n_per_m.filter(|k| *k > 0.0) {
            ctx.k_n_per_m = Some(k);
            ctx.pretension_n = ds.nominal.pretension_n.unwrap_or(0.0);
            ctx.k_source = "rig.toml [nominal] k_N_per_m";
        } else if let Some((ft, k)) = ds.pull_test.as_ref().and_then(|p| {
            line_fit(
                &p.iter().map(|q| q.extension_m).collect::<Vec<_>>(),
                &p.iter().map(|q| q.force_n).collect::<Vec<_>>(),
            )
        }) {
            if k > 0.0 {
                ctx.k_n_per_m = Some(k);
                ctx.pretension_n = ft.max(0.0);
                ctx.k_source = "a line through pull-test.csv";
            }
        }
        ctx
    }

    /// Static stretch (m g - Ft)/k [m], when m, g and k are known.
    pub fn static_stretch_m(&self) -> Option<f64> {
        Some((self.mass_kg? * self.gravity_m_s2? - self.pretension_n) / self.k_n_per_m?)
    }

    /// Largest stretch the spring allows [m].
    pub fn max_stretch_m(&self) -> f64 {
        self.length_m
            .map_or(MAX_STRETCH_M, |l| MAX_STRETCH_PER_LENGTH * l)
    }

    /// Swing period 2 pi sqrt((l + rs)/g) [s], when l and g are known.
    pub fn swing_period_s(&self) -> Option<f64> {
        let rs = self.static_stretch_m().unwrap_or(0.0).max(0.0);
        let (l, g) = (self.length_m?, self.gravity_m_s2?);
        (l > 0.0 && g > 0.0).then(|| TAU * ((l + rs) / g).sqrt())
    }

    /// Bounce period 2 pi sqrt(m/k) [s], when m and k are known.
    pub fn bounce_period_s(&self) -> Option<f64> {
        let (m, k) = (self.mass_kg?, self.k_n_per_m?);
        (m > 0.0 && k > 0.0).then(|| TAU * (m / k).sqrt())
    }

    /// The shortest period known [s] and its mode's name.
    pub fn fastest_period(&self) -> Option<(f64, &'static str)> {
        match (self.bounce_period_s(), self.swing_period_s()) {
            (Some(b), Some(s)) if b <= s => Some((b, "bounce")),
            (_, Some(s)) => Some((s, "swing")),
            (Some(b), None) => Some((b, "bounce")),
            (None, None) => None,
        }
    }
}

/// Ordinary least-squares line y = a + b x (None when x does not vary).
fn line_fit(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return None;
    }
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|v| (v - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    (sxx > 0.0).then(|| (my - sxy / sxx * mx, sxy / sxx))
}

fn rig_error(ds: &Dataset, texts: &TomlTexts, key: &str, message: String) -> DataError {
    let path = ds.root.join("rig.toml");
    DataError {
        line: texts.line(&path, "rig", key),
        file: path,
        column: Some(format!("rig.{key}")),
        message,
    }
}

/// Every check of a loaded dataset.
pub fn check_dataset(ds: &Dataset, texts: &TomlTexts) -> Findings {
    let mut f = Findings::default();
    let ctx = RigContext::of(ds);
    let rig_path = ds.root.join("rig.toml");
    let warn_range = |f: &mut Findings, key: &str, v: Option<f64>, lo: f64, hi: f64, unit: &str| {
        if let Some(x) = v.filter(|x| *x < lo || *x > hi) {
            f.warnings.push(format!(
                "{}: rig.{key} = {x} {unit} is outside [{lo}, {hi}] {unit}, the range of a bench spring pendulum (a unit slip?)",
                rig_path.display()
            ));
        }
    };
    warn_range(&mut f, "mass_kg", ds.rig.mass_kg, 1e-3, 50.0, "kg");
    warn_range(
        &mut f,
        "spring_mass_kg",
        ds.rig.spring_mass_kg,
        0.0,
        50.0,
        "kg",
    );
    warn_range(
        &mut f,
        "unstretched_length_m",
        ds.rig.unstretched_length_m,
        1e-3,
        5.0,
        "m",
    );
    warn_range(
        &mut f,
        "gravity_m_s2",
        ds.rig.gravity_m_s2,
        9.7,
        9.9,
        "m/s^2",
    );
    if let (Some(m), Some(ms)) = (ds.rig.mass_kg, ds.rig.spring_mass_kg) {
        if ms > m {
            f.warnings.push(format!(
                "{}: the spring ({ms} kg) is heavier than the bob ({m} kg): spring_mass_kg and mass_kg swapped?",
                rig_path.display()
            ));
        }
    }

    let limit = ctx.max_stretch_m();
    let limit_why = match ctx.length_m {
        Some(l) => format!("{MAX_STRETCH_PER_LENGTH} times the unstretched length {l} m"),
        None => format!("{MAX_STRETCH_M} m (no unstretched_length_m given)"),
    };
    if let Some(points) = &ds.pull_test {
        let path = ds.root.join("pull-test.csv");
        if let Some(p) = points.iter().find(|p| p.extension_m > limit) {
            f.errors.push(DataError::at(
                &path,
                p.line,
                Some("extension_m"),
                format!(
                    "extension {} m is more than {limit_why}: a coil spring is not stretched that far (extension in mm, or the force and extension columns swapped?)",
                    p.extension_m
                ),
            ));
        }
    }
    if let Some(rs) = ctx.static_stretch_m() {
        if rs > limit {
            f.errors.push(rig_error(
                ds,
                texts,
                "mass_kg",
                format!(
                    "the static stretch (m g - Ft)/k = {rs:.4} m (m = {} kg, k = {:.4} N/m from {}) is more than {limit_why}: the spring cannot hold this bob (mass in grams?)",
                    ctx.mass_kg.unwrap_or(f64::NAN),
                    ctx.k_n_per_m.unwrap_or(f64::NAN),
                    ctx.k_source
                ),
            ));
        }
    }
    check_weight(ds, texts, &ctx, &mut f);
    for run in &ds.runs {
        let found = check_run(run, &ctx, texts);
        f.errors.extend(found.errors);
        f.warnings.extend(found.warnings);
    }
    f
}

/// The bob must open the spring's coils: its weight m g above the
/// pre-tension Ft, so the static stretch (m g - Ft)/k is positive, for the
/// rig's `[nominal]` values and for the line through the pull test each. A
/// pull test in grams (forces ~100 times the newtons) puts its Ft far above
/// the weight, or its k far from the nominal one.
fn check_weight(ds: &Dataset, texts: &TomlTexts, ctx: &RigContext, f: &mut Findings) {
    let (Some(m), Some(g)) = (ctx.mass_kg, ctx.gravity_m_s2) else {
        return;
    };
    let weight = m * g;
    let rig_path = ds.root.join("rig.toml");
    if let (Some(k), Some(ft)) = (ds.nominal.k_n_per_m, ds.nominal.pretension_n) {
        if k > 0.0 && ft >= weight {
            f.errors.push(DataError {
                line: texts.line(&rig_path, "nominal", "pretension_N"),
                file: rig_path.clone(),
                column: Some("nominal.pretension_N".into()),
                message: format!(
                    "pre-tension Ft = {ft} N is not below the bob's weight m g = {weight:.4} N, so the static stretch (m g - Ft)/k = {:.4} m is not positive: the bob could not open the coils (Ft in the wrong unit, or the mass?)",
                    (weight - ft) / k
                ),
            });
        }
    }
    let Some(points) = &ds.pull_test else {
        return;
    };
    let Some((ft, k)) = line_fit(
        &points.iter().map(|q| q.extension_m).collect::<Vec<_>>(),
        &points.iter().map(|q| q.force_n).collect::<Vec<_>>(),
    ) else {
        return;
    };
    let path = ds.root.join("pull-test.csv");
    let largest = points.iter().map(|q| q.force_n.abs()).fold(0.0, f64::max);
    if k > 0.0 && ft >= weight {
        f.errors.push(DataError::at(
            &path,
            points.first().map_or(1, |q| q.line),
            Some("force_N"),
            format!(
                "the line through the pull test has pre-tension Ft = {ft:.4} N, not below the bob's weight m g = {weight:.4} N (its largest force is {largest:.4} N, {:.0} times the weight): forces in grams or another unit? force_N must be in newtons",
                largest / weight
            ),
        ));
    } else if let Some(nominal) = ds.nominal.k_n_per_m.filter(|n| *n > 0.0) {
        if k > 0.0 && !(0.1..=10.0).contains(&(k / nominal)) {
            f.warnings.push(format!(
                "{}: the line through the pull test has k = {k:.4} N/m, {:.3} times the nominal k_N_per_m = {nominal} N/m of rig.toml: forces or extensions in another unit (grams, mm)?",
                path.display(),
                k / nominal
            ));
        }
    }
}

/// The TOML beside a run's CSV (for messages about its `[initial]` table).
fn meta_path(run: &Run) -> PathBuf {
    run.path.with_extension("toml")
}

/// Checks of one run against what the rig allows.
pub fn check_run(run: &Run, ctx: &RigContext, texts: &TomlTexts) -> Findings {
    let mut f = Findings::default();
    let path = &run.path;
    let line = |k: usize| run.lines.get(k).copied().unwrap_or(0);
    let t = &run.time_s;
    let n = t.len();
    if n < 2 {
        return f;
    }

    // Time stamps.
    if t[0].abs() >= MAX_DURATION_S {
        f.errors.push(DataError::at(
            path,
            line(0),
            Some("time_s"),
            format!(
                "the first time stamp is {} s: epoch time? write seconds from the start of the run (subtract the first stamp)",
                t[0]
            ),
        ));
        return f;
    }
    let median_dt = run.median_interval_s();
    let duration = t[n - 1] - t[0];
    let fastest = ctx.fastest_period();
    let max_duration = fastest.map_or(MAX_DURATION_S, |(p, _)| MAX_PERIODS * p);
    if duration > max_duration {
        f.errors.push(DataError::at(
            path,
            line(n - 1),
            Some("time_s"),
            format!(
                "the record spans {duration:.6e} s, more than {max_duration:.3e} s{}: a corrupt time stamp, or time in ms labelled s?",
                fastest.map_or(String::new(), |(p, mode)| format!(
                    " ({MAX_PERIODS:.0e} periods of the {p:.3} s {mode})"
                ))
            ),
        ));
        return f;
    }
    // One interval far beyond the rest: a corrupt stamp, not a pause.
    let gap_limit = (1000.0 * median_dt).max(10.0 * fastest.map_or(1.0, |(p, _)| p.max(1.0)));
    if let Some(k) = (1..n).find(|&k| t[k] - t[k - 1] > gap_limit) {
        f.errors.push(DataError::at(
            path,
            line(k),
            Some("time_s"),
            format!(
                "time jumps from {} s to {} s (line {}), {:.3e} times the median interval {median_dt} s: a corrupt time stamp?",
                t[k - 1],
                t[k],
                line(k - 1),
                (t[k] - t[k - 1]) / median_dt
            ),
        ));
    }
    if let Some((period, mode)) = fastest {
        if median_dt > period / 2.0 {
            f.errors.push(DataError::file(
                path,
                format!(
                    "the median sample interval {median_dt} s is longer than half the {mode} period {period:.3} s: the record cannot resolve the motion (Nyquist; time in ms labelled s? the values look like milliseconds)"
                ),
            ));
        } else if median_dt > period / 5.0 {
            f.warnings.push(format!(
                "{}: only {:.1} samples per {mode} period ({period:.3} s at a median interval of {median_dt} s): the motion is barely resolved",
                path.display(),
                period / median_dt
            ));
        }
    } else if median_dt > 1.0 {
        f.warnings.push(format!(
            "{}: the median sample interval is {median_dt} s: a pendulum record samples many times a second (time in ms labelled s?)",
            path.display()
        ));
    }

    // Stretch.
    let limit = ctx.max_stretch_m();
    if let Some(r) = &run.stretch_m {
        let negative = r.iter().filter(|v| **v < 0.0).count();
        if let Some(k) = r.iter().position(|v| v.abs() > limit) {
            f.errors.push(DataError::at(
                path,
                line(k),
                Some(Channel::Stretch.as_str()),
                format!(
                    "stretch {} m is beyond the {limit} m the spring allows{}: stretch in cm or mm labelled m? (the values look like centimetres or millimetres written as metres)",
                    r[k],
                    ctx.length_m
                        .map_or(String::new(), |l| format!(" ({MAX_STRETCH_PER_LENGTH} x l = {l} m)"))
                ),
            ));
        } else if 2 * negative > r.len() {
            // Drop-outs may read anything; most of a record cannot be negative.
            f.errors.push(DataError::file(
                path,
                format!(
                    "column 'stretch_m' is negative throughout ({negative} of {} samples, median {:.4} m): the total spring stretch r of an extension spring is never negative (sign or offset of the stretch calibration?)",
                    r.len(),
                    crate::signal::median(r)
                ),
            ));
        } else if let Some(rs) = ctx.static_stretch_m().filter(|rs| *rs > 0.0) {
            let med = crate::signal::median(r);
            if med > 3.0 * rs || med < rs / 3.0 {
                f.warnings.push(format!(
                    "{}: column 'stretch_m' has median {med:.4} m but the rig's static stretch (m g - Ft)/k is {rs:.4} m (k from {}): a unit slip, an offset, or a wrong mass?",
                    path.display(),
                    ctx.k_source
                ));
            }
        }
    }
    if let Some(a) = &run.angle_rad {
        let (k, max) = a.iter().enumerate().fold((0, 0.0_f64), |(kk, m), (i, v)| {
            if v.abs() > m {
                (i, v.abs())
            } else {
                (kk, m)
            }
        });
        if max > TAU {
            f.errors.push(DataError::at(
                path,
                line(k),
                Some(Channel::Angle.as_str()),
                format!(
                    "angle {} rad is beyond a full turn: the values look like degrees",
                    a[k]
                ),
            ));
        } else if max > PI {
            f.warnings.push(format!(
                "{}:{}: column 'angle_rad' reaches {max:.3}, beyond pi: the values look like degrees (or the pendulum went over the top)",
                path.display(),
                line(k)
            ));
        }
    }

    // The declared initial state against the record and the rig.
    let init = &run.meta.initial;
    let mp = meta_path(run);
    let init_error = |key: &str, message: String| DataError {
        line: texts.line(&mp, "initial", key),
        file: mp.clone(),
        column: Some(format!("initial.{key}")),
        message,
    };
    if let Some(r0) = init.r {
        if r0 < 0.0 || r0 > limit {
            f.errors.push(init_error(
                "r",
                format!("r = {r0} m is outside [0, {limit}] m, what the spring allows"),
            ));
        } else if let Some((lo, hi)) = run.stretch_m.as_deref().map(span_around) {
            if r0 < lo || r0 > hi {
                f.errors.push(init_error(
                    "r",
                    format!(
                        "r = {r0} m is far from the recorded stretch (which starts at {:.4} m and stays within [{:.4}, {:.4}] m)",
                        run.stretch_m.as_ref().map_or(f64::NAN, |r| r[0]),
                        lo,
                        hi
                    ),
                ));
            }
        }
    }
    if let Some(th0) = init.theta {
        if th0.abs() > PI {
            f.errors.push(init_error(
                "theta",
                format!("theta = {th0} rad is beyond +-pi (degrees?)"),
            ));
        } else if let Some((lo, hi)) = run.angle_rad.as_deref().map(span_around) {
            if th0 < lo || th0 > hi {
                f.errors.push(init_error(
                    "theta",
                    format!(
                        "theta = {th0} rad is far from the recorded angle (which starts at {:.4} rad and stays within [{lo:.4}, {hi:.4}] rad)",
                        run.angle_rad.as_ref().map_or(f64::NAN, |a| a[0])
                    ),
                ));
            }
        }
    }

    information_findings(run, &mut f);
    rates_beyond_the_record(run, &init_error, &mut f);
    f
}

/// What a run's channels can tell: a run whose every channel is noise says
/// nothing about the dynamics; a channel on a grid cannot show noise below
/// its rounding.
fn information_findings(run: &Run, f: &mut Findings) {
    let path = &run.path;
    if let Some(why) = no_motion(run) {
        f.warnings.push(format!("{}: {why}", path.display()));
    }
    for name in run.channels() {
        if let Some(why) = run
            .channel(name)
            .and_then(|v| rounding_above_noise(name, v))
        {
            f.warnings.push(format!("{}: {why}", path.display()));
        }
    }
}

/// A declared initial rate (`r_dot`, `theta_dot`) far beyond any rate the
/// record shows: more than [`RATE_MARGIN`] times the 99th percentile of the
/// changes between neighbouring samples per sample interval (noise only
/// widens that bound).
/// Such a start makes a motion the record does not have (a fit from it
/// integrates a blow-up instead of the run).
fn rates_beyond_the_record(
    run: &Run,
    init_error: &dyn Fn(&str, String) -> DataError,
    f: &mut Findings,
) {
    let dt = run.median_interval_s();
    if !(dt.is_finite() && dt > 0.0) {
        return;
    }
    let init = &run.meta.initial;
    for (key, declared, channel, unit) in [
        ("r_dot", init.r_dot, run.stretch_m.as_deref(), "m/s"),
        (
            "theta_dot",
            init.theta_dot,
            run.angle_rad.as_deref(),
            "rad/s",
        ),
    ] {
        let (Some(v0), Some(values)) = (declared, channel) else {
            continue;
        };
        // The 99th percentile of the changes: a drop-out's jump is no rate.
        let mut changes: Vec<f64> = values.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
        if changes.is_empty() {
            continue;
        }
        let k = (changes.len() * 99 / 100).min(changes.len() - 1);
        let fastest = *changes.select_nth_unstable_by(k, f64::total_cmp).1 / dt;
        if v0.is_finite() && v0.abs() > RATE_MARGIN * fastest.max(RATE_FLOOR) {
            f.errors.push(init_error(
                key,
                format!(
                    "{key} = {v0} {unit} is beyond any rate the record shows (its samples change at up to {fastest:.3} {unit}): the run would start moving {:.0} times faster than it does",
                    v0.abs() / fastest.max(RATE_FLOOR)
                ),
            ));
        }
    }
}

/// How many times the record's fastest sample-to-sample rate a declared
/// initial rate may reach.
const RATE_MARGIN: f64 = 3.0;
/// A rate every record allows (m/s or rad/s), so a record at rest may still
/// declare a small start.
const RATE_FLOOR: f64 = 0.05;

/// A channel on a grid whose rounding (`step / sqrt(12)`) exceeds the noise
/// its third differences show: the sentence `check` and the fit's warnings
/// carry (the fit takes that rounding as the channel's noise floor).
pub fn rounding_above_noise(name: Channel, values: &[f64]) -> Option<String> {
    use crate::numfmt::fmt_sig;
    let step = crate::signal::grid::grid_step(values)?;
    let floor = crate::signal::grid::rounding_sd(step);
    let estimated = crate::signal::noise_floor(&[], values);
    if estimated.is_some_and(|e| e >= floor) {
        return None;
    }
    let unit = name.unit();
    Some(format!(
        "{name} sits on a grid of {} {unit} (values rounded to that step, a quantised reading): its noise floor is at least step/sqrt(12) = {} {unit}, {}; fit weights it so",
        fmt_sig(step, 3),
        fmt_sig(floor, 3),
        match estimated {
            Some(e) => format!("above the {} {unit} its differences show", fmt_sig(e, 3)),
            None => "where its differences show none".into(),
        }
    ))
}

/// The recorded range widened by its own span on each side (at least 1e-3).
fn span_around(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let w = (hi - lo).max(1e-3);
    (lo - w, hi + w)
}

/// Spread of a channel against its noise floor: `(rms about the mean, floor)`.
/// The floor is [`crate::signal::noise_floor`], or one quantisation step when
/// most third differences are zero (a quantised, nearly constant channel).
pub fn motion_and_noise(values: &[f64]) -> (f64, f64) {
    let n = values.len().max(1) as f64;
    let mean = values.iter().sum::<f64>() / n;
    let rms = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    let floor = crate::signal::noise_floor(&[], values).unwrap_or_else(|| {
        values
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .filter(|d| *d > 0.0)
            .fold(f64::INFINITY, f64::min)
    });
    (rms, if floor.is_finite() { floor } else { 0.0 })
}

/// Why a run shows no motion above its noise on any channel, or `None` when it moves.
pub fn no_motion(run: &Run) -> Option<String> {
    let mut parts = vec![];
    for name in [Channel::Stretch, Channel::Angle, Channel::ThetaDot] {
        let Some(v) = run.channel(name) else { continue };
        let unit = name.unit();
        let (rms, floor) = motion_and_noise(v);
        if rms > MOTION_TO_NOISE * floor && rms > 0.0 {
            return None;
        }
        parts.push(format!("{name} spreads {rms:.3e} {unit} about its mean against a noise floor of {floor:.3e} {unit}"));
    }
    (!parts.is_empty()).then(|| {
        format!(
            "no motion above the noise on any channel ({}): the record carries no information about the dynamics",
            parts.join("; ")
        )
    })
}
