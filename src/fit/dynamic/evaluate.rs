//! Evaluating the dynamic problem: the prior rows and one run's residuals
//! and Jacobian block from the simulation and its sensitivities.

use super::*;
use crate::sim::Trajectory;

impl DynamicProblem<'_> {
    /// The priors' rows of the Jacobian: `1 / sd` in the column of the
    /// parameter each is on and `-slope / sd` in the columns it is conditioned
    /// on (none for held parameters).
    pub(super) fn prior_block(&self) -> RowBlock {
        let column_of = |param: usize| self.layout.free.iter().position(|&f| f == param);
        let mut columns: Vec<usize> = self
            .setup
            .priors
            .iter()
            .flat_map(|prior| {
                std::iter::once(prior.param)
                    .chain(prior.given.iter().map(|c| c.param))
                    .filter_map(column_of)
            })
            .collect();
        // One row per estimated camera scale, `(s - 1) / sd`.
        let scale_rows: Vec<(usize, f64)> = self
            .setup
            .scale_priors()
            .filter_map(|(ri, s)| self.layout.runs[ri].scale.map(|c| (c, s.sd)))
            .collect();
        columns.extend(scale_rows.iter().map(|&(c, _)| c));
        columns.sort_unstable();
        columns.dedup();
        let mut values = DMatrix::zeros(self.setup.n_prior_rows(), columns.len());
        for (k, &(c, sd)) in scale_rows.iter().enumerate() {
            let local = columns.binary_search(&c).expect("listed above");
            values[(self.setup.priors.len() + k, local)] = 1.0 / sd;
        }
        for (k, prior) in self.setup.priors.iter().enumerate() {
            let terms = std::iter::once((prior.param, 1.0))
                .chain(prior.given.iter().map(|c| (c.param, -c.slope)));
            for (param, coefficient) in terms {
                if let Some(c) = column_of(param) {
                    let local = columns.binary_search(&c).expect("listed above");
                    values[(k, local)] += coefficient / prior.sd;
                }
            }
        }
        RowBlock { columns, values }
    }

    /// The Jacobian columns run `ri`'s rows can be nonzero in, ascending: the
    /// shared parameters and latencies, the marker (the shared one or its
    /// bob's), its bob's own parameters, then the run's own initial state,
    /// offsets and camera scale.
    pub(super) fn run_columns(&self, ri: usize) -> Vec<usize> {
        let block = &self.layout.runs[ri];
        let mut columns: Vec<usize> = (0..self.layout.free.len()).collect();
        columns.extend(self.layout.latency.iter().map(|&(_, c)| c));
        columns.extend(self.marker_column(ri));
        if let Some(b) = self.setup.runs[ri].bob {
            columns.extend(self.layout.bobs[b].params.iter().map(|&(_, c)| c));
        }
        columns.extend(block.initial.iter().map(|&(_, c)| c));
        columns.extend(block.offsets.iter().flatten());
        columns.extend(block.scale);
        columns.sort_unstable();
        columns.dedup();
        columns
    }

    /// The marker column run `ri` sees: its bob's when the bob has its own
    /// marker, else the shared one.
    fn marker_column(&self, ri: usize) -> Option<usize> {
        match self.setup.runs[ri].bob {
            Some(b) if self.bob_has_marker(b) => self.layout.bobs[b].marker,
            _ => self.layout.marker,
        }
    }

    /// Whether bob `b` carries its own marker offset.
    pub(super) fn bob_has_marker(&self, b: usize) -> bool {
        self.setup
            .bobs
            .as_ref()
            .is_some_and(|set| set.bobs[b].marker.is_some())
    }

    /// Simulate run `ri`, write its weighted residuals into `res` and, when
    /// `want_jacobian`, return its block of the Jacobian. Returns also the
    /// simulation's right-hand-side evaluations (its cost). `p` is the run's
    /// own parameter vector (its bob's values put in); `measurement` holds
    /// the latencies of the setup's channels [s], the marker offset [m] and
    /// the camera scale.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn evaluate_run(
        &self,
        ri: usize,
        p: &[f64],
        x0: &[f64],
        offsets: &[f64],
        measurement: (&[f64], f64, f64),
        res: &mut [f64],
        want_jacobian: bool,
    ) -> Result<(usize, Option<RowBlock>), EvalFailure> {
        let run = &self.setup.runs[ri];
        let columns = self.run_columns(ri);
        // Local column of each global one this run touches.
        let mut local = vec![usize::MAX; self.layout.n];
        for (k, &c) in columns.iter().enumerate() {
            local[c] = k;
        }
        let rows = res.len();
        let mut values = DMatrix::zeros(if want_jacobian { rows } else { 0 }, columns.len());
        let mut cols: Vec<&mut [f64]> = if want_jacobian {
            values.as_mut_slice().chunks_mut(rows).collect()
        } else {
            vec![]
        };
        let n_free = self.layout.free.len();
        // Sensitivities to the shared free parameters, then to the run's bob's
        // own (the same model slots, its values), then to the initial state.
        let bob_cols: Vec<(usize, usize)> = match (run.bob, &self.setup.bobs) {
            (Some(b), Some(set)) => self.layout.bobs[b]
                .params
                .iter()
                .map(|&(j, c)| (set.params[j], c))
                .collect(),
            _ => vec![],
        };
        let mut sens_params = self.layout.free.clone();
        sens_params.extend(bob_cols.iter().map(|&(slot, _)| slot));
        let spec = SensitivitySpec {
            params: sens_params.clone(),
            initial_state: true,
        };
        // A shared column whose slot this run's bob overrides does not move
        // this run (the bob's own value stands there).
        let shared: Vec<usize> = (0..n_free)
            .filter(|&c| {
                let slot = self.layout.free[c];
                run.bob.is_none() || !self.setup.bobs.iter().any(|set| set.params.contains(&slot))
            })
            .collect();
        let times = &run.time_s[..self.used[ri]];
        let tol = Tolerances {
            max_steps: self
                .tol
                .max_steps
                .min(self.tol.step_budget.steps(times.len())),
            ..self.tol
        };
        let traj = simulate(
            self.model,
            p,
            x0,
            times[0],
            times,
            &tol,
            want_jacobian.then_some(&spec),
        )
        .map_err(|e| EvalFailure::new(format!("run {}: {e}", run.name)))?;
        let (delays, marker, scale) = measurement;
        let mut writer = RunRows {
            model: self.model,
            traj: &traj,
            p,
            offsets,
            marker,
            scale,
            marker_col: self.marker_column(ri),
            n_times: times.len(),
            n_states: self.model.n_states(),
            n_free,
            n_sens: sens_params.len(),
            sens_params,
            local,
            shared,
            bob_cols,
            block: &self.layout.runs[ri],
            want_jacobian,
            row: 0,
            x: vec![0.0; self.model.n_states()],
        };
        for (ci, ch) in run.channels.iter().enumerate() {
            match ch.observes {
                Observation::State(s) => {
                    let lat = self.setup.latency.iter().position(|l| l.channel == ch.name);
                    let delay = lat.map(|i| {
                        let column = self
                            .layout
                            .latency
                            .iter()
                            .find(|(j, _)| *j == i)
                            .map(|(_, c)| *c);
                        (delays[i], column)
                    });
                    writer.state_rows(ci, ch, s, delay, res, &mut cols);
                }
                Observation::MarkerX | Observation::MarkerY => {
                    writer.camera_rows(ci, ch, res, &mut cols)?;
                }
            }
        }
        if res.iter().any(|r| !r.is_finite()) {
            return Err(EvalFailure::new(format!(
                "run {}: non-finite prediction",
                run.name
            )));
        }
        let block = want_jacobian.then_some(RowBlock { columns, values });
        Ok((traj.stats.rhs_evals, block))
    }
}

/// What one run's rows are written from: its trajectory and parameters, and
/// where each of its Jacobian columns lands in the run's block. `row` is the
/// next residual row; channels write theirs in turn.
struct RunRows<'r> {
    model: &'r dyn Model,
    traj: &'r Trajectory,
    p: &'r [f64],
    offsets: &'r [f64],
    /// The marker offset [m] and the camera scale the run sees.
    marker: f64,
    scale: f64,
    marker_col: Option<usize>,
    /// Output times (samples per channel).
    n_times: usize,
    n_states: usize,
    n_free: usize,
    /// Simulated sensitivity columns to parameters: the shared free ones,
    /// then the run's bob's own (model slots); the initial state follows.
    sens_params: Vec<usize>,
    n_sens: usize,
    /// Local column of each global one (`usize::MAX` where the run has none).
    local: Vec<usize>,
    /// The shared free columns that move this run.
    shared: Vec<usize>,
    /// The run's bob's own parameters: (model slot, column).
    bob_cols: Vec<(usize, usize)>,
    block: &'r RunBlock,
    want_jacobian: bool,
    row: usize,
    /// Scratch: the state at one output time.
    x: Vec<f64>,
}

impl RunRows<'_> {
    /// Load the state at output `k` into `self.x`.
    fn load_state(&mut self, k: usize) {
        for i in 0..self.n_states {
            self.x[i] = self.traj.state(k, i);
        }
    }

    /// Write the Jacobian entries every channel's row has: the model's
    /// columns (shared parameters, the bob's own, the initial state) from
    /// `sens`, the prediction's sensitivity to a simulated column, and the
    /// channel's offset.
    #[inline]
    fn write_model_columns(
        &self,
        cols: &mut [&mut [f64]],
        ci: usize,
        w: f64,
        sens: impl Fn(usize) -> f64,
    ) {
        let row = self.row;
        for &c in &self.shared {
            cols[self.local[c]][row] = -w * sens(c);
        }
        for (j, &(_, c)) in self.bob_cols.iter().enumerate() {
            cols[self.local[c]][row] = -w * sens(self.n_free + j);
        }
        for &(i, c) in &self.block.initial {
            cols[self.local[c]][row] = -w * sens(self.n_sens + i);
        }
        if let Some(c) = self.block.offsets[ci] {
            cols[self.local[c]][row] = -w;
        }
    }

    /// The rows of camera channel `ci`: y = h_axis(x(t), p, a) + pivot
    /// offset; its sensitivity is dh/dx S + dh/dp (chain rule through the
    /// state sensitivities), and dh/da along the axis.
    fn camera_rows(
        &mut self,
        ci: usize,
        ch: &ChannelData,
        res: &mut [f64],
        cols: &mut [&mut [f64]],
    ) -> Result<(), EvalFailure> {
        let (n_states, n_p) = (self.n_states, self.p.len());
        let axis = usize::from(ch.observes == Observation::MarkerY);
        let w = 1.0 / ch.sigma;
        let (marker, scale) = (self.marker, self.scale);
        let mut dh_dx = vec![0.0; 2 * n_states];
        let mut dh_dp = vec![0.0; 2 * n_p];
        for k in 0..self.n_times {
            self.load_state(k);
            let pos = self
                .model
                .marker_position(&self.x, self.p, marker, &mut dh_dx, &mut dh_dp)
                .ok_or_else(|| {
                    EvalFailure::new(format!(
                        "model {} has no camera-tracked point for channel {}",
                        self.model.name(),
                        ch.name
                    ))
                })?;
            let h = if axis == 0 { pos.x_m } else { pos.y_m };
            // The tracker's lengths are `scale` times the true ones.
            res[self.row] = (ch.values[k] - scale * h - self.offsets[ci]) * w;
            if self.want_jacobian {
                let hx = &dh_dx[axis * n_states..(axis + 1) * n_states];
                let traj = self.traj;
                let (n_sens, sens_params) = (self.n_sens, &self.sens_params);
                let sens = |col: usize| -> f64 {
                    let mut v: f64 = (0..n_states)
                        .map(|i| hx[i] * traj.sensitivity(k, i, col))
                        .sum();
                    if col < n_sens {
                        v += dh_dp[axis * n_p + sens_params[col]];
                    }
                    scale * v
                };
                self.write_model_columns(cols, ci, w, sens);
                if let Some(c) = self.marker_col {
                    cols[self.local[c]][self.row] = -w * scale * pos.d_marker[axis];
                }
                if let Some(c) = self.block.scale {
                    cols[self.local[c]][self.row] = -w * h;
                }
            }
            self.row += 1;
        }
        Ok(())
    }

    /// The rows of channel `ci`, which reads state `s`; `delay` is its
    /// latency [s] and that latency's column, when it has one.
    fn state_rows(
        &mut self,
        ci: usize,
        ch: &ChannelData,
        s: usize,
        delay: Option<(f64, Option<usize>)>,
        res: &mut [f64],
        cols: &mut [&mut [f64]],
    ) {
        let (n_states, n_p) = (self.n_states, self.p.len());
        let w = 1.0 / ch.sigma;
        let d = delay.map_or(0.0, |(d, _)| d);
        let d_col = delay.and_then(|(_, c)| c);
        let mut f = vec![0.0; n_states];
        let mut fx = vec![0.0; n_states * n_states];
        let mut fp = vec![0.0; n_states * n_p];
        for k in 0..self.n_times {
            // A late sensor shows x_s(t - d) = x_s - d f_s + d^2/2 (f_x f)_s + O(d^3).
            let (mut predicted, mut dy_dd) = (self.traj.state(k, s), 0.0);
            if delay.is_some() {
                self.load_state(k);
                self.model.rhs(&self.x, self.p, &mut f);
                self.model.jacobians(&self.x, self.p, &mut fx, &mut fp);
                let second: f64 = (0..n_states).map(|i| fx[s * n_states + i] * f[i]).sum();
                predicted += -d * f[s] + 0.5 * d * d * second;
                dy_dd = -f[s] + d * second;
            }
            predicted += self.offsets[ci];
            res[self.row] = (ch.values[k] - predicted) * w;
            if self.want_jacobian {
                // d/dtheta of x_s - d f_s(x(theta), p) is S_s - d (f_x S + f_p)_s;
                // the d^2 term's derivative (relative size d^2 omega^2 / 2 < 1e-3
                // at 5 ms) is left out of the Jacobian, not of the prediction.
                let traj = self.traj;
                let (n_sens, sens_params) = (self.n_sens, &self.sens_params);
                let (fx, fp) = (&fx, &fp);
                let sens = |col: usize| -> f64 {
                    let mut v = traj.sensitivity(k, s, col);
                    if d != 0.0 {
                        let mut fs: f64 = (0..n_states)
                            .map(|i| fx[s * n_states + i] * traj.sensitivity(k, i, col))
                            .sum();
                        if col < n_sens {
                            fs += fp[s * n_p + sens_params[col]];
                        }
                        v -= d * fs;
                    }
                    v
                };
                self.write_model_columns(cols, ci, w, sens);
                if let Some(c) = d_col {
                    cols[self.local[c]][self.row] = -w * dy_dd;
                }
            }
            self.row += 1;
        }
    }
}
