//! Wall-clock budgets of long loops (bootstrap replicates, a plan's Monte-Carlo
//! check, verdict-check's realisations), kept the way the integrator keeps its
//! own (`sim::time_budget`): the clock is read as the work goes, and the loop
//! stops with an error, never a partial answer, once the budget is spent.
//! Before that, the loop's cost is projected from its first batch (or from a
//! cost the caller measured), and a loop that would overrun is refused right
//! away, saying how long it would take.

use rayon::prelude::*;
use std::time::Instant;

/// A wall-clock budget counted from a start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    start: Instant,
    seconds: f64,
}

/// A loop that would run, or ran, past its budget.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what}: {projected_s:.0} s of work against a time budget of {budget_s:.0} s ({done} of {total} done)")]
pub struct OverBudget {
    /// What the loop does, e.g. "200 bootstrap refits".
    pub what: String,
    /// Projected seconds of the whole loop from its start.
    pub projected_s: f64,
    /// The budget [s].
    pub budget_s: f64,
    /// Items done when it stopped (0: refused before work).
    pub done: usize,
    /// Items asked for (0: a loop of open length, stopped as it ran).
    pub total: usize,
}

impl OverBudget {
    /// A budget that would let the loop finish: the projection with a margin,
    /// rounded up to ten seconds (the figure a message suggests).
    pub fn suggested_budget_s(&self) -> f64 {
        (self.projected_s * 1.5 / 10.0).ceil() * 10.0
    }
}

impl Budget {
    /// `seconds` from now.
    pub fn new(seconds: f64) -> Self {
        Self {
            start: Instant::now(),
            seconds,
        }
    }

    /// `seconds` from `start` (e.g. a command's start).
    pub fn since(start: Instant, seconds: f64) -> Self {
        Self { start, seconds }
    }

    /// The budget [s].
    pub fn seconds(&self) -> f64 {
        self.seconds
    }

    /// The instant the budget is spent: a fit inside the loop is given it
    /// ([`crate::fit::LmOptions::deadline`]) so that one slow refit cannot
    /// carry the loop past the budget before the clock is next read.
    pub fn deadline(&self) -> Instant {
        self.start + std::time::Duration::from_secs_f64(self.seconds.max(0.0))
    }

    /// Seconds spent since the start.
    pub fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// Refuse `total` items of `seconds_each` (run `parallel` at a time) when
    /// they would end past the budget.
    pub fn refuse_projection(
        &self,
        what: &str,
        total: usize,
        seconds_each: f64,
        parallel: usize,
    ) -> Result<(), OverBudget> {
        let rounds = total.div_ceil(parallel.max(1)) as f64;
        let projected_s = self.elapsed() + rounds * seconds_each;
        if projected_s > self.seconds {
            return Err(self.over(what, projected_s, 0, total));
        }
        Ok(())
    }

    /// An error once the budget is spent, for a loop of open length (`done`
    /// steps so far; `total` 0: not known in advance).
    pub fn spent(&self, what: &str, done: usize) -> Result<(), OverBudget> {
        if self.elapsed() > self.seconds {
            return Err(self.over(what, self.elapsed(), done, 0));
        }
        Ok(())
    }

    fn over(&self, what: &str, projected_s: f64, done: usize, total: usize) -> OverBudget {
        OverBudget {
            what: what.to_string(),
            projected_s,
            budget_s: self.seconds,
            done,
            total,
        }
    }

    /// `f(0..total)` in parallel batches of the pool's width. After the
    /// first batch the whole loop is projected from it and refused when it
    /// would overrun; after every batch the clock is read and the loop stops
    /// once the budget is spent. Results are in index order and do not
    /// depend on the batching (`f` is given its index, e.g. for its seed).
    pub fn par_map<T: Send>(
        &self,
        what: &str,
        total: usize,
        f: impl Fn(usize) -> T + Sync,
    ) -> Result<Vec<T>, OverBudget> {
        let width = rayon::current_num_threads().max(1);
        let mut out = Vec::with_capacity(total);
        let mut first = true;
        while out.len() < total {
            let from = out.len();
            let to = (from + width).min(total);
            let batch_start = self.elapsed();
            out.extend((from..to).into_par_iter().map(&f).collect::<Vec<T>>());
            let batch_s = self.elapsed() - batch_start;
            let remaining = (total - out.len()).div_ceil(width) as f64;
            let projected_s = self.elapsed() + remaining * batch_s;
            if first && projected_s > self.seconds {
                return Err(self.over(what, projected_s, out.len(), total));
            }
            first = false;
            // Also after the last batch: its refits were given the budget's
            // end as a deadline, so a batch that ran past it holds refits cut
            // short, and the loop's answer would be a partial one.
            if self.elapsed() > self.seconds {
                return Err(self.over(what, projected_s, out.len(), total));
            }
        }
        Ok(out)
    }
}

/// Seconds of a dynamic fit per recorded sample and per decision variable
/// (each adds a sensitivity to every integration step), measured on the
/// reference machine: datasets/craig-2017's free-1 (12 002 samples) fitted by
/// the truth model takes about 1.2 s.
const FIT_SECONDS_PER_SAMPLE_AND_VARIABLE: f64 = 7e-6;

/// The profile-likelihood intervals cost a few fit times (2.4 to 10 on
/// craig-2017; the upper end of the usual range).
const PROFILE_FIT_TIMES: f64 = 4.0;

/// Up-front estimate of a fit's wall-clock time [s] from its size: `samples`
/// recorded values (rows x channels over the runs fitted), `variables`
/// estimated (parameters and per-run initial states), with or without the
/// profile intervals. The integration is linear in the record's length, so is
/// this estimate; it is a rough one (a factor of two either way), used to
/// refuse before work a fit that would take far longer than asked.
pub fn fit_seconds(samples: usize, variables: usize, profiles: bool) -> f64 {
    let fit = samples as f64 * (variables + 1) as f64 * FIT_SECONDS_PER_SAMPLE_AND_VARIABLE;
    if profiles {
        fit * (1.0 + PROFILE_FIT_TIMES)
    } else {
        fit
    }
}

/// An investigation's cost in [`fit_seconds`] of the hierarchy's fullest
/// model to every run: `springid bench --investigate datasets/craig-2017`
/// measures a 22 s median on the reference machine, 1.7 times that estimate
/// (its ~30 fits are mostly of smaller models, on part of the runs, and the
/// screenings are short); twice that leaves a margin for a slower machine.
const INVESTIGATION_FIT_TIMES: f64 = 4.0;

/// Up-front estimate of an investigation's wall-clock time [s] from the
/// size of its data (as [`fit_seconds`], for the hierarchy's fullest model),
/// as rough as that one: used to refuse before work an investigation that
/// would take far longer than asked.
pub fn investigation_seconds(samples: usize, variables: usize) -> f64 {
    INVESTIGATION_FIT_TIMES * fit_seconds(samples, variables, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loop_within_its_budget_gives_every_result_in_order() {
        let b = Budget::new(60.0);
        let v = b.par_map("squares", 37, |i| i * i).unwrap();
        assert_eq!(v, (0..37).map(|i| i * i).collect::<Vec<_>>());
    }

    #[test]
    fn a_loop_that_would_overrun_is_stopped_after_its_first_batch() {
        // 40 ms an item, 200 items: at least 8 s (more on fewer threads)
        // against a 0.5 s budget.
        let b = Budget::new(0.5);
        let started = Instant::now();
        let e = b
            .par_map("sleeps", 200, |_| {
                std::thread::sleep(std::time::Duration::from_millis(40))
            })
            .unwrap_err();
        assert!(started.elapsed().as_secs_f64() < 0.5, "it ran on");
        assert!(e.projected_s > 0.5 && e.done > 0 && e.done < 200, "{e:?}");
        assert!(e.suggested_budget_s() >= e.projected_s);
    }

    #[test]
    fn a_projection_past_the_budget_is_refused_before_work() {
        let b = Budget::new(30.0);
        assert!(b.refuse_projection("fits", 10, 1.0, 2).is_ok());
        let e = b.refuse_projection("fits", 1000, 1.0, 2).unwrap_err();
        assert!((e.projected_s - 500.0).abs() < 1.0 && e.done == 0, "{e:?}");
    }
}
