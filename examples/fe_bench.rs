//! Benchmark of the FE eigen-solver chain (issue 3, "Benchmark"): builds a representative sparse
//! model ([`rails_on_supports`]: two extruded CHN60 solid rails on discrete fastener springs
//! and dashpots to half-sleeper masses on a damped bed, ~57k DOF; the real wheelset–track model
//! replaces this function later), times assembly, LDLᵀ factorisation, all symmetric modes below
//! F_MAX (spectrum slicing, `fe::eigen::modes_below`), the projection and the dense complex
//! step; compares faer's Krylov–Schur (`krylov_schur_lowest`) on the lowest modes; exports K, M
//! (free DOFs) and the reduced state matrix A as Matrix Market, plus `meta.txt` with σ and the
//! timings, for `benches/fe_scipy.py`. All faer calls run single-threaded (`Par::Seq`, global
//! parallelism set to Seq). Usage: `cargo run --release --example fe_bench -- OUT_DIR [bays | suzhou | suzhou-coarse]`
//! (`suzhou`: the real coupled section model of the README field table instead).

use corrmon::fe::assemble::{self as asm, from_triplets, Reduction};
use corrmon::fe::eigen::{self, SliceOptions};
use corrmon::fe::projection::Projection;
use corrmon::fe::{hex, section, FeError};
use corrmon::modes::mtx;
use faer::sparse::{SparseColMat, Triplet};

mod common;
use common::cpu;

/// Stand-in for `std::time::Instant` measuring CPU seconds.
struct Instant(f64);
impl Instant {
    fn now() -> Self {
        Instant(cpu())
    }
    fn elapsed(&self) -> Cpu {
        Cpu(cpu() - self.0)
    }
}
struct Cpu(f64);
impl Cpu {
    fn as_secs_f64(&self) -> f64 {
        self.0
    }
}

type Sp = SparseColMat<usize, f64>;

const F_MAX: f64 = 2500.0;

/// A model ready for the solver: free-DOF matrices, group label per DOF (0 left rail, 1 right
/// rail, 2 support) and named friction matrices.
pub struct BenchModel {
    pub k: Sp,
    pub m: Sp,
    pub c: Sp,
    pub groups: Vec<u8>,
    pub friction: Vec<(String, Sp)>,
}

/// Two CHN60 rails (refine 1, 64-quad section; ~0.11 m hexahedra) over `bays` fastener bays
/// of 0.625 m, gauge 1.435 m; fasteners kv 40 MN/m, kl 20 MN/m, klong 10 MN/m, cv 5e4 Ns/m
/// (spread over the foot-bottom nodes of the layer), 125 kg half-sleeper blocks (3 DOF) on a
/// bed of 1e8 N/m, 8e4 Ns/m; rail ends clamped (eliminated). Friction: one contact per rail at
/// mid-length on the head crown node nearest the gauge side, Hertz 1.03e9 N/m to a rigid wheel
/// in K0 and the saturated lateral creep term −μ·k_N·s·nᵀ (μ 0.4, s lateral) as the friction
/// matrix. Numbers are representative, not a site.
pub fn rails_on_supports(bays: usize) -> Result<BenchModel, FeError> {
    let spacing = 0.625;
    let length = bays as f64 * spacing;
    let n_el = bays * 6;
    let sec = section::chn60_mesh(1)?;
    let z = asm::uniform_layers(length, n_el)?;
    let mesh = asm::extrude(&sec, &z)?;
    let (kr, mr) = asm::assemble(&mesh, &hex::Material::STEEL, hex::HexKind::Incompatible)?;
    let nr = mesh.n_dof();
    let n_sleeper = bays + 1;
    let n = 2 * nr + 3 * n_sleeper;
    let (mut tk, mut tm, mut tc) = (Vec::new(), Vec::new(), Vec::new());
    for (rail, sign) in [(0usize, 1.0f64), (1, -1.0)] {
        let off = rail * nr;
        // Right rail: mirror x → −x (sign flips the lateral DOF; K, M are invariant).
        for (a, s) in [(&kr, &mut tk), (&mr, &mut tm)] {
            let (cp, ri, val) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
            for j in 0..nr {
                for p in cp[j]..cp[j + 1] {
                    let i = ri[p];
                    let f = if (i % 3 == 0) != (j % 3 == 0) {
                        sign
                    } else {
                        1.0
                    };
                    s.push(Triplet::new(off + i, off + j, f * val[p]));
                }
            }
        }
    }
    let ymin = mesh
        .nodes
        .iter()
        .map(|p| p[1])
        .fold(f64::INFINITY, f64::min);
    let ymax = mesh
        .nodes
        .iter()
        .map(|p| p[1])
        .fold(f64::NEG_INFINITY, f64::max);
    let spring = |t: &mut Vec<Triplet<usize, usize, f64>>, i: usize, j: Option<usize>, v: f64| {
        t.push(Triplet::new(i, i, v));
        if let Some(j) = j {
            t.push(Triplet::new(j, j, v));
            t.push(Triplet::new(i, j, -v));
            t.push(Triplet::new(j, i, -v));
        }
    };
    let layers_per_bay = n_el / bays;
    for s in 0..n_sleeper {
        let layer = s * layers_per_bay;
        let sd = 2 * nr + 3 * s;
        for comp in 0..3 {
            tm.push(Triplet::new(sd + comp, sd + comp, 125.0 * 2.0));
            spring(&mut tk, sd + comp, None, 1e8);
            spring(&mut tc, sd + comp, None, 8e4);
        }
        let foot: Vec<usize> = mesh
            .layer_nodes(layer)
            .filter(|&nd| (mesh.nodes[nd][1] - ymin).abs() < 1e-9)
            .collect();
        let nf = foot.len() as f64;
        for rail in 0..2 {
            for &nd in &foot {
                for (comp, kv, cv) in [(0, 2e7, 2.5e4), (1, 4e7, 5e4), (2, 1e7, 2.5e4)] {
                    let d = rail * nr + asm::dof(nd, comp);
                    spring(&mut tk, d, Some(sd + comp), kv / nf);
                    spring(&mut tc, d, Some(sd + comp), cv / nf);
                }
            }
        }
    }
    // Contacts at mid-length.
    let mid = mesh.layer_nodes(n_el / 2);
    let crown = mid
        .filter(|&nd| (mesh.nodes[nd][1] - ymax).abs() < 1e-9)
        .max_by(|&a, &b| mesh.nodes[a][0].total_cmp(&mesh.nodes[b][0]))
        .ok_or(FeError::Sparse {
            why: "no crown node".into(),
        })?;
    let (kh, mu) = (1.03e9, 0.4);
    let mut friction = Vec::new();
    for (rail, name) in [(0usize, "left_lateral"), (1, "right_lateral")] {
        let (u, v) = (
            rail * nr + asm::dof(crown, 0),
            rail * nr + asm::dof(crown, 1),
        );
        spring(&mut tk, v, None, kh);
        friction.push((name.to_string(), vec![Triplet::new(u, v, -mu * kh)]));
    }
    let mut fixed = Vec::new();
    for rail in 0..2 {
        for layer in [0, n_el] {
            for nd in mesh.layer_nodes(layer) {
                for comp in 0..3 {
                    fixed.push(rail * nr + asm::dof(nd, comp));
                }
            }
        }
    }
    let red = Reduction::new(n, &fixed)?;
    let mut groups = vec![0u8; red.n_free()];
    for (k, &d) in red.free.iter().enumerate() {
        groups[k] = if d < nr {
            0
        } else if d < 2 * nr {
            1
        } else {
            2
        };
    }
    let full = |t: &[Triplet<usize, usize, f64>]| from_triplets(n, t).and_then(|a| red.reduce(&a));
    Ok(BenchModel {
        k: full(&tk)?,
        m: full(&tm)?,
        c: full(&tc)?,
        groups,
        friction: friction
            .into_iter()
            .map(|(s, t)| full(&t).map(|a| (s, a)))
            .collect::<Result<_, _>>()?,
    })
}

/// The real coupled wheelset–track model of the Suzhou floating-slab case (SSFST DTVI2, R 350 m
/// right curve, 120 mm cant, 50 km/h, metro B; `fe::model::build_model`), `coarse` or default
/// mesh; groups 0 left rail, 1 right rail, 2 support, 3 wheelset; the friction weights of the
/// case μ 0.4 with both wheels saturated laterally (creep direction derived), as
/// `SectionSolver::weights` computes them.
fn suzhou(coarse: bool) -> Result<(BenchModel, Vec<f64>), Box<dyn std::error::Error>> {
    use corrmon::fe::contact::{creep_direction, CreepComponent};
    use corrmon::fe::inputs::Side;
    use corrmon::fe::model::{build_model, ModelOptions};
    use corrmon::fe::substructure::Group;
    let opts = if coarse {
        ModelOptions::coarse()
    } else {
        ModelOptions::default()
    };
    let (form, vehicle) = common::suzhou_parts();
    let model = build_model(&common::suzhou_inputs(&form, &vehicle), &opts)?;
    let lat = [CreepComponent::Lateral {
        outer: Side::Right,
        sign: 1.0,
    }];
    let mut w = vec![0.0; 6];
    for (i, c) in model.contacts.iter().enumerate().take(2) {
        if let Some(s) = creep_direction(&lat, c.normal) {
            for a in 0..3 {
                w[3 * i + a] += 0.4 * s[a];
            }
        }
    }
    let groups = model
        .groups
        .iter()
        .map(|g| match g {
            Group::LeftRail => 0u8,
            Group::RightRail => 1,
            Group::Support => 2,
            Group::Wheelset => 3,
        })
        .collect();
    let friction = model
        .friction
        .iter()
        .enumerate()
        .map(|(i, k)| (format!("wheel{}_axis{}", i / 3, i % 3), k.clone()))
        .collect();
    Ok((
        BenchModel {
            k: model.k0,
            m: model.m,
            c: model.c,
            groups,
            friction,
        },
        w,
    ))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    faer::set_global_parallelism(faer::Par::Seq);
    let args: Vec<String> = std::env::args().collect();
    let out = std::path::PathBuf::from(args.get(1).map_or("target/fe_bench", |s| s.as_str()));
    let which = args.get(2).map_or("20", |s| s.as_str());
    let compare: usize = args.get(3).map_or(Ok(60), |s| s.parse())?;
    std::fs::create_dir_all(&out)?;
    let t = Instant::now();
    let (model, weights) = match which {
        "suzhou" => suzhou(false)?,
        "suzhou-coarse" => suzhou(true)?,
        bays => (rails_on_supports(bays.parse()?)?, vec![1.0, 0.0]),
    };
    let t_assembly = t.elapsed().as_secs_f64();
    let n = model.k.nrows();
    let t = Instant::now();
    let pencil = eigen::ShiftedPencil::new(&model.k, &model.m)?;
    let t_symbolic = t.elapsed().as_secs_f64();
    let w2max = (2.0 * std::f64::consts::PI * F_MAX).powi(2);
    let t = Instant::now();
    let n_below = pencil.count_below(w2max)?;
    let t_factor = t.elapsed().as_secs_f64();
    println!(
        "model: {n} free DOF, nnz(K) {}, nnz(L) {}, {n_below} modes below {F_MAX} Hz",
        model.k.val().len(),
        pencil.factor_nnz()
    );
    let t = Instant::now();
    let (modes, stats) = eigen::modes_below(&model.k, &model.m, F_MAX, SliceOptions::default())?;
    let t_modes = t.elapsed().as_secs_f64();
    println!(
        "modes_below: {} modes, {} slices, {} factorisations, {} Krylov runs",
        modes.omega2.len(),
        stats.slices.len(),
        stats.factorisations,
        stats.lanczos_runs
    );
    // Accuracy: relative residual ‖Kφ − ω²Mφ‖ / ‖ω²Mφ‖, worst over the modes.
    let worst_res = worst_residual(&model.k, &model.m, &modes);
    // faer Krylov–Schur vs slicing on the lowest `compare` modes.
    let nc = compare.min(modes.omega2.len());
    let t = Instant::now();
    let ks = corrmon::fe::reference::krylov_schur_lowest(&model.k, &model.m, nc, -1.0, 1e-10)?;
    let t_ks = t.elapsed().as_secs_f64();
    let f_c = 0.5 * (modes.freq_hz()[nc - 1] + modes.freq_hz()[nc]);
    let t = Instant::now();
    let (sl, _) = eigen::modes_below(&model.k, &model.m, f_c, SliceOptions::default())?;
    let t_sl = t.elapsed().as_secs_f64();
    // Relative to max(ω², (2π·1 Hz)²): the zero-energy modes have ω² at round-off level.
    let floor = (2.0 * std::f64::consts::PI).powi(2);
    let dev = ks
        .omega2
        .iter()
        .zip(&sl.omega2)
        .map(|(a, b)| (a - b).abs() / b.abs().max(floor))
        .fold(0.0, f64::max);
    let ks_res = worst_residual(&model.k, &model.m, &ks);
    println!(
        "lowest {nc} modes: faer Krylov-Schur {t_ks:.2} s (worst residual {ks_res:.1e}), slicing {t_sl:.2} s ({} modes, worst residual {:.1e}); max ω² difference {dev:.1e} relative (floor (2π·1 Hz)²)",
        sl.omega2.len(),
        worst_residual(&model.k, &model.m, &sl)
    );
    let t = Instant::now();
    let proj = Projection::new(
        &modes,
        &model.m,
        Some(&model.c),
        &model.friction,
        &model.groups,
    )?;
    let t_proj = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let cases = proj.solve_case(&weights, 1.0)?;
    let t_dense = t.elapsed().as_secs_f64();
    let unstable: Vec<String> = cases
        .iter()
        .filter(|c| c.mode.unstable)
        .map(|c| format!("{:.1} Hz ζ {:.4}", c.mode.freq_hz, c.mode.zeta))
        .collect();
    println!(
        "case μ 0.4, full damping, weights {weights:?}: {} modes, unstable: {unstable:?}",
        cases.len()
    );
    let a = proj.state_matrix(&weights, 1.0)?;
    mtx::save_sparse(&out.join("K.mtx"), &model.k)?;
    mtx::save_sparse(&out.join("M.mtx"), &model.m)?;
    mtx::save_dense(&out.join("A.mtx"), a.as_ref())?;
    let meta = format!(
        "n_dof {n}\nn_modes {}\nf_max_hz {F_MAX}\nsigma -1.0\nworst_residual {worst_res:e}\n\
         t_assembly {t_assembly}\nt_symbolic {t_symbolic}\nt_factor {t_factor}\nt_modes {t_modes}\n\
         t_projection {t_proj}\nt_dense {t_dense}\nn_compare {nc}\nt_krylov_schur {t_ks}\nt_slicing_compare {t_sl}\n",
        modes.omega2.len()
    );
    std::fs::write(out.join("meta.txt"), meta)?;
    let f = modes.freq_hz();
    let freqs: String = f.iter().map(|x| format!("{x:.17e}\n")).collect();
    std::fs::write(out.join("freq_faer.txt"), freqs)?;
    println!(
        "CPU times (s): assembly {t_assembly:.2}, symbolic {t_symbolic:.2}, LDLT {t_factor:.2}, modes {t_modes:.2}, projection {t_proj:.2}, dense {t_dense:.2}; worst residual {worst_res:.1e}"
    );
    Ok(())
}

/// Worst normwise backward error of the modes, ‖Kφ − ω²Mφ‖ / ((‖K‖_F + |ω²|‖M‖_F)·‖φ‖)
/// (the coupled model has zero-energy modes — the wheelset rolling — for which the relative
/// residual ‖Kφ − ω²Mφ‖/‖ω²Mφ‖ means nothing).
fn worst_residual(k: &Sp, m: &Sp, modes: &eigen::Modes) -> f64 {
    let n = k.nrows();
    let fro = |a: &Sp| a.val().iter().map(|v| v * v).sum::<f64>().sqrt();
    let (nk, nm) = (fro(k), fro(m));
    let (mut kx, mut mx) = (vec![0.0; n], vec![0.0; n]);
    let mut worst: f64 = 0.0;
    for c in 0..modes.omega2.len() {
        let x: Vec<f64> = (0..n).map(|i| modes.shapes[(i, c)]).collect();
        asm::mul_vec(k, &x, &mut kx);
        asm::mul_vec(m, &x, &mut mx);
        let w2 = modes.omega2[c];
        let r = kx
            .iter()
            .zip(&mx)
            .map(|(a, b)| (a - w2 * b).powi(2))
            .sum::<f64>()
            .sqrt();
        let xn = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        worst = worst.max(r / ((nk + w2.abs() * nm) * xn));
    }
    worst
}
