//! The spring pendulum of MODEL.md: the design model plus independent switches.

use super::{Model, ModelError, ParamSpec};

/// Half-width of the Coulomb-friction regularisation `tau_c tanh(theta'/eps)` [rad/s].
///
/// MODEL.md allows a regularisation no wider than |theta'| < 1e-3 rad/s; with this
/// width the torque is at 99.93% of tau_c at 1e-3 rad/s. tanh keeps the friction
/// power `tau_c theta' tanh(theta'/eps)` non-negative, so it never adds energy, and
/// it is smooth, so the adaptive integrator passes a stop with small steps
/// instead of chattering.
pub const COULOMB_SMOOTHING_RAD_S: f64 = 2.5e-4;

/// An assumption of the design model that a switch relaxes.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, schemars::JsonSchema,
)]
pub enum Feature {
    /// Spring inertia: M = m + m_s/3, mu = m + m_s/2 (frees `m_s` as a used constant).
    SpringMass,
    /// Radial viscous force -c_r r'.
    RadialDamping,
    /// Pivot viscous torque -c_theta theta'.
    PivotViscous,
    /// Pivot Coulomb torque -tau_c sgn(theta').
    PivotCoulomb,
    /// Cubic spring law Ft + k r + k3 r^3 (beyond MODEL.md's truth model: relaxes
    /// the documents' "ideal (linear) spring").
    SpringCubic,
}

impl Feature {
    /// The switches of MODEL.md, in its order; all on is "truth".
    pub const MODEL_MD: [Feature; 4] = [
        Feature::SpringMass,
        Feature::RadialDamping,
        Feature::PivotViscous,
        Feature::PivotCoulomb,
    ];
    /// Every switch, MODEL.md's first.
    pub const ALL: [Feature; 5] = [
        Feature::SpringMass,
        Feature::RadialDamping,
        Feature::PivotViscous,
        Feature::PivotCoulomb,
        Feature::SpringCubic,
    ];
    /// Name on the command line and in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Feature::SpringMass => "spring-mass",
            Feature::RadialDamping => "radial-damping",
            Feature::PivotViscous => "pivot-viscous",
            Feature::PivotCoulomb => "pivot-coulomb",
            Feature::SpringCubic => "spring-cubic",
        }
    }
    /// The assumption of the source documents this switch relaxes.
    pub fn relaxes(self) -> &'static str {
        match self {
            Feature::SpringMass => "pure spring (negligible spring inertia)",
            Feature::RadialDamping => "no material or air damping",
            Feature::PivotViscous => "frictionless pivot (viscous part)",
            Feature::PivotCoulomb => "frictionless pivot (dry friction)",
            Feature::SpringCubic => "ideal (linear) spring",
        }
    }
}

// Slots of the full parameter vector; a model uses the slots of its switches.
const K: usize = 0;
const FT: usize = 1;
const CR: usize = 2;
const CT: usize = 3;
const TC: usize = 4;
const K3: usize = 5;
const M: usize = 6;
const MS: usize = 7;
const L: usize = 8;
const G: usize = 9;
const N_SLOTS: usize = 10;

const SPECS: [ParamSpec; N_SLOTS] = [
    spec("k", "N/m", 0.0, false),
    spec("Ft", "N", 0.0, false),
    spec("c_r", "N s/m", 0.0, false),
    spec("c_theta", "N m s/rad", 0.0, false),
    spec("tau_c", "N m", 0.0, false),
    // A spring may stiffen or soften: k3 has no sign constraint.
    spec("k3", "N/m^3", f64::NEG_INFINITY, false),
    spec("m", "kg", 0.0, true),
    spec("m_s", "kg", 0.0, true),
    spec("l", "m", 0.0, true),
    spec("g", "m/s^2", 0.0, true),
];

const fn spec(name: &'static str, unit: &'static str, lower: f64, rig: bool) -> ParamSpec {
    ParamSpec {
        name,
        unit,
        lower,
        upper: f64::INFINITY,
        rig_constant: rig,
    }
}

/// The spring pendulum with a chosen set of switches on top of the design model.
///
/// State `x = [r, theta, r', theta']` (m, rad, m/s, rad/s). Parameters, in order,
/// are those of MODEL.md the switches use: `k, Ft, [c_r], [c_theta], [tau_c], [k3],
/// m, [m_s], l, g`.
#[derive(Debug, Clone, PartialEq)]
pub struct SpringPendulum {
    features: Vec<Feature>,
    /// For each used parameter, its slot in the full vector.
    slots: Vec<usize>,
}

/// The full parameter set with switched-off terms at zero.
struct Full {
    k: f64,
    ft: f64,
    cr: f64,
    ct: f64,
    tc: f64,
    k3: f64,
    m: f64,
    ms: f64,
    l: f64,
    g: f64,
}

impl SpringPendulum {
    /// A model with the given switches on.
    pub fn new(features: &[Feature]) -> Self {
        let mut features: Vec<Feature> = features.to_vec();
        features.sort();
        features.dedup();
        let on = |f| features.contains(&f);
        let mut slots = vec![K, FT];
        if on(Feature::RadialDamping) {
            slots.push(CR);
        }
        if on(Feature::PivotViscous) {
            slots.push(CT);
        }
        if on(Feature::PivotCoulomb) {
            slots.push(TC);
        }
        if on(Feature::SpringCubic) {
            slots.push(K3);
        }
        slots.push(M);
        if on(Feature::SpringMass) {
            slots.push(MS);
        }
        slots.push(L);
        slots.push(G);
        Self { features, slots }
    }

    /// The documents' equations (every switch off).
    pub fn design() -> Self {
        Self::new(&[])
    }

    /// Every switch of MODEL.md on (its "truth" model).
    pub fn truth() -> Self {
        Self::new(&Feature::MODEL_MD)
    }

    /// Parse `design`, `truth`, or `design+radial-damping+pivot-coulomb` (order free).
    pub fn from_name(name: &str) -> Result<Self, ModelError> {
        let unknown = || ModelError::UnknownModel {
            name: name.to_string(),
            known: Feature::ALL.map(Feature::as_str).join(", "),
        };
        let mut parts = name.trim().split('+');
        let base = parts.next().unwrap_or_default();
        let mut features = match base {
            "design" => vec![],
            "truth" => Feature::MODEL_MD.to_vec(),
            _ => return Err(unknown()),
        };
        for part in parts {
            let f = Feature::ALL
                .into_iter()
                .find(|f| f.as_str() == part)
                .ok_or_else(unknown)?;
            features.push(f);
        }
        Ok(Self::new(&features))
    }

    /// Switches that are on.
    pub fn features(&self) -> &[Feature] {
        &self.features
    }

    /// Whether a switch is on.
    pub fn has(&self, f: Feature) -> bool {
        self.features.contains(&f)
    }

    fn full(&self, p: &[f64]) -> Full {
        let mut v = [0.0; N_SLOTS];
        for (value, &slot) in p.iter().zip(&self.slots) {
            v[slot] = *value;
        }
        Full {
            k: v[K],
            ft: v[FT],
            cr: v[CR],
            ct: v[CT],
            tc: v[TC],
            k3: v[K3],
            m: v[M],
            ms: v[MS],
            l: v[L],
            g: v[G],
        }
    }

    /// Static equilibrium stretch rs [m]: the root of Ft + k r + k3 r^3 = mu g,
    /// i.e. (mu g - Ft)/k for a linear spring (Newton from there otherwise,
    /// converged to 1e-15 m).
    pub fn static_stretch(&self, p: &[f64]) -> f64 {
        let f = self.full(p);
        let target = (f.m + f.ms / 2.0) * f.g - f.ft;
        let mut r = target / f.k;
        if f.k3 != 0.0 {
            for _ in 0..50 {
                let step = (f.k * r + f.k3 * r * r * r - target) / (f.k + 3.0 * f.k3 * r * r);
                r -= step;
                if step.abs() < 1e-15 {
                    break;
                }
            }
        }
        r
    }

    /// Spring force [N] at stretch `r` [m] (for stretch above zero): Ft + k r + k3 r^3.
    pub fn spring_force(&self, p: &[f64], r: f64) -> f64 {
        let f = self.full(p);
        f.ft + f.k * r + f.k3 * r * r * r
    }

    /// Linearised bounce and swing frequencies about the equilibrium [rad/s]:
    /// omega_r = sqrt(k_t/M) with the tangent stiffness k_t = k + 3 k3 rs^2,
    /// omega_theta = sqrt(mu g / (M (l + rs))).
    pub fn linear_frequencies(&self, p: &[f64]) -> (f64, f64) {
        let f = self.full(p);
        let big_m = f.m + f.ms / 3.0;
        let mu = f.m + f.ms / 2.0;
        let rs = self.static_stretch(p);
        let k_t = f.k + 3.0 * f.k3 * rs * rs;
        (
            (k_t / big_m).sqrt(),
            (mu * f.g / (big_m * (f.l + rs))).sqrt(),
        )
    }
}

impl Model for SpringPendulum {
    fn name(&self) -> String {
        let truth = Feature::MODEL_MD.iter().all(|f| self.has(*f));
        let mut s = String::from(if truth { "truth" } else { "design" });
        for f in &self.features {
            if !(truth && Feature::MODEL_MD.contains(f)) {
                s.push('+');
                s.push_str(f.as_str());
            }
        }
        s
    }

    fn state_names(&self) -> &'static [&'static str] {
        &["r", "theta", "r_dot", "theta_dot"]
    }

    fn parameters(&self) -> Vec<ParamSpec> {
        self.slots.iter().map(|&s| SPECS[s].clone()).collect()
    }

    fn observed_state(&self, channel: &str) -> Option<usize> {
        match channel {
            "stretch_m" => Some(0),
            "angle_rad" => Some(1),
            _ => None,
        }
    }

    fn rhs(&self, x: &[f64], p: &[f64], dx: &mut [f64]) {
        let f = self.full(p);
        let (r, th, rd, thd) = (x[0], x[1], x[2], x[3]);
        let big_m = f.m + f.ms / 3.0;
        let mu_over_m = (f.m + f.ms / 2.0) / big_m;
        let len = f.l + r;
        let (sin, cos) = th.sin_cos();
        let friction = f.ct * thd + f.tc * (thd / COULOMB_SMOOTHING_RAD_S).tanh();
        dx[0] = rd;
        dx[1] = thd;
        let spring = f.ft + f.k * r + f.k3 * r * r * r;
        dx[2] = len * thd * thd - (spring + f.cr * rd) / big_m + mu_over_m * f.g * cos;
        dx[3] =
            -2.0 * rd * thd / len - mu_over_m * f.g * sin / len - friction / (big_m * len * len);
    }

    fn jacobians(&self, x: &[f64], p: &[f64], dfdx: &mut [f64], dfdp: &mut [f64]) {
        let f = self.full(p);
        let (r, th, rd, thd) = (x[0], x[1], x[2], x[3]);
        let big_m = f.m + f.ms / 3.0;
        let mu = f.m + f.ms / 2.0;
        let mu_over_m = mu / big_m;
        let len = f.l + r;
        let (sin, cos) = th.sin_cos();
        let s = (thd / COULOMB_SMOOTHING_RAD_S).tanh();
        let ds = (1.0 - s * s) / COULOMB_SMOOTHING_RAD_S;
        let friction = f.ct * thd + f.tc * s;
        let radial = f.k * r + f.ft + f.k3 * r * r * r + f.cr * rd;
        let ml2 = big_m * len * len;

        dfdx.fill(0.0);
        dfdx[2] = 1.0; // dr/dt = r'
        dfdx[4 + 3] = 1.0; // dtheta/dt = theta'
        dfdx[8] = thd * thd - (f.k + 3.0 * f.k3 * r * r) / big_m;
        dfdx[8 + 1] = -mu_over_m * f.g * sin;
        dfdx[8 + 2] = -f.cr / big_m;
        dfdx[8 + 3] = 2.0 * len * thd;
        // f3 depends on r only through L = l + r.
        let df3_dlen = 2.0 * rd * thd / (len * len)
            + mu_over_m * f.g * sin / (len * len)
            + 2.0 * friction / (ml2 * len);
        dfdx[12] = df3_dlen;
        dfdx[12 + 1] = -mu_over_m * f.g * cos / len;
        dfdx[12 + 2] = -2.0 * thd / len;
        dfdx[12 + 3] = -2.0 * rd / len - (f.ct + f.tc * ds) / ml2;

        // Derivatives of the full slot vector, then picked for the used slots.
        // d(mu/M)/dm = (M - mu)/M^2, d(mu/M)/dm_s = (M/2 - mu/3)/M^2.
        let dratio_dm = (big_m - mu) / (big_m * big_m);
        let dratio_dms = (big_m / 2.0 - mu / 3.0) / (big_m * big_m);
        let mut f2 = [0.0; N_SLOTS];
        let mut f3 = [0.0; N_SLOTS];
        f2[K] = -r / big_m;
        f2[FT] = -1.0 / big_m;
        f2[CR] = -rd / big_m;
        f2[K3] = -r * r * r / big_m;
        f2[M] = radial / (big_m * big_m) + dratio_dm * f.g * cos;
        f2[MS] = radial / (3.0 * big_m * big_m) + dratio_dms * f.g * cos;
        f2[L] = thd * thd;
        f2[G] = mu_over_m * cos;
        f3[CT] = -thd / ml2;
        f3[TC] = -s / ml2;
        f3[M] = -dratio_dm * f.g * sin / len + friction / (big_m * ml2);
        f3[MS] = -dratio_dms * f.g * sin / len + friction / (3.0 * big_m * ml2);
        f3[L] = df3_dlen;
        f3[G] = -mu_over_m * sin / len;
        let np = self.slots.len();
        dfdp[..4 * np].fill(0.0);
        for (j, &slot) in self.slots.iter().enumerate() {
            dfdp[2 * np + j] = f2[slot];
            dfdp[3 * np + j] = f3[slot];
        }
    }

    fn energy(&self, x: &[f64], p: &[f64]) -> Option<f64> {
        let f = self.full(p);
        let (r, th, rd, thd) = (x[0], x[1], x[2], x[3]);
        let big_m = f.m + f.ms / 3.0;
        let mu = f.m + f.ms / 2.0;
        let len = f.l + r;
        let kinetic = 0.5 * big_m * (rd * rd + len * len * thd * thd);
        let potential =
            0.5 * f.k * r * r + 0.25 * f.k3 * r.powi(4) + f.ft * r - mu * f.g * len * th.cos();
        Some(kinetic + potential)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::fd_jacobians;

    fn truth_params() -> Vec<f64> {
        vec![
            172.8, 5.71, 0.35, 0.004, 0.002, 230.0, 1.815, 0.1445, 0.333, 9.81,
        ]
    }

    #[test]
    fn names_round_trip_and_typos_are_rejected() {
        for name in ["design", "truth", "design+radial-damping+pivot-coulomb"] {
            assert_eq!(SpringPendulum::from_name(name).unwrap().name(), name);
        }
        assert_eq!(
            SpringPendulum::from_name(
                "design+spring-mass+radial-damping+pivot-viscous+pivot-coulomb"
            )
            .unwrap()
            .name(),
            "truth"
        );
        assert!(SpringPendulum::from_name("design+pivot-colomb").is_err());
        assert!(SpringPendulum::from_name("desing").is_err());
    }

    #[test]
    fn parameter_order_is_models_md() {
        let names: Vec<_> = SpringPendulum::truth()
            .parameters()
            .iter()
            .map(|s| s.name)
            .collect();
        assert_eq!(
            names,
            ["k", "Ft", "c_r", "c_theta", "tau_c", "m", "m_s", "l", "g"]
        );
        let names: Vec<_> = SpringPendulum::design()
            .parameters()
            .iter()
            .map(|s| s.name)
            .collect();
        assert_eq!(names, ["k", "Ft", "m", "l", "g"]);
    }

    #[test]
    fn exact_jacobians_match_central_differences() {
        let model = SpringPendulum::from_name("truth+spring-cubic").unwrap();
        let p = truth_params();
        // theta' well outside the friction smoothing band, and inside it.
        for x in [[0.09, -0.2, 0.3, 0.7], [0.05, 0.1, -0.2, 1e-4]] {
            let mut ax = vec![0.0; 16];
            let mut ap = vec![0.0; 40];
            let mut nx = vec![0.0; 16];
            let mut np = vec![0.0; 40];
            model.jacobians(&x, &p, &mut ax, &mut ap);
            fd_jacobians(&model, &x, &p, &mut nx, &mut np);
            for (a, n) in ax.iter().zip(&nx).chain(ap.iter().zip(&np)) {
                assert!((a - n).abs() <= 1e-6 * (1.0 + a.abs()), "{a} vs {n}");
            }
        }
    }

    #[test]
    fn design_model_is_the_documents_equations() {
        // m r'' - m (l + r) theta'^2 + k r + Ft - m g cos(theta) = 0
        // (l + r) theta'' + 2 r' theta' + g sin(theta) = 0
        let model = SpringPendulum::design();
        let p = [172.8, 5.71, 1.815, 0.333, 9.81];
        let x = [0.1, 0.3, -0.2, 0.5];
        let mut dx = [0.0; 4];
        model.rhs(&x, &p, &mut dx);
        let (m, l, k, ft, g) = (1.815, 0.333, 172.8, 5.71, 9.81);
        let eq1 = m * dx[2] - m * (l + x[0]) * x[3] * x[3] + k * x[0] + ft - m * g * x[1].cos();
        let eq2 = (l + x[0]) * dx[3] + 2.0 * x[2] * x[3] + g * x[1].sin();
        assert!(eq1.abs() < 1e-12 && eq2.abs() < 1e-12);
    }

    #[test]
    fn documented_rig_linearises_to_the_documented_frequencies() {
        let model = SpringPendulum::design();
        let p = [172.8, 5.71, 1.815, 0.333, 9.81];
        let rs = model.static_stretch(&p);
        assert!((rs - 0.070).abs() < 5e-4, "rs = {rs}");
        let (wr, wt) = model.linear_frequencies(&p);
        assert!(
            (wr - 9.76).abs() < 0.005 && (wt - 4.93).abs() < 0.005,
            "{wr} {wt}"
        );
    }
}
