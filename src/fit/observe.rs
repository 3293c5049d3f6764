//! argmin observers for fits: a progress spinner on a terminal and a cost history.

use std::io::IsTerminal;
use std::sync::{Arc, Mutex};

use argmin::core::observers::Observe;
use argmin::core::{Error, State, KV};
use indicatif::{ProgressBar, ProgressStyle};

use super::LmState;

/// Drives an indicatif spinner with iteration, cost and damping while stderr is
/// a terminal; does nothing otherwise (logs, pipes, CI).
pub struct ProgressObserver {
    label: String,
    bar: Option<ProgressBar>,
    enabled: bool,
}

impl ProgressObserver {
    /// A progress observer titled `label`; active only if stderr is a terminal.
    pub fn new(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            bar: None,
            enabled: std::io::stderr().is_terminal(),
        }
    }
}

impl Observe<LmState> for ProgressObserver {
    fn observe_init(&mut self, _name: &str, state: &LmState, _kv: &KV) -> Result<(), Error> {
        if self.enabled {
            let bar = ProgressBar::new_spinner();
            if let Ok(style) = ProgressStyle::with_template("{spinner} {prefix} {msg} [{elapsed}]")
            {
                bar.set_style(style);
            }
            bar.set_prefix(self.label.clone());
            bar.set_message(format!("cost {:.6e}", state.get_cost()));
            self.bar = Some(bar);
        }
        Ok(())
    }

    fn observe_iter(&mut self, state: &LmState, kv: &KV) -> Result<(), Error> {
        if let Some(bar) = &self.bar {
            let lambda = kv.get("lambda").and_then(|v| v.get_float()).unwrap_or(0.0);
            let evals = kv
                .get("evaluations")
                .and_then(|v| v.get_uint())
                .unwrap_or(0);
            bar.set_message(format!(
                "iter {} cost {:.6e} lambda {:.2e} evals {}",
                state.get_iter() + 1,
                state.get_cost(),
                lambda,
                evals
            ));
            bar.tick();
        }
        Ok(())
    }

    fn observe_final(&mut self, state: &LmState) -> Result<(), Error> {
        if let Some(bar) = self.bar.take() {
            bar.finish_with_message(format!("done, cost {:.6e}", state.get_best_cost()));
        }
        Ok(())
    }
}

/// One row of a [`CostHistory`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, schemars::JsonSchema)]
pub struct HistoryEntry {
    /// Iteration number (0 = start point).
    pub iteration: u64,
    /// Objective `1/2 sum rho(r^2)` after that iteration.
    pub cost: f64,
    /// Damping parameter (MINPACK `par`, scaled units) used by its last trial.
    pub lambda: f64,
    /// Evaluations so far.
    pub evaluations: u64,
}

/// Records the cost per iteration. Clone it before handing it to the fit: the
/// clones share one buffer, read it with [`CostHistory::entries`].
#[derive(Debug, Clone, Default)]
pub struct CostHistory {
    entries: Arc<Mutex<Vec<HistoryEntry>>>,
}

impl CostHistory {
    /// An empty history.
    pub fn new() -> Self {
        Self::default()
    }

    /// The recorded entries so far.
    pub fn entries(&self) -> Vec<HistoryEntry> {
        match self.entries.lock() {
            Ok(g) => g.clone(),
            Err(p) => p.into_inner().clone(),
        }
    }

    fn push(&self, e: HistoryEntry) {
        match self.entries.lock() {
            Ok(mut g) => g.push(e),
            Err(p) => p.into_inner().push(e),
        }
    }
}

fn entry(iteration: u64, state: &LmState, kv: &KV) -> HistoryEntry {
    HistoryEntry {
        iteration,
        cost: state.get_cost(),
        lambda: kv.get("lambda").and_then(|v| v.get_float()).unwrap_or(0.0),
        evaluations: kv
            .get("evaluations")
            .and_then(|v| v.get_uint())
            .unwrap_or(0),
    }
}

impl Observe<LmState> for CostHistory {
    fn observe_init(&mut self, _name: &str, state: &LmState, kv: &KV) -> Result<(), Error> {
        self.push(entry(0, state, kv));
        Ok(())
    }

    fn observe_iter(&mut self, state: &LmState, kv: &KV) -> Result<(), Error> {
        self.push(entry(state.get_iter() + 1, state, kv));
        Ok(())
    }
}
