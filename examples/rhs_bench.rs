//! Micro-benchmark: sparse LDLᵀ solves with 1 vs b right-hand sides on a coupled section model.
use corrmon::config::{Libraries, Side};
use corrmon::fe::eigen::ShiftedPencil;
use corrmon::fe::model::{build_model, ModelOptions, SectionInputs};
use faer::Mat;
fn main() {
    let opts = ModelOptions::coarse();
    let libs = Libraries::builtin().expect("libraries");
    let form = libs.track_forms.forms["ssfst_dtvi2"].clone();
    let vehicle = libs.vehicles.vehicles["metro_b"].clone();
    let inputs = SectionInputs {
        track_form: &form,
        vehicle: &vehicle,
        curve: Some((350.0, Side::Right)),
        superelevation_m: 0.12,
        speed_mps: 50.0 / 3.6,
    };
    let model = build_model(&inputs, &opts).expect("model");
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
