//! Linear engine properties beyond the NIST sets: weights, rank, input checks.

use nalgebra::DMatrix;
use springid::calib::linear::{
    fit_linear, fit_polynomial, polynomial_design, LinearError, LinearOptions,
};

#[test]
fn integer_weight_equals_duplicated_row() {
    // Minimising sum w_i r_i^2 with w_i = 2 is the same problem as listing row i twice.
    let x = [0.1, 0.4, 0.9, 1.3, 2.2, 2.9];
    let y = [1.05, 1.61, 2.93, 3.4, 5.9, 7.1];
    let w = [1.0, 2.0, 1.0, 3.0, 1.0, 2.0];
    let opts = LinearOptions {
        weights: Some(w.to_vec()),
        ..LinearOptions::default()
    };
    let wf = fit_polynomial(&x, &y, 1, &opts).unwrap();
    let (mut xd, mut yd) = (Vec::new(), Vec::new());
    for i in 0..x.len() {
        for _ in 0..w[i] as usize {
            xd.push(x[i]);
            yd.push(y[i]);
        }
    }
    let df = fit_polynomial(&xd, &yd, 1, &LinearOptions::default()).unwrap();
    for j in 0..2 {
        assert!((wf.estimates[j] - df.estimates[j]).abs() <= 1e-14 * df.estimates[j].abs());
    }
    assert!((wf.rss - df.rss).abs() <= 1e-13 * df.rss);
    // Leverages of a model with an intercept sum to p = 2.
    assert!((wf.leverage.iter().sum::<f64>() - 2.0).abs() < 1e-12);
}

#[test]
fn refuses_bad_designs() {
    let a = polynomial_design(&[1.0, 1.0, 1.0], 1, true);
    assert!(matches!(
        fit_linear(&a, &[1.0, 2.0, 3.0], &LinearOptions::default()),
        Err(LinearError::RankDeficient { column: 1, .. })
    ));
    let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 1.0, 1.0, 1.0, f64::NAN]);
    assert!(matches!(
        fit_linear(&a, &[1.0, 2.0, 3.0], &LinearOptions::default()),
        Err(LinearError::NonFinite {
            row: 2,
            col: Some(1)
        })
    ));
    let a = polynomial_design(&[1.0, 2.0], 2, true);
    assert!(matches!(
        fit_linear(&a, &[1.0, 2.0], &LinearOptions::default()),
        Err(LinearError::TooFewObservations { .. })
    ));
    let opts = LinearOptions {
        weights: Some(vec![1.0, 0.0, 1.0]),
        ..LinearOptions::default()
    };
    assert!(matches!(
        fit_polynomial(&[1.0, 2.0, 3.0], &[1.0, 2.0, 3.0], 1, &opts),
        Err(LinearError::BadWeight { row: 1, .. })
    ));
}
