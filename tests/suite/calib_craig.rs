//! The pull test of the shipped dataset: the linear law is rejected (the spring
//! stiffens), the cubic law recovers the true k, Ft and k3, and the hysteresis
//! between the branches is reported.

use springid::calib::pull::{fit_pull_test, PullOptions};
use springid::data::load_dataset;
use std::path::Path;

#[test]
fn craig_2017_pull_test_flags_stiffening_and_the_cubic_law_recovers_the_truth() {
    let ds = load_dataset(Path::new("datasets/craig-2017")).unwrap();
    let truth: toml::Value = std::fs::read_to_string("datasets/craig-2017/TRUTH.toml")
        .unwrap()
        .parse()
        .unwrap();
    let t = |k: &str| truth["parameters"][k].as_float().unwrap();
    let opts = PullOptions {
        rig_mass_kg: ds.rig.mass_kg,
        ..PullOptions::default()
    };
    let fit = fit_pull_test(ds.pull_test.as_ref().unwrap(), &opts).unwrap();
    assert!(
        fit.linearity.as_ref().unwrap().significant,
        "stiffening not flagged"
    );
    let c = fit.cubic.as_ref().unwrap();
    for (name, est, truth) in [
        ("k", &c.k, t("k_N_per_m")),
        ("Ft", &c.ft, t("pretension_N")),
        ("k3", &c.k3, t("k3_N_per_m3")),
    ] {
        assert!(
            est.ci_low <= truth && truth <= est.ci_high,
            "{name}: truth {truth} outside [{}, {}]",
            est.ci_low,
            est.ci_high
        );
    }
    let b = fit.branches.as_ref().unwrap();
    assert!(
        b.loop_area_j > 0.0,
        "unloading lies below loading: the loop has positive area"
    );
    // The points at zero extension bound Ft from above, they are not on the line.
    assert!(fit.n_bounds > 0 && fit.ft.value >= fit.ft_lower_bound_n);
}
