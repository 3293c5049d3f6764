//! The relaxations of the hierarchy (one simplifying assumption each) and the
//! model they build up, with the symptoms each relaxation answers.

use super::*;

/// A relaxation of one simplifying assumption.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
pub enum Relaxation {
    /// A model switch.
    Switch(Feature),
    /// The stretch sensor reports late (latency estimated).
    StretchLatency,
}

impl Relaxation {
    /// Every relaxation the loop may try, in the order of the documents' list.
    pub const ALL: [Relaxation; 8] = [
        Relaxation::Switch(Feature::SpringMass),
        Relaxation::Switch(Feature::RadialDamping),
        Relaxation::Switch(Feature::SpringCubic),
        Relaxation::Switch(Feature::PivotViscous),
        Relaxation::Switch(Feature::PivotCoulomb),
        Relaxation::Switch(Feature::ExtendedBob),
        Relaxation::Switch(Feature::AirDrag),
        Relaxation::StretchLatency,
    ];

    /// The relaxations worth trying on a dataset: [`Relaxation::ALL`], and
    /// for camera-tracked runs (a real bob filmed swinging through air) the
    /// real-rig switches of MODEL.md, [`Feature::REAL_RIG`]; the stretch
    /// latency only where a run has a stretch channel; the hinged bob where
    /// rig.toml declares the bob's size (`[bob] size_m`, which bounds d_h and
    /// I_h) and that it hangs on a hook (`[bob] mount = "hook"`; a bob
    /// declared `"rigid"`, or not declared, is never given a hinge).
    pub fn for_dataset(ds: &crate::data::Dataset) -> Vec<Relaxation> {
        let camera = ds.runs.iter().any(|r| r.is_camera());
        let stretch = ds.runs.iter().any(|r| r.stretch_m.is_some());
        let mut out: Vec<Relaxation> = Relaxation::ALL
            .into_iter()
            .filter(|r| stretch || *r != Relaxation::StretchLatency)
            .collect();
        // ALL already holds some real-rig switches: each is tried once (a
        // duplicate would be fitted twice and listed twice in the trail).
        if camera {
            for r in Feature::REAL_RIG.map(Relaxation::Switch) {
                if !out.contains(&r) {
                    out.push(r);
                }
            }
        }
        if ds.bob.size_m.is_some() && ds.bob.may_swing() {
            out.push(Relaxation::Switch(Feature::HingedBob));
        }
        out
    }

    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            Relaxation::Switch(f) => f.as_str(),
            Relaxation::StretchLatency => "stretch-latency",
        }
    }

    /// The assumption it relaxes, in the documents' words.
    pub fn assumption(self) -> &'static str {
        match self {
            Relaxation::Switch(f) => f.relaxes(),
            Relaxation::StretchLatency => "sensors report instantly",
        }
    }

    /// Whether relaxing it answers a symptom of the current model's misfit
    /// (the physics the symptom points to is what this relaxation adds).
    pub fn answers(self, symptom: &Symptom) -> bool {
        use PhysicalEffect as E;
        let effect = symptom.effect();
        match self {
            Relaxation::Switch(Feature::RadialDamping) => effect == E::MissingBounceDamping,
            Relaxation::Switch(Feature::PivotViscous) => effect == E::MissingSwingDamping,
            Relaxation::Switch(Feature::PivotCoulomb) => effect == E::DryPivotFriction,
            Relaxation::Switch(Feature::SpringMass) => {
                matches!(
                    effect,
                    E::BounceFrequency | E::SwingFrequency | E::ExchangePeriod
                )
            }
            Relaxation::Switch(Feature::SpringCubic) => {
                matches!(effect, E::BounceFrequency | E::ExchangePeriod)
            }
            // A bob of finite size swings as a compound pendulum.
            Relaxation::Switch(Feature::ExtendedBob) => effect == E::SwingFrequency,
            // Quadratic drag loses energy in both modes, faster at large amplitude.
            Relaxation::Switch(Feature::AirDrag) => {
                matches!(
                    effect,
                    E::MissingBounceDamping | E::MissingSwingDamping | E::AmplitudeDependentDamping
                )
            }
            Relaxation::StretchLatency => effect == E::SensorLatency,
            // The bob's own pendulum mode on its hook.
            Relaxation::Switch(Feature::HingedBob) => effect == E::BobSwingsOnHook,
        }
    }

    /// What relaxing it adds to the model.
    pub fn adds(self) -> &'static str {
        match self {
            Relaxation::Switch(Feature::SpringMass) => {
                "spring inertia: M = m + m_s/3 moves, mu = m + m_s/2 weighs"
            }
            Relaxation::Switch(Feature::RadialDamping) => "radial viscous force -c_r r'",
            Relaxation::Switch(Feature::PivotViscous) => "pivot viscous torque -c_theta theta'",
            Relaxation::Switch(Feature::PivotCoulomb) => "pivot Coulomb torque -tau_c sgn(theta')",
            Relaxation::Switch(Feature::SpringCubic) => "cubic spring force k3 r^3",
            Relaxation::Switch(Feature::ExtendedBob) => {
                "a bob of finite size: centre of mass d_cm beyond the spring's end, inertia I_cm"
            }
            Relaxation::Switch(Feature::AirDrag) => "quadratic air drag -c_d |v| v on the bob",
            Relaxation::StretchLatency => "a delay d of the ultrasonic stretch reading",
            Relaxation::Switch(Feature::HingedBob) => {
                "a bob swinging on its hook: its angle phi, centre d_h below the hinge, inertia I_h, hook friction c_h"
            }
        }
    }
}

/// A model of the hierarchy plus its measurement assumptions.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct ModelSpec {
    /// Model name (`design`, `truth+spring-cubic`, ...).
    pub model: String,
    /// Whether the stretch latency is estimated.
    pub stretch_latency: bool,
    /// Parameters of a relaxation held on the bound their fit ran onto (the
    /// data do not resolve them; the rest of the relaxation is what the data
    /// need): name and value.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub held: Vec<(String, f64)>,
}

impl ModelSpec {
    /// Name used in tables and file names.
    pub fn label(&self) -> String {
        let mut label = self.model.clone();
        if self.stretch_latency {
            label.push_str("+stretch-latency");
        }
        for (name, _) in &self.held {
            label.push_str(&format!("+{name}-held"));
        }
        label
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::adequacy::diagnose::{Diagnosis, Finding};
    use crate::data::Channel;

    fn diagnosed(channel: Coordinate, finding: Finding) -> Symptom {
        Symptom::Diagnosed {
            run: "r".into(),
            diagnosis: Diagnosis {
                channel,
                finding,
                sentence: String::new(),
            },
        }
    }

    #[test]
    fn relaxations_answer_the_symptoms_of_the_physics_they_add() {
        let missing = Finding::MissingDamping {
            measured_tau_s: 20.0,
            predicted_tau_s: None,
            rate_difference_per_s: 0.05,
        };
        let offset = Finding::FrequencyOffset {
            measured_hz: 0.76,
            predicted_hz: 0.75,
            relative_offset: 0.013,
        };
        let bounce_decay = diagnosed(Coordinate::Stretch, missing.clone());
        let swing_decay = diagnosed(Coordinate::Angle, missing);
        let swing_freq = diagnosed(Coordinate::Angle, offset.clone());
        let bounce_freq = diagnosed(Coordinate::Stretch, offset);
        let lag = Symptom::SensorLag {
            run: "r".into(),
            channel: Channel::Stretch,
            at_least_s: 0.002,
            correlation: -0.5,
        };
        let answers = |r: Relaxation| {
            [&bounce_decay, &swing_decay, &swing_freq, &bounce_freq, &lag].map(|s| r.answers(s))
        };
        use Feature::*;
        assert_eq!(
            answers(Relaxation::Switch(RadialDamping)),
            [true, false, false, false, false]
        );
        assert_eq!(
            answers(Relaxation::Switch(PivotViscous)),
            [false, true, false, false, false]
        );
        assert_eq!(
            answers(Relaxation::Switch(AirDrag)),
            [true, true, false, false, false]
        );
        assert_eq!(
            answers(Relaxation::Switch(ExtendedBob)),
            [false, false, true, false, false]
        );
        assert_eq!(
            answers(Relaxation::Switch(SpringCubic)),
            [false, false, false, true, false]
        );
        assert_eq!(
            answers(Relaxation::Switch(SpringMass)),
            [false, false, true, true, false]
        );
        assert_eq!(
            answers(Relaxation::StretchLatency),
            [false, false, false, false, true]
        );
        // An excess of damping is answered by no relaxation (it asks for less of a term).
        let excess = diagnosed(
            Coordinate::Stretch,
            Finding::ExcessDamping {
                measured_tau_s: Some(25.0),
                predicted_tau_s: 19.6,
                rate_difference_per_s: -0.01,
            },
        );
        assert!(Relaxation::ALL.iter().all(|r| !r.answers(&excess)));
    }
}
