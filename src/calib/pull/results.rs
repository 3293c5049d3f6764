//! The typed results of a pull test: per-point roles, the line, the
//! linearity and hysteresis checks, the robust and errors-in-variables
//! cross-checks.

use super::*;

/// Role of a point in the fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PointRole {
    /// extension > threshold: a residual of the line
    Line,
    /// extension <= threshold: the constraint F <= Ft
    Bound,
}

/// Per-point outcome.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct PointResult {
    /// File line.
    pub line: usize,
    /// Force [N].
    pub force_n: f64,
    /// Extension [m].
    pub extension_m: f64,
    /// "load" / "unload" when the file says.
    pub direction: Option<&'static str>,
    /// Line point or bound.
    pub role: PointRole,
    /// Model force Ft + k x [N] (Ft for bounds).
    pub fitted_n: f64,
    /// F - fitted [N] (for a bound, <= 0 when the constraint holds).
    pub residual_n: f64,
    /// Internally studentised residual (line points; NaN when dof = 0).
    pub studentised: Option<f64>,
    /// Final IRLS weight (1 for plain least squares and for bounds).
    pub weight: f64,
    /// |studentised| > outlier threshold.
    pub outlier: bool,
}

/// Result of the quadratic-term test.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct LinearityTest {
    /// Curvature k2 of F = Ft + k x + k2 x^2 [N/m^2].
    pub k2: Estimate,
    /// t statistic k2 / se.
    pub t: f64,
    /// Degrees of freedom of the quadratic fit.
    pub dof: usize,
    /// Two-sided p-value.
    pub p_value: f64,
    /// p < significance.
    pub significant: bool,
    /// Plain-words verdict.
    pub verdict: String,
}

/// Separate lines for the load and unload branches.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct BranchAnalysis {
    /// Fit of the loading branch alone.
    pub load: BranchLine,
    /// Fit of the unloading branch alone.
    pub unload: BranchLine,
    /// Area between the branches over their common extension range [J]
    /// (integral of F_load - F_unload dx, trapezoid on each branch's points;
    /// positive when loading needs more force, i.e. energy is dissipated).
    pub loop_area_j: f64,
    /// Common extension range used for the area [m].
    pub common_range_m: (f64, f64),
    /// F statistic of separate lines (4 parameters) against one common line (2).
    pub f_statistic: f64,
    /// Degrees of freedom (2, n - 4).
    pub f_dof: (usize, usize),
    /// Upper-tail p-value.
    pub p_value: f64,
    /// p < significance: the branches differ.
    pub branches_differ: bool,
}

/// One branch's line (unconstrained least squares on its line points).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct BranchLine {
    /// Points on the line.
    pub n: usize,
    /// Stiffness [N/m].
    pub k: Estimate,
    /// Intercept (pre-tension) [N].
    #[serde(rename = "Ft")]
    pub ft: Estimate,
    /// Residual SD [N].
    pub residual_sd_n: f64,
}

/// Summary of the robust (Huber) fit.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct RobustSummary {
    /// Tuning constant in MAD-scale units.
    pub huber_c: f64,
    /// Final MAD scale median(|r - median r|)/0.6745 [N].
    pub scale_n: f64,
    /// IRLS iterations.
    pub iterations: usize,
    /// (file line, weight) of every point with weight < 1.
    pub downweighted: Vec<(usize, f64)>,
}

/// Deming (errors in both variables) line.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct DemingFit {
    /// Variance ratio var(force error)/var(extension error) [N^2/m^2].
    pub lambda: f64,
    /// Slope k [N/m], SE by jackknife.
    pub k: Estimate,
    /// Intercept Ft [N], SE by jackknife.
    #[serde(rename = "Ft")]
    pub ft: Estimate,
    /// True when the unconstrained intercept fell below Ft's lower bound (the
    /// pull test's `ft_lower_bound_n`), so Ft sits on the bound and k is the
    /// Deming slope through it.
    pub ft_at_bound: bool,
}

/// How the pull-test line was fitted; serialised as "least squares" or "Huber IRLS".
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PullMethod {
    /// Ordinary least squares.
    LeastSquares,
    /// Huber-robust, by iteratively reweighted least squares.
    HuberIrls,
}

impl PullMethod {
    /// Both methods.
    pub const ALL: [PullMethod; 2] = [PullMethod::LeastSquares, PullMethod::HuberIrls];

    /// The words of the JSON document and the printed table.
    pub fn as_str(self) -> &'static str {
        match self {
            PullMethod::LeastSquares => "least squares",
            PullMethod::HuberIrls => "Huber IRLS",
        }
    }
}

crate::words::word_enum!(PullMethod, "pull-test method");

/// Full pull-test result (serialises to `fits/<dataset>/calibration.json`).
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct PullFit {
    /// "least squares" or "Huber IRLS".
    pub method: PullMethod,
    /// All points.
    pub n_points: usize,
    /// Points on the line (extension > threshold).
    pub n_on_line: usize,
    /// Points used as bounds F <= Ft.
    pub n_bounds: usize,
    /// Zero-extension threshold used [m].
    pub zero_extension_m: f64,
    /// Stiffness k [N/m].
    pub k: Estimate,
    /// Pre-tension Ft [N].
    #[serde(rename = "Ft")]
    pub ft: Estimate,
    /// Lower bound on Ft implied by the data: max(0, forces of bound points) [N].
    pub ft_lower_bound_n: f64,
    /// True when Ft sits on its lower bound (constraint active). Ft is then fixed
    /// by the bound; its SE is the unconstrained one (see module code).
    pub ft_at_bound: bool,
    /// Covariance of (Ft, k): [[N^2, N^2/m], [N^2/m, N^2/m^2]].
    pub covariance: [[f64; 2]; 2],
    /// Residual SD [N].
    pub residual_sd_n: f64,
    /// R^2 (centred) of the line points.
    pub r_squared: f64,
    /// Residual degrees of freedom.
    pub dof: usize,
    /// Confidence level of the intervals.
    pub confidence: f64,
    /// Static stretch rs = (mu g - Ft)/k [m] with mu = m + m_s/2 (the bob and
    /// half the spring), delta-method SE, when a mass is given.
    pub static_stretch_m: Option<Estimate>,
    /// Mass carried at rest mu = m + m_s/2 and gravity used for rs [kg, m/s^2].
    pub static_stretch_inputs: Option<(f64, f64)>,
    /// Outlier threshold on |studentised residual|.
    pub outlier_threshold: f64,
    /// File lines of flagged outliers.
    pub outlier_lines: Vec<usize>,
    /// Robust-fit details, when robust.
    pub robust: Option<RobustSummary>,
    /// Quadratic-term test (needs >= 4 line points).
    pub linearity: Option<LinearityTest>,
    /// The cubic spring law F = Ft + k x + k3 x^3 (the dynamic models'
    /// `spring-cubic` switch), fitted to the points on the line: the k and Ft to
    /// compare with a dynamic fit when the linear law fails.
    pub cubic: Option<CubicLaw>,
    /// Load/unload analysis (when both branches have >= 2 line points).
    pub branches: Option<BranchAnalysis>,
    /// Deming line, when requested.
    pub deming: Option<DemingFit>,
    /// Clarabel's status for the constrained problem.
    pub solver_status: String,
    /// Per-point outcome, in input order.
    pub points: Vec<PointResult>,
}

/// F = Ft + k x + k3 x^3 fitted to the points on the line.
#[derive(Debug, Clone, PartialEq, Serialize, schemars::JsonSchema)]
pub struct CubicLaw {
    /// Spring constant at zero extension [N/m].
    pub k: Estimate,
    /// Pre-tension [N].
    #[serde(rename = "Ft")]
    pub ft: Estimate,
    /// Cubic coefficient [N/m^3].
    pub k3: Estimate,
    /// Residual standard deviation [N].
    pub residual_sd_n: f64,
    /// Whether k3 differs from zero at the significance level.
    pub significant: bool,
    /// Covariance of (Ft, k, k3) in N, N/m, N/m^3 products: the law carried
    /// as one correlated measurement into dynamic fits.
    pub covariance: [[f64; 3]; 3],
}
