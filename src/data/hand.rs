//! The frames of a run before a hand release, as data: what `release`
//! finds and what `Dataset` carries (a leaf, so that both can name it).

use serde::Serialize;

/// What moved the bob before its release.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum HandMotion {
    /// Nearly still (its accelerations far below what free motion there has).
    HeldStill,
    /// Moving, but not as a free pendulum (pushed or drifting).
    MovedByHand,
}

/// The frames of a run before its hand release.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct HandStart {
    /// Run name.
    pub run: String,
    /// Index of the first frame (sample) after the release: samples before it are the hand's.
    pub release_index: usize,
    /// Time of that sample [s].
    pub release_time_s: f64,
    /// What the hand did.
    pub motion: HandMotion,
    /// Largest miss of the free-motion equations in the hand's windows, in robust sigmas.
    pub largest_miss_sigmas: f64,
    /// Whether the frames were left out of the fit (false: kept, by
    /// `--keep-start` or because the run's `[initial]` gives its state).
    pub excluded: bool,
}

impl HandStart {
    /// One sentence for `check`, `import`, the fit's warnings and the report.
    pub fn sentence(&self) -> String {
        let what = match self.motion {
            HandMotion::HeldStill => "held nearly still",
            HandMotion::MovedByHand => "moved by hand",
        };
        let fate = if self.excluded {
            "left out of the fit (--keep-start keeps them)"
        } else {
            "kept"
        };
        format!(
            "run {}: the first {} samples (to t = {:.3} s) look {what} before a release: their \
             accelerations miss free motion by up to {:.0} robust sigmas; {fate}",
            self.run, self.release_index, self.release_time_s, self.largest_miss_sigmas
        )
    }
}

impl HandStart {
    /// The sentence `check` and `import` print: what `fit` and `investigate` will do.
    pub fn check_sentence(&self) -> String {
        let what = match self.motion {
            HandMotion::HeldStill => "held nearly still",
            HandMotion::MovedByHand => "moved by hand",
        };
        format!(
            "run {}: the first {} samples (to t = {:.3} s) look {what} before a release (their \
             accelerations miss free motion by up to {:.0} robust sigmas); fit and investigate \
             leave them out unless the run's [initial] gives its state (--keep-start keeps them)",
            self.run, self.release_index, self.release_time_s, self.largest_miss_sigmas
        )
    }
}
