//! The Coulomb torque's sign: the smooth law or a held sign.

/// Half-width of the Coulomb-friction regularisation `tau_c tanh(theta'/eps)` [rad/s].
///
/// MODEL.md allows a regularisation no wider than |theta'| < 1e-3 rad/s; with this
/// width the torque is at 99.93% of tau_c at 1e-3 rad/s. tanh keeps the friction
/// power `tau_c theta' tanh(theta'/eps)` non-negative, so it never adds energy, and
/// it is smooth, so the adaptive integrator passes a stop with small steps
/// instead of chattering.
pub const COULOMB_SMOOTHING_RAD_S: f64 = 2.5e-4;

/// How the Coulomb torque's sign is taken: the smooth law of [`crate::model::Model::rhs`]
/// (`tanh(theta'/eps)`), or held at -1, 0 or +1 between the located switches
/// of [`crate::model::Model::rhs_switched`] (MODEL.md's exact `sgn(theta')`).
#[derive(Debug, Clone, Copy)]
pub(super) enum DrySign {
    Smooth,
    Held(f64),
}

impl DrySign {
    /// The sign factor s and its derivative ds/dtheta' at `thd`.
    pub(super) fn at(self, thd: f64) -> (f64, f64) {
        match self {
            DrySign::Smooth => {
                let s = (thd / COULOMB_SMOOTHING_RAD_S).tanh();
                (s, (1.0 - s * s) / COULOMB_SMOOTHING_RAD_S)
            }
            DrySign::Held(s) => (s, 0.0),
        }
    }
}
