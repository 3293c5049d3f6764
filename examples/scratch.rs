use springid::model::{Model, SpringPendulum};
use springid::sim::{simulate, Tolerances};
fn main() {
    let p = [172.8, 5.71, 1.815, 0.333, 9.81];
    let model = SpringPendulum::design();
    let times: Vec<f64> = (0..=6000).map(|i| i as f64 / 100.0).collect();
    let x0 = [0.115, 0.021, 0.0, 0.0];
    let refr = simulate(&model, &p, &x0, 0.0, &times, &Tolerances { rtol: 1e-14, atol: 1e-16, max_steps: 10_000_000 }, None).unwrap();
    for rtol in [1e-8, 1e-9, 1e-10, 1e-11, 1e-12] {
        let t0 = std::time::Instant::now();
        let a = simulate(&model, &p, &x0, 0.0, &times, &Tolerances { rtol, atol: 1e-12, max_steps: 10_000_000 }, None).unwrap();
        let dt = t0.elapsed();
        let worst = (0..times.len()).map(|k| (a.state(k,1)-refr.state(k,1)).abs().max((a.state(k,0)-refr.state(k,0)).abs())).fold(0.0, f64::max);
        println!("rtol {rtol:e}: worst {worst:e} steps {} evals {} time {:?}", a.stats.steps, a.stats.rhs_evals, dt);
    }
    let truth = SpringPendulum::truth();
    let pt = [172.8, 5.71, 0.35, 0.004, 0.002, 1.815, 0.1445, 0.333, 9.81];
    let rs = truth.static_stretch(&pt);
    let e = simulate(&truth, &pt, &[rs, 0.0, 0.0, 0.0], 0.0, &[0.0, 1.0, 5.0, 10.0], &Tolerances::default(), None).unwrap();
    println!("{:?} rs {rs}", e.states);
    let mut d = [0.0;4]; truth.rhs(&[rs,0.0,0.0,0.0], &pt, &mut d); println!("{d:?}");
}
