//! Micro-benchmark: sparse LDLᵀ solves with 1 vs b right-hand sides on the coarse Suzhou section
//! model. `cargo run --release --example rhs_bench`.
use corrmon::fe::eigen::ShiftedPencil;
use corrmon::fe::model::{build_model, ModelOptions};
use faer::Mat;

mod common;

fn main() {
    let opts = ModelOptions::coarse();
    let (form, vehicle) = common::suzhou_parts();
    let model = build_model(&common::suzhou_inputs(&form, &vehicle), &opts).expect("model");
    let p = ShiftedPencil::new(&model.k0, &model.m).unwrap();
    let f = p.ldlt(1.0e6).unwrap();
    let n = p.n();
    println!("n {n}, factor nnz {}", p.factor_nnz());
    for b in [1usize, 2, 4, 8, 16, 32] {
        let total = 64;
        let mut x = Mat::<f64>::from_fn(n, b, |i, j| ((i * 7 + j * 13) % 17) as f64 - 8.0);
        let t = std::time::Instant::now();
        for _ in 0..total / b {
            f.solve_in_place(x.as_mut());
        }
        let dt = t.elapsed().as_secs_f64();
        println!("b {b:2}: {:.2} ms per vector", 1e3 * dt / total as f64);
    }
}
