//! The truth behind a synthetic dataset: the model and parameter vector of
//! each kind of recipe, and the converter of a recorded sensor.

use super::files::normal;
use super::recipe::{Recipe, SensorRecipe};
use crate::data::{LinearSensor, SensorUnit};
use crate::model::SpringPendulum;
use rand_distr::Normal;

/// The model behind the data: MODEL.md's truth with a cubic (stiffening) spring.
pub fn truth_model() -> SpringPendulum {
    SpringPendulum::from_name("truth+spring-cubic").expect("a known model")
}

/// The truth parameter vector in [`truth_model`]'s order:
/// `k, Ft, c_r, c_theta, tau_c, k3, m, m_s, l, g`.
pub fn truth_parameters(r: &Recipe) -> Vec<f64> {
    let t = &r.truth;
    vec![
        t.k_N_per_m,
        t.pretension_N,
        t.c_r_N_s_per_m,
        t.c_theta_N_m_s_per_rad,
        t.tau_c_N_m,
        t.k3_N_per_m3,
        r.rig.mass_kg,
        r.rig.spring_mass_kg,
        r.rig.unstretched_length_m,
        r.rig.gravity_m_s2,
    ]
}

fn unit_of(s: &str) -> SensorUnit {
    match s {
        "deg" => SensorUnit::Deg,
        "rad" => SensorUnit::Rad,
        "mm" => SensorUnit::Mm,
        _ => SensorUnit::M,
    }
}

/// One sensor with its converter: calibration, ADC, noise.
pub(super) struct Channel {
    pub(super) lin: LinearSensor,
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) lsb: f64,
    pub(super) max_code: f64,
    pub(super) noise_v: Normal<f64>,
    pub(super) latency: f64,
}

impl Channel {
    pub(super) fn new(s: &SensorRecipe, bits: u32) -> Self {
        let lin = LinearSensor {
            gain: s.gain,
            offset: s.offset,
            unit: unit_of(&s.unit),
        };
        let max_code = f64::from((1u32 << bits) - 1);
        let [lo, hi] = s.adc_range_V;
        // Noise is specified in SI; the sensor makes it in volts.
        let noise_v = s.noise_sd_si / (s.gain.abs() * lin.unit.to_si());
        Self {
            lin,
            lo,
            hi,
            lsb: (hi - lo) / max_code,
            max_code,
            noise_v: normal(noise_v),
            latency: s.latency_s,
        }
    }
    /// The voltage an ideal sensor gives for an SI value.
    pub(super) fn volts(&self, si: f64) -> f64 {
        (si / self.lin.unit.to_si() - self.lin.offset) / self.lin.gain
    }
    /// The ADC's reading of a voltage: nearest code, clipped to the range.
    pub(super) fn quantise(&self, v: f64) -> f64 {
        let code = ((v - self.lo) / self.lsb).round().clamp(0.0, self.max_code);
        self.lo + code * self.lsb
    }
}

/// The sensors of a recipe with si or volts runs (validation makes sure it has them).
pub(super) fn sensors(r: &Recipe) -> &super::recipe::SensorsRecipe {
    r.sensors
        .as_ref()
        .expect("validated: sensor runs come with [sensors]")
}

/// The model behind camera datasets: every switch of the hierarchy on (the
/// bob fixed to the spring, or on its hook with the recipe's `[hinged_bob]`).
pub fn camera_truth_model(r: &Recipe) -> SpringPendulum {
    let name = if r.hinged_bob.is_some() {
        "truth+spring-cubic+hinged-bob+air-drag"
    } else {
        "truth+spring-cubic+extended-bob+air-drag"
    };
    SpringPendulum::from_name(name).expect("a known model")
}

/// The truth parameter vector in [`camera_truth_model`]'s order:
/// `k, Ft, c_r, c_theta, tau_c, k3, c_d, d_cm, I_cm, m, m_s, l, g`, or with
/// the hinge `c_h, d_h, I_h` in place of `d_cm, I_cm`.
pub fn camera_truth_parameters(r: &Recipe) -> Vec<f64> {
    let t = &r.truth;
    let mut p = vec![
        t.k_N_per_m,
        t.pretension_N,
        t.c_r_N_s_per_m,
        t.c_theta_N_m_s_per_rad,
        t.tau_c_N_m,
        t.k3_N_per_m3,
        t.c_d_N_s2_per_m2,
    ];
    match &r.hinged_bob {
        Some(h) => p.extend([h.c_h_N_m_s_per_rad, h.d_h_m, h.I_h_kg_m2]),
        None => p.extend([t.d_cm_m, t.I_cm_kg_m2]),
    }
    p.extend([
        r.rig.mass_kg,
        r.rig.spring_mass_kg,
        r.rig.unstretched_length_m,
        r.rig.gravity_m_s2,
    ]);
    p
}
