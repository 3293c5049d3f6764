//! Simulation of a [`Model`] at the data's own sample times, with forward
//! sensitivities (variational equations) for the fitter.

pub mod dop853;
pub mod switching;

use crate::model::Model;

/// Relative and absolute tolerances; a component is accurate when its local
/// error is below `atol + rtol * |y|` (in the component's own unit). With
/// them, how a switched term (dry friction) is integrated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance (dimensionless).
    pub rtol: f64,
    /// Absolute tolerance (unit of each component).
    pub atol: f64,
    /// Give up after this many steps.
    pub max_steps: usize,
    /// The model's smooth law, or its exact limit between located switches.
    pub dry_friction: DryFriction,
    /// Stop with [`IntegrationError::TimeBudget`] at this instant (a
    /// command's time budget, [`crate::budget`]): one stiff integration
    /// inside a budgeted loop cannot carry it past the budget. Default none.
    pub deadline: Option<std::time::Instant>,
    /// Steps one integration may take, by its number of output times (see
    /// [`StepBudget`]); `max_steps` caps it too.
    pub step_budget: StepBudget,
}

/// Steps an integration with `n` output times may take: `fixed + per_output
/// n`. A well-posed run takes a few steps per sample; a stiff or blowing-up
/// trial fails quickly instead of grinding to the global cap. Proportional to
/// the record, so the worst case of every command scales with its data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepBudget {
    /// Steps allowed whatever the record's length.
    pub fixed: usize,
    /// Steps allowed per output time.
    pub per_output: usize,
}

impl StepBudget {
    /// Every integration but a ranking fit's: 300 steps per output.
    pub const DEFAULT: StepBudget = StepBudget {
        fixed: 50_000,
        per_output: 300,
    };
    /// The investigation's candidate fits: 30 steps per output, ten times
    /// what their well-posed runs take (the held-out fits that judge a model
    /// keep [`StepBudget::DEFAULT`]). A trial point whose
    /// integration needs more resolves dynamics far faster than the samples
    /// (an inertia driven to zero gives a mode without bound): its evaluation
    /// fails, and the fit steps back, instead of spending minutes on a model
    /// the data cannot inform.
    pub const RANKING: StepBudget = StepBudget {
        fixed: 2_000,
        per_output: 30,
    };

    /// The steps for `n_outputs` output times.
    pub fn steps(self, n_outputs: usize) -> usize {
        self.fixed
            .saturating_add(n_outputs.saturating_mul(self.per_output))
    }
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            rtol: 1e-9,
            atol: 1e-12,
            max_steps: 2_000_000,
            dry_friction: DryFriction::Smooth,
            deadline: None,
            step_budget: StepBudget::DEFAULT,
        }
    }
}

/// How a model's switched term ([`Model::switched_state`]: MODEL.md's
/// `tau_c sgn(theta')`) is integrated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DryFriction {
    /// The model's own smooth law ([`Model::rhs`]: `tanh(theta'/eps)`). Its
    /// trajectories, and so a fit's objective, are smooth in the parameters
    /// also where the swing comes to rest; crossing the band `|theta'| < eps`
    /// takes about 15 short steps each time.
    Smooth,
    /// The sign held between switches the integrator locates, sticking
    /// included ([`switching`]): the limit of the smooth law as eps -> 0
    /// (2e-4 rad apart over 60 s of the truth model at eps = 2.5e-4 rad/s),
    /// at about half the steps. Where a run's swing comes to rest the
    /// objective has kinks (a reversal becoming a stop), so it serves the
    /// climb's ranking fits, not fits to convergence.
    Switched,
}

/// Step budget of one integration with `n_outputs` output times, by
/// [`StepBudget::DEFAULT`].
pub fn step_budget(n_outputs: usize) -> usize {
    StepBudget::DEFAULT.steps(n_outputs)
}

/// Wall-clock allowance per step and state component [s]: a step of an
/// `n`-component system costs ~12 right-hand-side evaluations of O(n) work,
/// well under a microsecond per component on any current machine, so 10 us
/// leaves an order of magnitude for a loaded machine.
pub const SECONDS_PER_STEP_AND_COMPONENT: f64 = 10e-6;

/// Wall-clock budget of one integration of `n_components` with a step budget
/// of `max_steps` [s]: 1 s plus [`SECONDS_PER_STEP_AND_COMPONENT`] per step
/// and component. With [`step_budget`] it is proportional to the record; it
/// is reached only when the steps themselves stall (a machine swapping, a
/// right-hand side far slower than the model's), which it turns into an
/// error instead of a hang.
pub fn time_budget(max_steps: usize, n_components: usize) -> f64 {
    1.0 + SECONDS_PER_STEP_AND_COMPONENT * max_steps as f64 * n_components.max(1) as f64
}

/// Work counters of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, schemars::JsonSchema)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Right-hand-side evaluations.
    pub rhs_evals: usize,
}

/// Why an integration stopped early.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegrationError {
    /// The step size fell below round-off level: the solution is singular or blows up.
    #[error("step size underflow at t = {t} s (the solution blows up or is singular there)")]
    StepSizeUnderflow {
        /// Time reached [s].
        t: f64,
    },
    /// More steps than `max_steps`.
    #[error("more than {max_steps} steps needed (stopped at t = {t} s)")]
    TooManySteps {
        /// Time reached [s].
        t: f64,
        /// The limit.
        max_steps: usize,
    },
    /// Longer than the wall-clock budget ([`time_budget`]).
    #[error("stopped at t = {t} s after its time budget of {seconds:.1} s (the steps stalled: the machine is overloaded or the right-hand side is far slower than the model's)")]
    TimeBudget {
        /// Time reached [s].
        t: f64,
        /// The budget [s].
        seconds: f64,
    },
    /// Output times out of order or before the start.
    #[error("output times must be non-decreasing and not before the start time")]
    BadOutputTimes,
}

/// Which sensitivities to carry: `d x / d p_j` for the listed parameter indices,
/// then (optionally) `d x / d x0_i` for every initial state.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SensitivitySpec {
    /// Indices into the model's parameter vector.
    pub params: Vec<usize>,
    /// Also carry sensitivities to the initial state.
    pub initial_state: bool,
}

impl SensitivitySpec {
    /// Number of sensitivity columns for a model with `n_states` states.
    pub fn columns(&self, n_states: usize) -> usize {
        self.params.len() + if self.initial_state { n_states } else { 0 }
    }
}

/// A simulated run.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Output times [s].
    pub times: Vec<f64>,
    /// Number of states n.
    pub n_states: usize,
    /// Sensitivity columns per output time (0 without sensitivities).
    pub n_sens: usize,
    /// One row per output time, as the integrator wrote it: the `n` states, then
    /// the `n x n_sens` sensitivities row-major (`d x_i / d theta_j` at `n + i*n_sens + j`).
    rows: Vec<f64>,
    /// Integrator work.
    pub stats: Stats,
}

impl Trajectory {
    /// State `i` at output `k`.
    pub fn state(&self, k: usize, i: usize) -> f64 {
        self.rows[k * self.row_len() + i]
    }
    /// Values per output time: the states and their sensitivities.
    fn row_len(&self) -> usize {
        self.n_states * (1 + self.n_sens)
    }
    /// Series of state `i`.
    pub fn series(&self, i: usize) -> Vec<f64> {
        (0..self.times.len()).map(|k| self.state(k, i)).collect()
    }
    /// Sensitivity of state `i` at output `k` to column `j`.
    pub fn sensitivity(&self, k: usize, i: usize, j: usize) -> f64 {
        self.rows[k * self.row_len() + self.n_states + i * self.n_sens + j]
    }
}

/// Integrator work of this process so far: right-hand-side evaluations times
/// the components each evaluated (states plus sensitivities). A count that
/// machine load cannot change, for the bench: wall times on a shared machine
/// are noisy, the work is not.
static WORK: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Count one integration of `components` (states then sensitivities): every
/// evaluation computes the states; only an accepted step computes the
/// sensitivities, in its 15 stages (11, the last-same-as-first one and the 3
/// of the interpolant), so a rejected step costs the states only.
fn count_work(stats: &Stats, states: usize, components: usize) {
    let work = stats.rhs_evals * states + stats.steps * 15 * (components - states);
    WORK.fetch_add(work as u64, std::sync::atomic::Ordering::Relaxed);
}

/// Component evaluations of every simulation this process has run (see
/// [`WORK`]); differences of two readings measure a computation's work.
pub fn integrator_work() -> u64 {
    WORK.load(std::sync::atomic::Ordering::Relaxed)
}

/// Simulate `model` with parameters `p` from state `x0` at time `t0`, output at
/// `times` (non-decreasing, `>= t0`). With `sens`, integrates the variational
/// equations `S' = f_x S + f_p` alongside. Error control covers the state and,
/// at a looser tolerance, each sensitivity column (CVODES' full error control,
/// `errconS`; see [`dop853::SENSITIVITY_TOLERANCE_FACTOR`]): the sensitivities
/// of a run at rest in the smooth friction law are stiff where the state is
/// not, and riding along on the state's steps they blew up.
///
/// With [`DryFriction::Switched`] a model's switched term is integrated by
/// its exact law (see [`switching`]).
pub fn simulate(
    model: &dyn Model,
    p: &[f64],
    x0: &[f64],
    t0: f64,
    times: &[f64],
    tol: &Tolerances,
    sens: Option<&SensitivitySpec>,
) -> Result<Trajectory, IntegrationError> {
    let switched = match tol.dry_friction {
        DryFriction::Smooth => None,
        DryFriction::Switched => model.switched_state(),
    };
    run(model, p, x0, t0, times, tol, sens, switched)
}

/// The integration of [`simulate`], switched on state `switched` or smooth.
#[allow(clippy::too_many_arguments)]
fn run(
    model: &dyn Model,
    p: &[f64],
    x0: &[f64],
    t0: f64,
    times: &[f64],
    tol: &Tolerances,
    sens: Option<&SensitivitySpec>,
    switched: Option<usize>,
) -> Result<Trajectory, IntegrationError> {
    let n = model.n_states();
    assert_eq!(x0.len(), n, "initial state length");
    // The held sign of the switched term (unused by a smooth integration).
    let v = switched.unwrap_or(0);
    let sign = std::cell::Cell::new(match switched {
        Some(v) => switching::initial_sign(model, x0, p, v),
        None => 0.0,
    });
    let lead = |_, x: &[f64], dx: &mut [f64]| match switched {
        Some(v) => switching::held_rhs(model, x, p, v, sign.get(), dx),
        None => model.rhs(x, p, dx),
    };
    let ns = sens.map_or(0, |spec| spec.columns(n));
    let mut switches = switching::Switches {
        model,
        p,
        v,
        n,
        n_sens: ns,
        sign: &sign,
    };
    let no_events = switched.is_none();
    let events: &mut dyn dop853::Events = if no_events {
        &mut dop853::NoEvents
    } else {
        &mut switches
    };
    let Some(spec) = sens else {
        let mut states = vec![0.0; n * times.len()];
        let stats = dop853::integrate_with_events(
            dop853::System::whole(lead),
            t0,
            x0,
            times,
            n,
            tol,
            &mut states,
            events,
        )?;
        count_work(&stats, n, n);
        return Ok(Trajectory {
            times: times.to_vec(),
            n_states: n,
            n_sens: 0,
            rows: states,
            stats,
        });
    };

    let np = p.len();
    let dim = n + n * ns;
    let mut z0 = vec![0.0; dim];
    z0[..n].copy_from_slice(x0);
    if spec.initial_state {
        for i in 0..n {
            z0[n + i * ns + spec.params.len() + i] = 1.0;
        }
    }
    if switched.is_some() && sign.get() == 0.0 {
        // Starting stuck: the held state does not respond to its own start.
        z0[n + v * ns..n + (v + 1) * ns].fill(0.0);
    }
    let mut fx = vec![0.0; n * n];
    let mut fp = vec![0.0; n * np];
    let mut out = vec![0.0; dim * times.len()];
    let system = dop853::System {
        lead,
        rest: Some(|_, z: &[f64], ds: &mut [f64]| {
            let (x, s) = z.split_at(n);
            let held_sign = switched.map(|_| sign.get());
            model.jacobians_wanted(x, p, held_sign, &spec.params, &mut fx, &mut fp);
            let held = held_sign == Some(0.0);
            for i in 0..n {
                let row = &mut ds[i * ns..(i + 1) * ns];
                if held && i == v {
                    row.fill(0.0);
                    continue;
                }
                for (j, &pj) in spec.params.iter().enumerate() {
                    row[j] = fp[i * np + pj];
                }
                row[spec.params.len()..].fill(0.0);
                for kk in 0..n {
                    let a = fx[i * n + kk];
                    if a != 0.0 {
                        let srow = &s[kk * ns..(kk + 1) * ns];
                        for (r, v) in row.iter_mut().zip(srow) {
                            *r += a * v;
                        }
                    }
                }
            }
        }),
        rest_columns: ns,
    };
    let stats = dop853::integrate_with_events(system, t0, &z0, times, n, tol, &mut out, events)?;
    count_work(&stats, n, dim);
    Ok(Trajectory {
        times: times.to_vec(),
        n_states: n,
        n_sens: ns,
        rows: out,
        stats,
    })
}
