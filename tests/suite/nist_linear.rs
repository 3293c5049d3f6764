//! NIST StRD linear regression: certified values reproduced to the stated LRE.

use std::path::Path;

use springid::calib::nist::{nist_linear_table, render_lre_table};

fn dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/nist")
}

#[test]
fn nist_linear_lre_bars() {
    let rows = nist_linear_table(&dir()).expect("all StRD linear sets fit");
    println!("{}", render_lre_table(&rows));
    for r in &rows {
        // Filip (degree-10 polynomial) is held to 7 digits, everything else to 9.
        let bar = if r.dataset == "Filip" { 7.0 } else { 9.0 };
        assert!(
            r.estimate_lre >= bar,
            "{} {}: estimate LRE {:.1} < {bar}",
            r.dataset,
            r.parameter,
            r.estimate_lre
        );
        // The engine refines in double-double; measured minimum is 13.2 digits
        // (Wampler2 B3). Guard that level, well above the bars.
        assert!(
            r.estimate_lre >= 12.0,
            "{} {}: estimate LRE {:.1} regressed below 12",
            r.dataset,
            r.parameter,
            r.estimate_lre
        );
        if !r.std_dev_lre.is_nan() {
            assert!(
                r.std_dev_lre >= 12.0,
                "{} {}: std dev LRE {:.1} regressed below 12",
                r.dataset,
                r.parameter,
                r.std_dev_lre
            );
            assert!(
                r.std_dev_lre >= bar,
                "{} {}: std dev LRE {:.1} < {bar}",
                r.dataset,
                r.parameter,
                r.std_dev_lre
            );
        }
    }
}
