//! The options of an investigation and its typed results (data for `report`).

use super::*;
use crate::data::Channel;

/// Options of an investigation.
#[derive(Debug, Clone)]
pub struct InvestigateOptions {
    /// Validation runs; `None`: runs with `role = "validate"`, else the last free run.
    pub validate: Option<Vec<String>>,
    /// The verdict rule.
    pub thresholds: AdequacyThresholds,
    /// Loss of the dynamic fits (drop-outs).
    pub loss: RobustLoss,
    /// Samples that leave the signal's own course by this many noise sigmas
    /// ([`crate::signal::spikes`]) are sensor drop-outs: counted, listed and left
    /// out of the residual statistics (never out of the record or the fits,
    /// where the robust loss handles them).
    pub dropout_sigmas: f64,
    /// Level of the likelihood-ratio test that takes, swaps and drops a
    /// relaxation (see `investigate::select`).
    pub selection_level: f64,
    /// Called after each fit with a short description (progress bars).
    pub progress: Option<fn(&str)>,
    /// When no run is left to estimate from, each validation run is split in
    /// time: this share of its samples estimates, the rest validates.
    pub split_fraction: f64,
    /// How many screened relaxations of a step are fitted in full (best
    /// screening AIC first; see `investigate::candidates`); `None` fits every
    /// one (an exhaustive forward selection).
    pub fit_best_candidates: Option<usize>,
    /// Wall-clock budget: the climb reads it before every step and stops
    /// with [`InvestigateError::OverBudget`] (no partial answer) once it is
    /// spent. `None`: no limit.
    pub budget: Option<crate::budget::Budget>,
}

impl Default for InvestigateOptions {
    fn default() -> Self {
        Self {
            validate: None,
            thresholds: AdequacyThresholds::default(),
            loss: RobustLoss::Huber { scale: 3.0 },
            dropout_sigmas: 8.0,
            selection_level: SELECTION_LEVEL,
            progress: None,
            split_fraction: 0.6,
            fit_best_candidates: Some(2),
            budget: None,
        }
    }
}

/// A sensor table refitted and compared with the calibration in rig.toml.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct SensorCheck {
    /// `angle` or `stretch`.
    #[schemars(with = "String")]
    pub quantity: Coordinate,
    /// Unit of the value.
    pub unit: crate::data::SensorUnit,
    /// Fitted gain and its standard error [unit/V].
    pub gain: (f64, f64),
    /// Fitted offset and its standard error [unit].
    pub offset: (f64, f64),
    /// rig.toml's gain and offset, when it has this sensor.
    pub declared: Option<(f64, f64)>,
    /// Plain-words comparison.
    pub sentence: String,
}

/// Residual analysis of one channel of one run under one model.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ChannelReport {
    /// Channel name.
    pub channel: Channel,
    /// Statistics and verdict (drop-outs excluded).
    pub assessment: ChannelAssessment,
    /// Times [s] of the samples [`crate::signal::spikes`] flags as sensor drop-outs.
    pub dropouts: Vec<f64>,
    /// Residual spectral peaks near the model's frequencies, in words.
    pub spectral_flags: Vec<String>,
}

/// One run under one model.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct RunReport {
    /// Run name.
    pub run: String,
    /// `estimate` or `validate`.
    #[schemars(with = "String")]
    pub role: Role,
    /// Channels.
    pub channels: Vec<ChannelReport>,
}

/// A candidate relaxation scored at one step.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct Candidate {
    /// Relaxation tried.
    pub relaxation: String,
    /// AIC of the model with it: of its full fit, or (when `fitted` is false)
    /// of its screening fit, an upper bound (see `investigate::candidates`).
    pub aic: f64,
    /// Whether it was fitted in full; screened only when others ranked higher.
    pub fitted: bool,
    /// AIC change against the current model (negative is better), both at
    /// the candidate's precision and prior (its nested start).
    pub delta_aic: f64,
    /// Whether it is nested in the current model by a parameter value (its
    /// new parameters at zero reproduce it), so that its fit cannot end above
    /// it. The weighed spring's mass and the hinge are not: they may end
    /// above it as evidence, not as a failed fit (`worse-not-nested`).
    pub nested: bool,
    /// Why the climb may not take it (empty: it may): objections its fit
    /// raises that the current model's did not.
    pub refused: Vec<Objection>,
    /// The likelihood-ratio test against the current model (fitted
    /// candidates that kept their nested start).
    pub test: Option<RatioTest>,
    /// What became of it.
    pub outcome: CandidateOutcome,
    /// Relaxations of the current model it replaces: their parameters ran
    /// to where their effect is off once it was added (a swap).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub swapped_out: Vec<String>,
}

/// The step of the chosen model: the last adequate one (a model without a
/// term the backward check did not need comes after the one with it).
pub fn chosen_step(steps: &[ModelStep]) -> Option<&ModelStep> {
    steps.iter().rev().find(|s| s.adequate)
}

impl Investigation {
    /// The step of the chosen model (see [`chosen_step`]).
    pub fn chosen_step(&self) -> Option<&ModelStep> {
        chosen_step(&self.steps)
    }
}

/// One step of the climb.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct ModelStep {
    /// The model.
    pub spec: ModelSpec,
    /// The relaxation that led here (none for the design model).
    pub added: Option<String>,
    /// The relaxation the backward check removed to reach this model (the
    /// step before held it and was adequate).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub removed: Option<String>,
    /// For an adequate model: each of its relaxations tested by the backward
    /// check (every one must be needed).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub backward: Vec<super::backward::BackwardCheck>,
    /// Why: the diagnosis of the previous model that this relaxation answers.
    pub because: Vec<String>,
    /// The fit on the estimation runs.
    pub fit: FitSummary,
    /// Every run re-simulated and judged.
    pub runs: Vec<RunReport>,
    /// Adequate on every validation run.
    pub adequate: bool,
    /// The verdict in a sentence.
    pub verdict: String,
    /// Physical diagnoses of what the model misses, in words.
    pub diagnoses: Vec<String>,
    /// The same, typed.
    pub symptoms: Vec<Symptom>,
    /// Relaxations scored from this model.
    pub candidates: Vec<Candidate>,
    /// The pull test as carried into this fit (prior) and compared with it.
    pub calibration: Option<Calibration>,
    /// The dynamic estimates beside the static ones.
    pub static_beside_dynamic: Vec<StaticBesideDynamic>,
    /// What is wrong with this fit's estimates (on a bound, non-physical,
    /// contradicting the pull test).
    pub objections: Vec<Objection>,
    /// Channels where the robust loss down-weighted too many samples; when
    /// any, `fit` is the plain least-squares refit.
    pub overreach: Vec<Overreach>,
    /// AIC of the robust fit the climb compares (differs from `fit.aic`
    /// when `fit` is the plain refit).
    pub scoring_aic: f64,
    /// BIC of the same fit.
    pub scoring_bic: f64,
}

/// The best model when none is adequate, and how far it is.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct BestInadequate {
    /// Model label.
    pub model: String,
    /// Largest residual RMS over noise floor among its judged channels.
    pub noise_ratio: f64,
    /// The run-channel where it is largest.
    pub worst_channel: String,
    /// Effects its residuals point to.
    pub effects: Vec<PhysicalEffect>,
    /// Its free physical parameters with the intervals to believe: its
    /// residuals are coloured, so from the time-block sandwich covariance.
    pub estimates: Vec<MisfitEstimate>,
}

/// A parameter of an inadequate model, with the covariance that survives
/// its misfit.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct MisfitEstimate {
    /// Parameter.
    pub parameter: String,
    /// Estimate.
    pub value: f64,
    /// Unit.
    pub unit: String,
    /// The usual standard error (conditional on white residuals).
    pub std_err: Option<f64>,
    /// The time-block sandwich standard error: the one to believe.
    pub robust_std_err: Option<f64>,
    /// 95 % interval from the robust standard error.
    pub ci95_robust: Option<[f64; 2]>,
    /// Whether the last models of the climb that have it agree on it within
    /// twice their robust standard errors (robust to the misfit).
    pub stable_across_models: bool,
}

/// One row of the assumption audit.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct AuditRow {
    /// The simplifying assumption (the documents' words).
    pub assumption: String,
    /// How it was tested.
    pub test: String,
    /// The evidence.
    pub evidence: String,
    /// `holds`, `fails` or `untested`.
    #[schemars(with = "String")]
    pub outcome: AuditOutcome,
}

/// What the audit found for an assumption.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AuditOutcome {
    /// The climb kept the assumption: no relaxation of it was needed.
    Holds,
    /// The climb relaxed it.
    Fails,
    /// Nothing in these data tests it.
    Untested,
}

impl AuditOutcome {
    /// The word in the reports and the JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            AuditOutcome::Holds => "holds",
            AuditOutcome::Fails => "fails",
            AuditOutcome::Untested => "untested",
        }
    }
}

impl std::fmt::Display for AuditOutcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Predicted and measured series kept for the report's figures (not serialised).
#[derive(Debug, Clone)]
pub struct RunSeries {
    /// Run name.
    pub run: String,
    /// Role.
    pub role: Role,
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// Per channel: name, measured, and predictions keyed by model label.
    pub channels: Vec<SeriesChannel>,
}

/// One channel of a [`RunSeries`].
#[derive(Debug, Clone)]
pub struct SeriesChannel {
    /// Channel name.
    pub name: Channel,
    /// Measured values.
    pub measured: Vec<f64>,
    /// Predictions keyed by model label.
    pub predicted: BTreeMap<String, Vec<f64>>,
}

/// The whole decision trail.
#[derive(Debug, Clone, Serialize, schemars::JsonSchema)]
pub struct Investigation {
    /// Dataset: the name of its folder (rig.toml's `name` is `provenance.rig_name`).
    pub dataset: String,
    /// Dataset description.
    pub description: String,
    /// Runs that estimate.
    pub estimation_runs: Vec<String>,
    /// Runs held out.
    pub validation_runs: Vec<String>,
    /// Sensor tables.
    pub sensors: Vec<SensorCheck>,
    /// Pull test.
    pub pull_test: Option<PullFit>,
    /// Robust pull-test fit (outliers down-weighted), beside the default.
    pub pull_test_robust: Option<PullFit>,
    /// Decay runs.
    pub decays: Vec<DecayResult>,
    /// The climb, in order.
    pub steps: Vec<ModelStep>,
    /// Runs split in time into an estimating and a validating part.
    pub splits: Vec<TimeSplit>,
    /// After a split in time: the chosen model refitted on the whole
    /// recording, where its reported parameters come from (the held-out
    /// verdict stays the estimation segment's).
    pub final_fit: Option<final_fit::FinalFit>,
    /// Label of the simplest adequate model, if any.
    pub chosen: Option<String>,
    /// With no adequate model: the closest one.
    pub best_inadequate: Option<BestInadequate>,
    /// The conclusion in words.
    pub conclusion: String,
    /// Estimates of the chosen model whose interval excludes their value in
    /// an adequate model the data could not tell from it (see
    /// `investigate::dependence`); read `ci95_across_models` for them.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub model_dependence: Vec<super::dependence::ModelDependence>,
    /// The verdict rule in words.
    pub rule: String,
    /// Assumption audit.
    pub audit: Vec<AuditRow>,
    /// Things that did not work (a decay run the analysis could not read, ...).
    pub notes: Vec<String>,
    /// Provenance.
    pub provenance: BTreeMap<String, String>,
    /// SHA-256 of the inputs.
    pub input_sha256: BTreeMap<String, String>,
    /// How much fitting the climb did.
    pub work: ClimbWork,
    /// Series for figures.
    #[serde(skip)]
    pub series: Vec<RunSeries>,
    /// The analysed channel of each decay run, for figures.
    #[serde(skip)]
    pub decay_signals: Vec<DecaySignal>,
    /// The two directions of the search (forward from the design model,
    /// backward from the fullest), which one `steps` is, and where they
    /// disagree (see `investigate::search`).
    pub directions: Vec<super::search::Direction>,
}

/// The channel a decay analysis read (for its figure).
#[derive(Debug, Clone, Default)]
pub struct DecaySignal {
    /// Run name.
    pub run: String,
    /// Sample times [s].
    pub time_s: Vec<f64>,
    /// The analysed channel (SI unit).
    pub values: Vec<f64>,
}

/// Why an investigation could not run. [`InvestigateError::kind`] says
/// whether the input was at fault (the CLI's exit 2, Python's `InputError`)
/// or the analysis could not give a result from valid input (exit 1,
/// `AnalysisError`).
#[derive(Debug, thiserror::Error)]
pub enum InvestigateError {
    /// The dataset or the options do not allow an investigation.
    #[error(transparent)]
    Input(#[from] InvestigateInputError),
    /// A fit could not start (bad input) or the solver refused its setup.
    #[error(transparent)]
    Identify(#[from] crate::fit::identify::IdentifyError),
    /// The estimation runs carry no information (pure noise, no motion).
    #[error("{0}")]
    NotIdentifiable(String),
    /// A computation failed on valid input.
    #[error(transparent)]
    Failed(#[from] InvestigateFailure),
    /// The climb ran past its time budget ([`InvestigateOptions::budget`]).
    #[error(transparent)]
    OverBudget(#[from] crate::budget::OverBudget),
}

/// What is wrong with the input of an investigation.
#[derive(Debug, thiserror::Error)]
pub enum InvestigateInputError {
    /// The verdict thresholds are out of range.
    #[error("verdict thresholds: {0}")]
    Thresholds(String),
    /// A validation run named that the dataset does not have: its name, and
    /// the runs the dataset has (comma-separated).
    #[error("no run '{0}' to validate on (the dataset has {1})")]
    NoSuchValidationRun(String, String),
    /// One recording only, and it cannot be split in time.
    #[error("no other run to estimate from, and the validation run cannot be split in time: {0}")]
    CannotSplit(String),
    /// No run to estimate from.
    #[error("no free run with both channels to estimate from (declare role = \"estimate\" in a run's TOML)")]
    NoEstimationRun,
}

/// A computation of an investigation that failed on valid input.
#[derive(Debug, thiserror::Error)]
pub enum InvestigateFailure {
    /// The fitted model could not be simulated again for its predictions.
    #[error("re-simulation failed: {0}")]
    Resimulation(String),
    /// The pull test's covariance gives no prior (not positive definite).
    #[error("pull-test prior: {0}")]
    PullTestPrior(String),
    /// The held-out run's sensitivities give no covariance to whiten with.
    #[error("no covariance for the held-out test")]
    NoHeldOutCovariance,
    /// A fitted run is not in the dataset it was fitted from.
    #[error("run {0} vanished from the dataset")]
    FittedRunMissing(String),
    /// A fitted channel is not in the run it was fitted from.
    #[error("run {run} has no channel {channel}")]
    FittedChannelMissing {
        /// Run name.
        run: String,
        /// The channel's name.
        channel: String,
    },
    /// The outputs (documents, report, figures) could not be built.
    #[error("building the outputs: {0}")]
    Outputs(String),
}

/// Whose fault an error is: it decides the exit code and the exception.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The input is at fault (exit 2; Python `InputError`).
    BadInput,
    /// Valid input, no trustworthy result (exit 1; Python `AnalysisError`).
    NoResult,
}

impl InvestigateError {
    /// Whose fault the error is.
    pub fn kind(&self) -> ErrorKind {
        use crate::fit::identify::IdentifyError;
        match self {
            // As every budget: the options asked for less time than the work takes.
            InvestigateError::Input(_) | InvestigateError::OverBudget(_) => ErrorKind::BadInput,
            InvestigateError::Identify(IdentifyError::Fit(_)) => ErrorKind::NoResult,
            InvestigateError::Identify(_) => ErrorKind::BadInput,
            InvestigateError::NotIdentifiable(_) | InvestigateError::Failed(_) => {
                ErrorKind::NoResult
            }
        }
    }
}

#[cfg(test)]
mod error_kind_tests {
    use super::*;
    use crate::fit::identify::IdentifyError;

    #[test]
    fn input_errors_are_bad_input_and_failures_are_no_result() {
        let bad = [
            InvestigateError::from(InvestigateInputError::NoEstimationRun),
            InvestigateInputError::NoSuchValidationRun("free9".into(), "free-1".into()).into(),
            InvestigateError::Identify(IdentifyError::NoRuns("none".into())),
        ];
        for e in bad {
            assert_eq!(e.kind(), ErrorKind::BadInput, "{e}");
        }
        let no_result = [
            InvestigateError::from(InvestigateFailure::Resimulation("step too small".into())),
            InvestigateFailure::NoHeldOutCovariance.into(),
            InvestigateError::NotIdentifiable("no motion".into()),
        ];
        for e in no_result {
            assert_eq!(e.kind(), ErrorKind::NoResult, "{e}");
        }
        assert_eq!(
            InvestigateError::from(InvestigateFailure::Resimulation("x".into())).to_string(),
            "re-simulation failed: x"
        );
    }
}
