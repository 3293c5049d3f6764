//! The model layer: a trait any rig can implement, and the spring pendulum's
//! hierarchy of MODEL.md.
//!
//! The fitter, simulator and reports only see [`Model`]; a user adds another rig
//! by implementing it, without touching them.

pub mod params;
mod spring_pendulum;
use crate::data::Channel;
pub use spring_pendulum::{Feature, SpringPendulum, COULOMB_SMOOTHING_RAD_S};

/// The spring pendulum's state components in order: the spring's four, then
/// the hinged bob's two (models with `hinged-bob`); a model has a prefix.
pub const STATE_NAMES: [&str; 6] = ["r", "theta", "r_dot", "theta_dot", "phi", "phi_dot"];

/// One parameter a model uses: name, unit and the physically admissible range.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    /// Name as MODEL.md fixes it (`k`, `Ft`, `c_r`, ...).
    pub name: &'static str,
    /// Unit, e.g. `N/m`.
    pub unit: &'static str,
    /// Lower bound (inclusive).
    pub lower: f64,
    /// Upper bound (inclusive).
    pub upper: f64,
    /// True for rig constants measured directly (m, m_s, l, g): fixed unless a user frees them.
    pub rig_constant: bool,
}

/// A camera-tracked point of the model (MODEL.md "Camera tracking"): its
/// position in a frame with the pivot at the origin, x right, y up, and the
/// derivatives the fitter's chain rule needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerPosition {
    /// Horizontal position [m].
    pub x_m: f64,
    /// Vertical position [m].
    pub y_m: f64,
    /// d(x, y)/d(marker offset): the unit vector along the axis the marker sits on.
    pub d_marker: [f64; 2],
}

/// Why a model could not be built from a name.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ModelError {
    /// A switch or base name is not known.
    #[error("unknown model '{name}': expected 'design', 'truth' or 'design+<switch>+...' with switches {known}")]
    UnknownModel {
        /// What the user typed.
        name: String,
        /// The switches that exist.
        known: String,
    },
    /// Two switches that exclude each other.
    #[error("model '{name}': {why}")]
    Conflict {
        /// What the user typed.
        name: String,
        /// Why the switches cannot go together.
        why: String,
    },
}

/// A lumped-parameter ODE model x' = f(x, p) with directly observed states.
///
/// Jacobians have a finite-difference default so a new model works at once;
/// override [`Model::jacobians`] with exact derivatives for fast, exact
/// sensitivities (and check them against [`fd_jacobians`]).
pub trait Model: Send + Sync {
    /// Canonical name (e.g. `truth`, `design+radial-damping`).
    fn name(&self) -> String;
    /// Names of the state components, in order.
    fn state_names(&self) -> &'static [&'static str];
    /// Parameters in the order of the `p` slices everywhere.
    fn parameters(&self) -> Vec<ParamSpec>;
    /// Right-hand side: `dx = f(x, p)`.
    fn rhs(&self, x: &[f64], p: &[f64], dx: &mut [f64]);
    /// Which state a recorded channel (`stretch_m`, `angle_rad`) observes.
    fn observed_state(&self, channel: Channel) -> Option<usize>;
    /// Row-major `df/dx` (n x n) and `df/dp` (n x n_p).
    fn jacobians(&self, x: &[f64], p: &[f64], dfdx: &mut [f64], dfdp: &mut [f64]) {
        fd_jacobians(self, x, p, dfdx, dfdp);
    }
    /// The state whose sign switches a discontinuous term of the model, if it
    /// has one (the pivot velocity of dry friction, MODEL.md's `sgn(theta')`).
    /// With [`crate::sim::DryFriction::Switched`], [`crate::sim::simulate`]
    /// integrates its exact law: the term's sign held between switches it
    /// locates, sticking included. [`Model::rhs`] stays the model's smooth law.
    fn switched_state(&self) -> Option<usize> {
        None
    }
    /// The right-hand side with the switched term's sign held at `sign`
    /// (-1, 0 or +1) instead of the smooth law of [`Model::rhs`].
    fn rhs_switched(&self, x: &[f64], p: &[f64], _sign: f64, dx: &mut [f64]) {
        self.rhs(x, p, dx);
    }
    /// Jacobians of [`Model::rhs_switched`] (the held sign does not depend on the state).
    fn jacobians_switched(
        &self,
        x: &[f64],
        p: &[f64],
        _sign: f64,
        dfdx: &mut [f64],
        dfdp: &mut [f64],
    ) {
        self.jacobians(x, p, dfdx, dfdp);
    }
    /// [`Model::jacobians`] (`sign: None`) or [`Model::jacobians_switched`]
    /// (`Some(sign)`) where only the `df/dp` columns of `wanted` (indices into
    /// `p`) are read: a model may skip the others (left zero). The simulator's
    /// sensitivities ask for the fitted parameters only.
    fn jacobians_wanted(
        &self,
        x: &[f64],
        p: &[f64],
        sign: Option<f64>,
        wanted: &[usize],
        dfdx: &mut [f64],
        dfdp: &mut [f64],
    ) {
        let _ = wanted;
        match sign {
            Some(sign) => self.jacobians_switched(x, p, sign, dfdx, dfdp),
            None => self.jacobians(x, p, dfdx, dfdp),
        }
    }
    /// Where a marker `marker_m` [m] beyond the end of the model's spring is, for
    /// camera-tracked runs, with `d(x, y)/dx` (2 x n, row-major) and `d(x, y)/dp`
    /// (2 x n_p) written into the slices. `None`: the model has no such point.
    fn marker_position(
        &self,
        _x: &[f64],
        _p: &[f64],
        _marker_m: f64,
        _d_state: &mut [f64],
        _d_params: &mut [f64],
    ) -> Option<MarkerPosition> {
        None
    }
    /// Total mechanical energy, when the model defines one (used by tests and reports).
    fn energy(&self, _x: &[f64], _p: &[f64]) -> Option<f64> {
        None
    }
    /// Power the model's friction and drag dissipate [W], when it defines an
    /// energy: along every solution dE/dt = -dissipated_power (tests check it).
    fn dissipated_power(&self, _x: &[f64], _p: &[f64]) -> Option<f64> {
        None
    }
    /// Number of states.
    fn n_states(&self) -> usize {
        self.state_names().len()
    }
    /// Index of a parameter by name.
    fn param_index(&self, name: &str) -> Option<usize> {
        self.parameters().iter().position(|s| s.name == name)
    }
}

/// Central finite-difference Jacobians of `model.rhs`, step `h_j = 1e-6 max(|v_j|, 1e-3)`
/// (relative step near the cube root of machine epsilon is too coarse here: the
/// default is for models without exact derivatives, the tests use it to check them).
pub fn fd_jacobians<M: Model + ?Sized>(
    model: &M,
    x: &[f64],
    p: &[f64],
    dfdx: &mut [f64],
    dfdp: &mut [f64],
) {
    fd_jacobians_with_step(model, 1e-6, x, p, dfdx, dfdp)
}

/// [`fd_jacobians`] with the relative step `rel`: `h_j = rel max(|v_j|, 1e-3)`
/// (a test of a stiff term may want a larger step than the default's).
pub fn fd_jacobians_with_step<M: Model + ?Sized>(
    model: &M,
    rel: f64,
    x: &[f64],
    p: &[f64],
    dfdx: &mut [f64],
    dfdp: &mut [f64],
) {
    let n = x.len();
    let np = p.len();
    let mut fp = vec![0.0; n];
    let mut fm = vec![0.0; n];
    let mut xs = x.to_vec();
    for j in 0..n {
        let h = rel * x[j].abs().max(1e-3);
        xs[j] = x[j] + h;
        model.rhs(&xs, p, &mut fp);
        xs[j] = x[j] - h;
        model.rhs(&xs, p, &mut fm);
        xs[j] = x[j];
        for i in 0..n {
            dfdx[i * n + j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    let mut ps = p.to_vec();
    for j in 0..np {
        let h = rel * p[j].abs().max(1e-3);
        ps[j] = p[j] + h;
        model.rhs(x, &ps, &mut fp);
        ps[j] = p[j] - h;
        model.rhs(x, &ps, &mut fm);
        ps[j] = p[j];
        for i in 0..n {
            dfdp[i * np + j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
}
