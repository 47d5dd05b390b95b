//! Contact geometry of the coupled model for every section of a line (no eigen-solve):
//! `cargo run --release --example contact_geometry -- LINE.yaml`.
use corrmon::config::{Libraries, Line};
use corrmon::fe::model::{build_model, ModelOptions};
use corrmon::modes;

fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: contact_geometry LINE.yaml");
    let libs = Libraries::builtin().expect("built-in libraries");
    let line = Line::load(std::path::Path::new(&path), &libs).expect("line");
    for s in &line.sections {
        let inputs = match modes::section_inputs(&line.vehicle, s) {
            Ok(i) => i,
            Err(e) => {
                println!("{}: {e}", s.id);
                continue;
            }
        };
        let t = std::time::Instant::now();
        match build_model(&inputs, &ModelOptions::default()) {
            Ok(m) => {
                println!(
                    "{}: {} DOF, built in {:.1} s, wheelset shift {:+.2} mm, roll {:+.5} rad",
                    s.id,
                    m.n_dof,
                    t.elapsed().as_secs_f64(),
                    m.rigid.lateral_shift * 1e3,
                    m.rigid.roll
                );
                for c in &m.summary {
                    println!(
                        "  {:?} ({}): x {:+.1} mm, angle {:+.1}°, r {:.2} mm, N {:.1} kN, k_H {:.3e}",
                        c.side,
                        s.rail_for_side(modes::config_side(c.side)),
                        c.position[0] * 1e3,
                        c.contact_angle_deg,
                        c.rolling_radius_m * 1e3,
                        c.normal_load_n * 1e-3,
                        c.hertz_stiffness_n_per_m
                    );
                }
            }
            Err(e) => println!("{}: {e}", s.id),
        }
    }
}
