//! Evaluating the dynamic problem: the prior rows and one run's residuals
//! and Jacobian block from the simulation and its sensitivities.

use super::*;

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
        let n_states = self.model.n_states();
        let n_p = p.len();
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
        let n_sens = sens_params.len();
        let spec = SensitivitySpec {
            params: sens_params.clone(),
            initial_state: true,
        };
        let marker_col = self.marker_column(ri);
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
            max_steps: self.tol.max_steps.min(crate::sim::step_budget(times.len())),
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
        let block = &self.layout.runs[ri];
        let mut row = 0;
        let mut x = vec![0.0; n_states];
        let mut f = vec![0.0; n_states];
        let mut fx = vec![0.0; n_states * n_states];
        let mut fp = vec![0.0; n_states * n_p];
        let (delays, marker, scale) = measurement;
        for (ci, ch) in run.channels.iter().enumerate() {
            let w = 1.0 / ch.sigma;
            let s = match ch.observes {
                Observation::State(s) => s,
                Observation::MarkerX | Observation::MarkerY => {
                    // Camera: y = h_axis(x(t), p, a) + pivot offset; its
                    // sensitivity is dh/dx S + dh/dp (chain rule through the
                    // state sensitivities), and dh/da along the axis.
                    let axis = usize::from(ch.observes == Observation::MarkerY);
                    let mut dh_dx = vec![0.0; 2 * n_states];
                    let mut dh_dp = vec![0.0; 2 * n_p];
                    for k in 0..times.len() {
                        for i in 0..n_states {
                            x[i] = traj.state(k, i);
                        }
                        let pos = self
                            .model
                            .marker_position(&x, p, marker, &mut dh_dx, &mut dh_dp)
                            .ok_or_else(|| {
                                EvalFailure::new(format!(
                                    "model {} has no camera-tracked point for channel {}",
                                    self.model.name(),
                                    ch.name
                                ))
                            })?;
                        let h = if axis == 0 { pos.x_m } else { pos.y_m };
                        // The tracker's lengths are `scale` times the true ones.
                        res[row] = (ch.values[k] - scale * h - offsets[ci]) * w;
                        if want_jacobian {
                            let hx = &dh_dx[axis * n_states..(axis + 1) * n_states];
                            let sens = |col: usize| -> f64 {
                                let mut v: f64 = (0..n_states)
                                    .map(|i| hx[i] * traj.sensitivity(k, i, col))
                                    .sum();
                                if col < n_sens {
                                    v += dh_dp[axis * n_p + sens_params[col]];
                                }
                                scale * v
                            };
                            for &c in &shared {
                                cols[local[c]][row] = -w * sens(c);
                            }
                            for (j, &(_, c)) in bob_cols.iter().enumerate() {
                                cols[local[c]][row] = -w * sens(n_free + j);
                            }
                            for &(i, c) in &block.initial {
                                cols[local[c]][row] = -w * sens(n_sens + i);
                            }
                            if let Some(c) = block.offsets[ci] {
                                cols[local[c]][row] = -w;
                            }
                            if let Some(c) = marker_col {
                                cols[local[c]][row] = -w * scale * pos.d_marker[axis];
                            }
                            if let Some(c) = block.scale {
                                cols[local[c]][row] = -w * h;
                            }
                        }
                        row += 1;
                    }
                    continue;
                }
            };
            let lat = self.setup.latency.iter().position(|l| l.channel == ch.name);
            let d = lat.map_or(0.0, |i| delays[i]);
            let d_col = lat.and_then(|i| {
                self.layout
                    .latency
                    .iter()
                    .find(|(j, _)| *j == i)
                    .map(|(_, c)| *c)
            });
            for k in 0..times.len() {
                // A late sensor shows x_s(t - d) = x_s - d f_s + d^2/2 (f_x f)_s + O(d^3).
                let (mut predicted, mut dy_dd) = (traj.state(k, s), 0.0);
                if lat.is_some() {
                    for i in 0..n_states {
                        x[i] = traj.state(k, i);
                    }
                    self.model.rhs(&x, p, &mut f);
                    self.model.jacobians(&x, p, &mut fx, &mut fp);
                    let second: f64 = (0..n_states).map(|i| fx[s * n_states + i] * f[i]).sum();
                    predicted += -d * f[s] + 0.5 * d * d * second;
                    dy_dd = -f[s] + d * second;
                }
                predicted += offsets[ci];
                res[row] = (ch.values[k] - predicted) * w;
                if want_jacobian {
                    // d/dtheta of x_s - d f_s(x(theta), p) is S_s - d (f_x S + f_p)_s;
                    // the d^2 term's derivative (relative size d^2 omega^2 / 2 < 1e-3
                    // at 5 ms) is left out of the Jacobian, not of the prediction.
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
                    for &c in &shared {
                        cols[local[c]][row] = -w * sens(c);
                    }
                    for (j, &(_, c)) in bob_cols.iter().enumerate() {
                        cols[local[c]][row] = -w * sens(n_free + j);
                    }
                    for &(i, c) in &block.initial {
                        cols[local[c]][row] = -w * sens(n_sens + i);
                    }
                    if let Some(c) = block.offsets[ci] {
                        cols[local[c]][row] = -w;
                    }
                    if let Some(c) = d_col {
                        cols[local[c]][row] = -w * dy_dd;
                    }
                }
                row += 1;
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
