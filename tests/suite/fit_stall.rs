//! The stall rule of the bounded Levenberg-Marquardt solver
//! (`Termination::Stalled`): an integrated cost whose Jacobian (forward
//! sensitivities solved to a looser tolerance than the states, a smoothed
//! Coulomb law) promises a Gauss-Newton gain that steps cannot realise used to
//! crawl for a hundred iterations or more. The rule stops it once ten
//! iterations gain under 0.01 of chi-square while the promise is under 0.25.
//!
//! The property that makes the rule safe: the stalled point is next to the
//! optimum. Continued without the rule (and without the relative-offset stop)
//! until the tolerances end it, the fit must gain at most 0.25 of chi-square
//! and move no fitted value by more than half a standard error.

use springid::bench::hinge::{hinged_fit_bench, HINGE_MODEL};
use springid::fit::dynamic::{fit_dynamic, DynamicOptions};
use springid::fit::Termination;
use springid::model::SpringPendulum;

#[test]
fn a_stalled_fit_lies_within_half_a_standard_error_of_the_optimum() {
    let options = DynamicOptions::default();
    let (_, stalled) = hinged_fit_bench(1, 2017, &options).expect("the bench run integrates");
    assert_eq!(
        stalled.result.termination,
        Termination::Stalled,
        "the hinged bench fit (a Coulomb term, phi's initial rate) is the case the rule is for"
    );
    let model = SpringPendulum::from_name(HINGE_MODEL).expect("a known model");
    let mut onward = options.clone();
    onward.first_window_s = None;
    onward.lm.relative_offset_tol = None;
    onward.lm.max_iterations = 1000;
    let full = fit_dynamic(&model, &stalled.solved, &onward).expect("the onward fit starts");
    assert!(
        full.result.termination.was_successful(),
        "the onward fit ends at a tolerance: {:?}",
        full.result.termination
    );
    let gain = stalled.result.chi_square - full.result.chi_square;
    assert!(
        gain <= 0.25,
        "the onward fit gained {gain:.4} of chi-square (stalled {:.4}, onward {:.4})",
        stalled.result.chi_square,
        full.result.chi_square
    );
    let se = &full
        .result
        .uncertainty
        .as_ref()
        .expect("the onward fit has an uncertainty analysis")
        .standard_errors;
    let mut worst = 0.0f64;
    for (j, (a, b)) in stalled
        .result
        .parameters
        .iter()
        .zip(&full.result.parameters)
        .enumerate()
    {
        if let Some(s) = se[j] {
            worst = worst.max((a - b).abs() / s);
            assert!(
                (a - b).abs() <= 0.5 * s,
                "decision value {j}: stalled {a:e}, onward {b:e}, standard error {s:e}"
            );
        }
    }
    eprintln!(
        "stalled after {} iterations, onward {} more: gain {gain:.4} of chi-square, largest move {worst:.3} standard errors",
        stalled.total_iterations, full.total_iterations
    );
}
