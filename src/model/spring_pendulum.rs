//! The spring pendulum of MODEL.md: the design model plus independent switches.

use super::{MarkerPosition, Model, ModelError, ParamSpec};
use crate::data::Channel;

mod dry;
use dry::DrySign;
pub use dry::COULOMB_SMOOTHING_RAD_S;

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
    /// Extended bob (MODEL.md "Real rigs"): the bob's centre of mass sits `d_cm`
    /// beyond the spring's end on its axis, with moment of inertia `I_cm` about it.
    ExtendedBob,
    /// Quadratic air drag -c_d |v| v on the bob's centre of mass (MODEL.md "Real rigs").
    AirDrag,
    /// Hinged bob (MODEL.md "Real rigs"): the bob hangs on a hook at the spring's
    /// end and swings about it, its own angle phi a third coordinate; its centre
    /// is `d_h` from the hinge, `I_h` its inertia about it, `c_h` the hook's
    /// viscous friction on the relative rotation. Generalises [`Feature::ExtendedBob`]
    /// (its locked limit), which it replaces when both are asked for.
    HingedBob,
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
    pub const ALL: [Feature; 8] = [
        Feature::SpringMass,
        Feature::RadialDamping,
        Feature::PivotViscous,
        Feature::PivotCoulomb,
        Feature::SpringCubic,
        Feature::ExtendedBob,
        Feature::AirDrag,
        Feature::HingedBob,
    ];
    /// The switches of MODEL.md's "Real rigs" section: what a bob of real size
    /// moving through air adds to the point mass.
    pub const REAL_RIG: [Feature; 2] = [Feature::ExtendedBob, Feature::AirDrag];
    /// Name on the command line and in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Feature::SpringMass => "spring-mass",
            Feature::RadialDamping => "radial-damping",
            Feature::PivotViscous => "pivot-viscous",
            Feature::PivotCoulomb => "pivot-coulomb",
            Feature::SpringCubic => "spring-cubic",
            Feature::ExtendedBob => "extended-bob",
            Feature::AirDrag => "air-drag",
            Feature::HingedBob => "hinged-bob",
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
            Feature::ExtendedBob => "point-mass bob (the bob is a rigid body of finite size)",
            Feature::AirDrag => "no air resistance (quadratic drag on the bob)",
            Feature::HingedBob => {
                "point-mass bob (the bob is a rigid body swinging on its hook: one more degree of freedom)"
            }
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
const CD: usize = 6;
const DCM: usize = 7;
const ICM: usize = 8;
const CH: usize = 9;
const DH: usize = 10;
const IH: usize = 11;
const M: usize = 12;
const MS: usize = 13;
const L: usize = 14;
const G: usize = 15;
const N_SLOTS: usize = 16;

const SPECS: [ParamSpec; N_SLOTS] = [
    spec("k", "N/m", 0.0, false),
    spec("Ft", "N", 0.0, false),
    spec("c_r", "N s/m", 0.0, false),
    spec("c_theta", "N m s/rad", 0.0, false),
    spec("tau_c", "N m", 0.0, false),
    // A spring may stiffen or soften: k3 has no sign constraint.
    spec("k3", "N/m^3", f64::NEG_INFINITY, false),
    spec("c_d", "N s^2/m^2", 0.0, false),
    // The centre of mass hangs below the spring's end (MODEL.md: "beyond" it);
    // the upper bound comes from the bob's size when rig.toml gives it.
    spec("d_cm", "m", 0.0, false),
    spec("I_cm", "kg m^2", 0.0, false),
    // The hinged bob: the hook's friction, the centre's distance below the
    // hook and the inertia about the centre (bounded by the bob's size as d_cm, I_cm).
    spec("c_h", "N m s/rad", 0.0, false),
    spec("d_h", "m", 0.0, false),
    spec("I_h", "kg m^2", 0.0, false),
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
/// State `x = [r, theta, r', theta']` (m, rad, m/s, rad/s); with the hinged bob
/// `[r, theta, r', theta', phi, phi']` (the bob's angle and rate appended, so the
/// spring's four keep their places). Parameters, in order, are those of MODEL.md
/// the switches use: `k, Ft, [c_r], [c_theta], [tau_c], [k3], [c_d], [d_cm, I_cm],
/// [c_h, d_h, I_h], m, [m_s], l, g`.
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
    cd: f64,
    dcm: f64,
    icm: f64,
    ch: f64,
    dh: f64,
    ih: f64,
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
        // The hinged bob generalises the extended bob (its locked limit).
        if features.contains(&Feature::HingedBob) {
            features.retain(|f| *f != Feature::ExtendedBob);
        }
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
        if on(Feature::AirDrag) {
            slots.push(CD);
        }
        if on(Feature::ExtendedBob) {
            slots.push(DCM);
            slots.push(ICM);
        }
        if on(Feature::HingedBob) {
            slots.extend([CH, DH, IH]);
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
        if features.contains(&Feature::ExtendedBob) && features.contains(&Feature::HingedBob) {
            return Err(ModelError::Conflict {
                name: name.to_string(),
                why: "hinged-bob replaces extended-bob (the bob either swings on its hook \
                      or is fixed to the spring; the fixed bob is the hinge's locked limit)"
                    .into(),
            });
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
            cd: v[CD],
            dcm: v[DCM],
            icm: v[ICM],
            ch: v[CH],
            dh: v[DH],
            ih: v[IH],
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
        if self.has(Feature::ExtendedBob) || self.has(Feature::HingedBob) {
            // Small swings about theta = 0: J theta'' + g G theta = 0 (the
            // hinged bob locked to the spring: its own mode is `hinge_modes`).
            let (d, inertia) = if self.has(Feature::HingedBob) {
                (f.dh, f.ih)
            } else {
                (f.dcm, f.icm)
            };
            let len = f.l + rs;
            let rho = len + d;
            let g_arm = f.m * rho + f.ms / 2.0 * len;
            let j = f.m * rho * rho + inertia + f.ms / 3.0 * len * len;
            return ((k_t / big_m).sqrt(), (f.g * g_arm / j).sqrt());
        }
        (
            (k_t / big_m).sqrt(),
            (mu * f.g / (big_m * (f.l + rs))).sqrt(),
        )
    }

    /// The hinged bob's two linearised pendulum modes about the hanging
    /// equilibrium, lower first [rad/s] (the swing and the bob on its hook;
    /// docs/MODEL.md "the hinged bob"); `None` without the hinge or with the
    /// bob's centre on the hinge (`d_h = 0`).
    pub fn hinge_modes(&self, p: &[f64]) -> Option<(f64, f64)> {
        if !self.has(Feature::HingedBob) {
            return None;
        }
        hinge::modes(&self.full(p), self.static_stretch(p))
    }

    /// Whether the right-hand side takes the general (rigid-bob, drag) form.
    /// The point-mass models keep their own arithmetic, so that data and fits
    /// made with them reproduce bit for bit; a test checks that both forms agree
    /// when d_cm = I_cm = c_d = 0.
    fn general_form(&self) -> bool {
        self.has(Feature::ExtendedBob) || self.has(Feature::AirDrag)
    }

    /// The right-hand side in the general form (see [`General`]).
    fn rhs_general(&self, x: &[f64], p: &[f64], dry: DrySign, dx: &mut [f64]) {
        let q = General::new(&self.full(p), x, dry);
        dx[0] = x[2];
        dx[1] = x[3];
        dx[2] = q.n_r / q.big_m;
        dx[3] = q.n_th / q.j;
    }

    /// Exact Jacobians of [`Self::rhs_general`].
    fn jacobians_general(
        &self,
        x: &[f64],
        p: &[f64],
        dry: DrySign,
        dfdx: &mut [f64],
        dfdp: &mut [f64],
    ) {
        let f = self.full(p);
        let q = General::new(&f, x, dry);
        let (r, th, rd, thd) = (x[0], x[1], x[2], x[3]);
        let (sin, cos) = th.sin_cos();
        let (bm, j) = (q.big_m, q.j);
        // Partial derivatives of |v| (zero at rest, where c_d |v| v is flat).
        let (dv_drho, dv_drd, dv_dthd) = if q.v > 0.0 {
            (q.rho * thd * thd / q.v, rd / q.v, q.rho * q.rho * thd / q.v)
        } else {
            (0.0, 0.0, 0.0)
        };
        let rho2 = q.rho * q.rho;
        // N_r = A theta'^2 - F(r) + mu g cos - c_r r' - c_d |v| r'
        // N_th = -2 A r' theta' - g G sin - c_theta theta' - tau_c s - c_d |v| rho^2 theta'
        // A, J, G and rho depend on r and l through L = l + r, with dA/dL = M_r,
        // dJ/dL = 2 A, dG/dL = mu, drho/dL = 1.
        let dnr_dlen = bm * thd * thd - f.cd * rd * dv_drho;
        let dnth_dlen = -2.0 * bm * rd * thd
            - f.g * q.mu * sin
            - f.cd * thd * (rho2 * dv_drho + 2.0 * q.rho * q.v);
        let df3_dlen = dnth_dlen / j - q.n_th * 2.0 * q.a / (j * j);

        dfdx.fill(0.0);
        dfdx[2] = 1.0;
        dfdx[4 + 3] = 1.0;
        dfdx[8] = (dnr_dlen - (f.k + 3.0 * f.k3 * r * r)) / bm;
        dfdx[8 + 1] = -q.mu * f.g * sin / bm;
        dfdx[8 + 2] = (-f.cr - f.cd * (q.v + rd * dv_drd)) / bm;
        dfdx[8 + 3] = (2.0 * q.a * thd - f.cd * rd * dv_dthd) / bm;
        dfdx[12] = df3_dlen;
        dfdx[12 + 1] = -f.g * q.g_arm * cos / j;
        dfdx[12 + 2] = (-2.0 * q.a * thd - f.cd * rho2 * thd * dv_drd) / j;
        dfdx[12 + 3] =
            (-2.0 * q.a * rd - f.ct - f.tc * q.ds - f.cd * rho2 * (q.v + thd * dv_dthd)) / j;

        let mut f2 = [0.0; N_SLOTS];
        let mut f3 = [0.0; N_SLOTS];
        f2[K] = -r / bm;
        f2[FT] = -1.0 / bm;
        f2[CR] = -rd / bm;
        f2[K3] = -r * r * r / bm;
        f2[CD] = -q.v * rd / bm;
        f3[CT] = -thd / j;
        f3[TC] = -q.s / j;
        f3[CD] = -q.v * rho2 * thd / j;
        // d_cm moves rho only: dA = m, dJ = 2 m rho, dG = m.
        f2[DCM] = (f.m * thd * thd - f.cd * rd * dv_drho) / bm;
        f3[DCM] = (-2.0 * f.m * rd * thd
            - f.g * f.m * sin
            - f.cd * thd * (rho2 * dv_drho + 2.0 * q.rho * q.v))
            / j
            - q.n_th * 2.0 * f.m * q.rho / (j * j);
        f3[ICM] = -q.n_th / (j * j);
        // m: dA = rho, dJ = rho^2, dG = rho, dM_r = 1, dmu = 1.
        f2[M] = (q.rho * thd * thd + f.g * cos) / bm - q.n_r / (bm * bm);
        f3[M] = (-2.0 * q.rho * rd * thd - f.g * q.rho * sin) / j - q.n_th * rho2 / (j * j);
        // m_s: dA = L/3, dJ = L^2/3, dG = L/2, dM_r = 1/3, dmu = 1/2.
        f2[MS] = (q.len * thd * thd / 3.0 + f.g * cos / 2.0) / bm - q.n_r / (3.0 * bm * bm);
        f3[MS] = (-2.0 * q.len / 3.0 * rd * thd - f.g * q.len / 2.0 * sin) / j
            - q.n_th * q.len * q.len / (3.0 * j * j);
        f2[L] = dnr_dlen / bm;
        f3[L] = df3_dlen;
        f2[G] = q.mu * cos / bm;
        f3[G] = -q.g_arm * sin / j;
        let np = self.slots.len();
        dfdp[..4 * np].fill(0.0);
        for (jj, &slot) in self.slots.iter().enumerate() {
            dfdp[2 * np + jj] = f2[slot];
            dfdp[3 * np + jj] = f3[slot];
        }
    }

    /// The right-hand side with the Coulomb sign taken as `dry` says.
    fn rhs_with(&self, x: &[f64], p: &[f64], dry: DrySign, dx: &mut [f64]) {
        if self.has(Feature::HingedBob) {
            return hinge::rhs(&self.full(p), x, dry, dx);
        }
        if self.general_form() {
            return self.rhs_general(x, p, dry, dx);
        }
        let f = self.full(p);
        let (r, th, rd, thd) = (x[0], x[1], x[2], x[3]);
        let big_m = f.m + f.ms / 3.0;
        let mu_over_m = (f.m + f.ms / 2.0) / big_m;
        let len = f.l + r;
        let (sin, cos) = th.sin_cos();
        let friction = f.ct * thd + f.tc * dry.at(thd).0;
        dx[0] = rd;
        dx[1] = thd;
        let spring = f.ft + f.k * r + f.k3 * r * r * r;
        dx[2] = len * thd * thd - (spring + f.cr * rd) / big_m + mu_over_m * f.g * cos;
        dx[3] =
            -2.0 * rd * thd / len - mu_over_m * f.g * sin / len - friction / (big_m * len * len);
    }

    /// Exact Jacobians of [`Self::rhs_with`].
    fn jacobians_with(
        &self,
        x: &[f64],
        p: &[f64],
        dry: DrySign,
        dfdx: &mut [f64],
        dfdp: &mut [f64],
    ) {
        if self.has(Feature::HingedBob) {
            return hinge::jacobians(&self.full(p), &self.slots, None, x, dry, dfdx, dfdp);
        }
        if self.general_form() {
            return self.jacobians_general(x, p, dry, dfdx, dfdp);
        }
        let f = self.full(p);
        let (r, th, rd, thd) = (x[0], x[1], x[2], x[3]);
        let big_m = f.m + f.ms / 3.0;
        let mu = f.m + f.ms / 2.0;
        let mu_over_m = mu / big_m;
        let len = f.l + r;
        let (sin, cos) = th.sin_cos();
        let (s, ds) = dry.at(thd);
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
}

/// The quantities of MODEL.md's extended-bob equations at one state. With
/// L = l + r, rho = L + d_cm, M_r = m + m_s/3, mu = m + m_s/2:
///
/// ```text
/// A = m rho + (m_s/3) L,  J = m rho^2 + I_cm + (m_s/3) L^2,  G = m rho + (m_s/2) L
/// M_r r''   = A theta'^2 - (Ft + k r + k3 r^3) + mu g cos(theta) - c_r r' - c_d |v| r'
/// J theta'' = -2 A r' theta' - g G sin(theta) - c_theta theta' - tau_c s - c_d |v| rho^2 theta'
/// ```
///
/// with s = tanh(theta'/eps) and |v| = sqrt(r'^2 + rho^2 theta'^2), the speed of
/// the bob's centre of mass. Switched-off terms have zero parameters, so the
/// point-mass truth model is the case d_cm = I_cm = c_d = 0.
struct General {
    len: f64,
    rho: f64,
    big_m: f64,
    mu: f64,
    a: f64,
    j: f64,
    g_arm: f64,
    v: f64,
    s: f64,
    ds: f64,
    n_r: f64,
    n_th: f64,
}

impl General {
    fn new(f: &Full, x: &[f64], dry: DrySign) -> Self {
        let (r, th, rd, thd) = (x[0], x[1], x[2], x[3]);
        let len = f.l + r;
        let rho = len + f.dcm;
        let big_m = f.m + f.ms / 3.0;
        let mu = f.m + f.ms / 2.0;
        let a = f.m * rho + f.ms / 3.0 * len;
        let j = f.m * rho * rho + f.icm + f.ms / 3.0 * len * len;
        let g_arm = f.m * rho + f.ms / 2.0 * len;
        let v = (rd * rd + rho * rho * thd * thd).sqrt();
        let (s, ds) = dry.at(thd);
        let (sin, cos) = th.sin_cos();
        let spring = f.ft + f.k * r + f.k3 * r * r * r;
        let n_r = a * thd * thd - spring + mu * f.g * cos - f.cr * rd - f.cd * v * rd;
        let n_th = -2.0 * a * rd * thd
            - f.g * g_arm * sin
            - f.ct * thd
            - f.tc * s
            - f.cd * v * rho * rho * thd;
        Self {
            len,
            rho,
            big_m,
            mu,
            a,
            j,
            g_arm,
            v,
            s,
            ds,
            n_r,
            n_th,
        }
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
        if self.has(Feature::HingedBob) {
            return &hinge::STATE_NAMES;
        }
        &["r", "theta", "r_dot", "theta_dot"]
    }

    fn parameters(&self) -> Vec<ParamSpec> {
        self.slots.iter().map(|&s| SPECS[s].clone()).collect()
    }

    fn observed_state(&self, channel: Channel) -> Option<usize> {
        match channel {
            Channel::Stretch => Some(0),
            Channel::Angle => Some(1),
            Channel::ThetaDot => Some(3),
            Channel::X | Channel::Y => None,
        }
    }

    fn rhs(&self, x: &[f64], p: &[f64], dx: &mut [f64]) {
        self.rhs_with(x, p, DrySign::Smooth, dx);
    }

    fn jacobians(&self, x: &[f64], p: &[f64], dfdx: &mut [f64], dfdp: &mut [f64]) {
        self.jacobians_with(x, p, DrySign::Smooth, dfdx, dfdp);
    }

    fn switched_state(&self) -> Option<usize> {
        // theta', whose sign switches the pivot's dry friction.
        self.has(Feature::PivotCoulomb).then_some(3)
    }

    fn rhs_switched(&self, x: &[f64], p: &[f64], sign: f64, dx: &mut [f64]) {
        self.rhs_with(x, p, DrySign::Held(sign), dx);
    }

    fn jacobians_switched(
        &self,
        x: &[f64],
        p: &[f64],
        sign: f64,
        dfdx: &mut [f64],
        dfdp: &mut [f64],
    ) {
        self.jacobians_with(x, p, DrySign::Held(sign), dfdx, dfdp);
    }

    fn jacobians_wanted(
        &self,
        x: &[f64],
        p: &[f64],
        sign: Option<f64>,
        wanted: &[usize],
        dfdx: &mut [f64],
        dfdp: &mut [f64],
    ) {
        let dry = sign.map_or(DrySign::Smooth, DrySign::Held);
        if self.has(Feature::HingedBob) {
            // Each parameter column costs a 3x3 solve: skip the held ones
            // (on the bench's hinged fit 4 of 13, a fifth of the columns).
            let f = self.full(p);
            return hinge::jacobians(&f, &self.slots, Some(wanted), x, dry, dfdx, dfdp);
        }
        self.jacobians_with(x, p, dry, dfdx, dfdp);
    }

    fn energy(&self, x: &[f64], p: &[f64]) -> Option<f64> {
        let f = self.full(p);
        if self.has(Feature::HingedBob) {
            return Some(hinge::energy(&f, x));
        }
        let (r, th, rd, thd) = (x[0], x[1], x[2], x[3]);
        if self.general_form() {
            // T = 1/2 M_r r'^2 + 1/2 J theta'^2, V = 1/2 k r^2 + k3 r^4/4 + Ft r - g G cos(theta).
            let q = General::new(&f, x, DrySign::Smooth);
            let kinetic = 0.5 * q.big_m * rd * rd + 0.5 * q.j * thd * thd;
            let potential =
                0.5 * f.k * r * r + 0.25 * f.k3 * r.powi(4) + f.ft * r - f.g * q.g_arm * th.cos();
            return Some(kinetic + potential);
        }
        let big_m = f.m + f.ms / 3.0;
        let mu = f.m + f.ms / 2.0;
        let len = f.l + r;
        let kinetic = 0.5 * big_m * (rd * rd + len * len * thd * thd);
        let potential =
            0.5 * f.k * r * r + 0.25 * f.k3 * r.powi(4) + f.ft * r - mu * f.g * len * th.cos();
        Some(kinetic + potential)
    }

    fn marker_position(
        &self,
        x: &[f64],
        p: &[f64],
        marker_m: f64,
        d_state: &mut [f64],
        d_params: &mut [f64],
    ) -> Option<MarkerPosition> {
        // x = (l + r + a) sin(theta), y = -(l + r + a) cos(theta).
        let f = self.full(p);
        if self.has(Feature::HingedBob) {
            return Some(hinge::marker(
                &f,
                &self.slots,
                x,
                marker_m,
                d_state,
                d_params,
            ));
        }
        let (sin, cos) = x[1].sin_cos();
        let reach = f.l + x[0] + marker_m;
        let n = 4;
        d_state[..2 * n].fill(0.0);
        d_state[0] = sin;
        d_state[1] = reach * cos;
        d_state[n] = -cos;
        d_state[n + 1] = reach * sin;
        let np = self.slots.len();
        d_params[..2 * np].fill(0.0);
        if let Some(jl) = self.slots.iter().position(|&s| s == L) {
            d_params[jl] = sin;
            d_params[np + jl] = -cos;
        }
        Some(MarkerPosition {
            x_m: reach * sin,
            y_m: -reach * cos,
            d_marker: [sin, -cos],
        })
    }

    fn dissipated_power(&self, x: &[f64], p: &[f64]) -> Option<f64> {
        // c_r r'^2 + c_theta theta'^2 + tau_c theta' tanh(theta'/eps) + c_d |v|^3.
        let f = self.full(p);
        if self.has(Feature::HingedBob) {
            return Some(hinge::dissipated_power(&f, x));
        }
        let q = General::new(&f, x, DrySign::Smooth);
        let (rd, thd) = (x[2], x[3]);
        Some(f.cr * rd * rd + f.ct * thd * thd + f.tc * thd * q.s + f.cd * q.v * q.v * q.v)
    }
}

mod hinge;
#[cfg(test)]
mod tests;
