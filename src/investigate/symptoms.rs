//! What a model's residuals say it is missing, typed: the climb matches
//! relaxations to these, and the conclusion names their physical effects.

use crate::adequacy::diagnose::{Diagnosis, Finding};
use crate::data::Channel;
use crate::data::Coordinate;
use serde::Serialize;

/// A physical effect a misfit points to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PhysicalEffect {
    /// The bounce loses energy the model does not (radial or air damping).
    MissingBounceDamping,
    /// The swing loses energy the model does not (pivot or air damping).
    MissingSwingDamping,
    /// The model damps the bounce more than the rig does.
    ExcessBounceDamping,
    /// The model damps the swing more than the rig does.
    ExcessSwingDamping,
    /// The swing loses a constant amplitude per cycle (dry friction at the pivot).
    DryPivotFriction,
    /// The bounce frequency differs (stiffness, moving mass, spring nonlinearity).
    BounceFrequency,
    /// The swing frequency differs (effective length, bob inertia).
    SwingFrequency,
    /// The bounce-swing energy-exchange period differs (detuning from 2:1).
    ExchangePeriod,
    /// A sensor reports late.
    SensorLatency,
    /// The decay rate grows with amplitude faster than the model's (quadratic air drag).
    AmplitudeDependentDamping,
    /// A residual line near the bob's own pendulum frequency: the bob swings on its hook.
    BobSwingsOnHook,
}

impl PhysicalEffect {
    /// In words, for a conclusion.
    pub fn words(self) -> &'static str {
        match self {
            PhysicalEffect::MissingBounceDamping => "energy loss of the bounce the model lacks (radial or air damping)",
            PhysicalEffect::MissingSwingDamping => "energy loss of the swing the model lacks (pivot or air damping)",
            PhysicalEffect::ExcessBounceDamping => "less bounce damping than the model has",
            PhysicalEffect::ExcessSwingDamping => "less swing damping than the model has",
            PhysicalEffect::DryPivotFriction => "dry (Coulomb) friction at the pivot",
            PhysicalEffect::BounceFrequency => {
                "a different bounce frequency (stiffness, moving spring mass or a nonlinear spring)"
            }
            PhysicalEffect::SwingFrequency => {
                "a different swing frequency (effective pendulum length or the bob's own rotational inertia)"
            }
            PhysicalEffect::ExchangePeriod => "a different bounce-swing energy-exchange period (detuning)",
            PhysicalEffect::SensorLatency => "a sensor that reports late",
            PhysicalEffect::AmplitudeDependentDamping => {
                "damping that grows with amplitude (quadratic air drag on the bob)"
            }
            PhysicalEffect::BobSwingsOnHook => {
                "a mode of the bob's own (the bob swings on its hook)"
            }
        }
    }
}

/// One symptom of a model's misfit on one run.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Symptom {
    /// A residual diagnosis of [`crate::adequacy::diagnose`].
    Diagnosed {
        /// Run.
        run: String,
        /// The typed diagnosis.
        diagnosis: Diagnosis,
    },
    /// The stretch residual follows the predicted stretch rate: the sensor lags.
    SensorLag {
        /// Run.
        run: String,
        /// Channel name.
        channel: Channel,
        /// Delay the residual shows [s] (a lower bound: the fit's phase absorbs part).
        at_least_s: f64,
        /// Correlation of the residual with the predicted rate.
        correlation: f64,
    },
    /// The residual holds a spectral line near the bob's own pendulum
    /// frequency on its hook, which no mode of the model makes.
    BobSwing {
        /// Run.
        run: String,
        /// Channel name.
        channel: Channel,
        /// The residual line [Hz].
        line_hz: f64,
        /// Its amplitude over the residual spectrum's median (its noise level).
        ratio_to_median: f64,
        /// The bob's own pendulum frequency estimated from its declared size [Hz].
        expected_hz: f64,
    },
}

impl Symptom {
    /// The symptom in a sentence (prefixed by its run).
    pub fn sentence(&self) -> String {
        match self {
            Symptom::Diagnosed { run, diagnosis } => format!("{run}: {}", diagnosis.sentence),
            Symptom::SensorLag {
                run,
                at_least_s,
                correlation,
                ..
            } => format!(
                "{run}: the stretch residual follows the predicted stretch rate (correlation {correlation:.2}): \
                 the ultrasonic reading lags, by at least {:.1} ms (the fit shifts its phase to absorb \
                 part of a delay; only the rest shows in the residual), so the sensors do not report instantly",
                at_least_s * 1e3
            ),
            Symptom::BobSwing {
                run,
                channel,
                line_hz,
                ratio_to_median,
                expected_hz,
            } => format!(
                "{run}: the {channel} residual holds a line at {line_hz:.2} Hz ({ratio_to_median:.0} times its \
                 spectrum's median) that no mode of the model makes, near the bob's own pendulum \
                 frequency on a hook ({expected_hz:.2} Hz from its declared size): the bob swings on its hook"
            ),
        }
    }

    /// The physical effect it points to.
    pub fn effect(&self) -> PhysicalEffect {
        match self {
            Symptom::SensorLag { .. } => PhysicalEffect::SensorLatency,
            Symptom::BobSwing { .. } => PhysicalEffect::BobSwingsOnHook,
            Symptom::Diagnosed { diagnosis, .. } => {
                let bounce = diagnosis.channel == Coordinate::Stretch;
                match diagnosis.finding {
                    Finding::MissingDamping { .. } if bounce => {
                        PhysicalEffect::MissingBounceDamping
                    }
                    Finding::MissingDamping { .. } => PhysicalEffect::MissingSwingDamping,
                    Finding::ExcessDamping { .. } if bounce => PhysicalEffect::ExcessBounceDamping,
                    Finding::ExcessDamping { .. } => PhysicalEffect::ExcessSwingDamping,
                    Finding::ConstantStep { .. } => PhysicalEffect::DryPivotFriction,
                    Finding::FrequencyOffset { .. } if bounce => PhysicalEffect::BounceFrequency,
                    Finding::FrequencyOffset { .. } => PhysicalEffect::SwingFrequency,
                    Finding::ExchangePeriodOffset { .. } => PhysicalEffect::ExchangePeriod,
                    Finding::AmplitudeDependentDamping { .. } => {
                        PhysicalEffect::AmplitudeDependentDamping
                    }
                }
            }
        }
    }
}

/// The distinct effects of a list of symptoms, in a fixed order.
pub fn effects(symptoms: &[Symptom]) -> Vec<PhysicalEffect> {
    let mut e: Vec<PhysicalEffect> = symptoms.iter().map(Symptom::effect).collect();
    e.sort();
    e.dedup();
    e
}

/// The bob's own pendulum frequency on a hook [Hz], `sqrt(m g d / (I + m d^2))
/// / 2 pi`, estimated from its declared size: the centre half its size below
/// the hook, the radius of gyration a quarter of it (a compact bob), so
/// `sqrt(g d / (d^2 + rho^2))` with `d = size/2`, `rho = size/4`.
pub fn bob_pendulum_hz(size_m: f64, g: f64) -> f64 {
    let (d, rho) = (size_m / 2.0, size_m / 4.0);
    (g * d / (d * d + rho * rho)).sqrt() / std::f64::consts::TAU
}

/// The band a bob's line on its hook falls in [Hz]: from the free bob with the
/// centre at the bob's far end and the largest radius of gyration (half its
/// size), `sqrt(g / (1.25 size))`, up to three times the estimate of
/// [`bob_pendulum_hz`] (coupled to the spring's end, whose inertia is finite,
/// the bob's mode lies above its free frequency).
pub fn bob_line_band_hz(size_m: f64, g: f64) -> (f64, f64) {
    let low = (g / (1.25 * size_m)).sqrt() / std::f64::consts::TAU;
    (low, 3.0 * bob_pendulum_hz(size_m, g))
}

/// The strongest residual line in the bob's band that sits at none of the
/// model's own frequencies (bounce, swing, their doubles, sum and difference):
/// `(line, ratio to the spectrum's median)`. The line must stand above the
/// noise as [`crate::adequacy::spectrum::PeakOptions`]'s default (5 times the
/// median, a chance of 3e-8 per bin for white noise).
pub fn bob_line(
    t: &[f64],
    residual: &[f64],
    band_hz: (f64, f64),
    model_hz: (f64, f64),
) -> Option<(f64, f64)> {
    use crate::adequacy::spectrum::{
        residual_spectrum, spring_pendulum_frequencies, FrequencyTolerance, PeakOptions,
        SpectrumOptions,
    };
    let model = spring_pendulum_frequencies(model_hz.0, model_hz.1);
    let peaks = PeakOptions {
        max_peaks: 8,
        min_frequency_hz: band_hz.0,
        max_frequency_hz: Some(band_hz.1),
        ..PeakOptions::default()
    };
    let spectrum = residual_spectrum(
        t,
        residual,
        &model,
        &SpectrumOptions::default(),
        &peaks,
        &FrequencyTolerance::default(),
    )
    .ok()?;
    spectrum
        .peaks
        .iter()
        .find(|p| !spectrum.flags.iter().any(|f| f.peak == **p))
        .map(|p| (p.frequency_hz, p.ratio_to_median))
}
