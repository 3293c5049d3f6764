//! NIST StRD nonlinear regression: every analytic Jacobian checked against central
//! differences, then all 27 problems fitted from Start 1 and Start 2 with the
//! library defaults and compared with the certified values (LRE = digits).

use std::path::PathBuf;

use nalgebra::DVector;
use springid::fit::fd;
use springid::fit::nist::{run_suite, suite_options, NistProblem, PROBLEMS, SOLVED_LRE};
use springid::fit::LeastSquaresProblem;

fn folder() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/nist")
}

#[test]
fn analytic_jacobians_match_central_differences() {
    for name in PROBLEMS {
        let p = NistProblem::from_file(&folder().join(format!("{name}.dat"))).unwrap();
        assert_eq!(p.y.len(), p.x.len());
        // Check at both starts and at the certified solution.
        for b in [&p.starts[0], &p.starts[1], &p.certified] {
            let b = DVector::from_vec(b.clone());
            let e = p.evaluate(&b, true).unwrap();
            let ja = e.jacobian.unwrap().to_dense();
            let jf = fd::jacobian(|q| p.evaluate(q, false).map(|e| e.residuals), &b, None).unwrap();
            let d = fd::check_jacobian(&ja, &jf, &e.residuals, &b);
            assert!(
                d < 1e-6,
                "{name} at {b:?}: analytic vs FD discrepancy {d:e}"
            );
        }
    }
}

#[test]
fn nist_suite_meets_accuracy_bar() {
    let report = run_suite(&folder(), &suite_options()).unwrap();
    println!("{}", report.render_text());
    assert_eq!(report.rows.len(), 54);
    let failed2: Vec<_> = report
        .rows
        .iter()
        .filter(|r| r.start == 2 && !r.solved)
        .map(|r| r.problem.clone())
        .collect();
    assert!(failed2.is_empty(), "start 2 not solved: {failed2:?}");
    assert!(
        report.solved_count(1) >= 25,
        "start 1 solved only {} (bar: 25 with >= {SOLVED_LRE} digits)",
        report.solved_count(1)
    );
    for r in report.rows.iter().filter(|r| r.solved) {
        assert!(
            r.converged,
            "{} start {} solved but not converged",
            r.problem, r.start
        );
    }
}
