//! Matrix Market export (NIST text format, <https://math.nist.gov/MatrixMarket/formats.html>)
//! of the FE matrices for the benchmark against scipy (`scipy.io.mmread`): sparse matrices as
//! `coordinate real general` (1-based indices, every stored entry, both triangles), dense ones
//! as `array real general` (column-major). Values are written with 17 significant digits, so
//! they read back bit-exactly. Units are those of the matrix (SI). Role: sink (file I/O, for
//! `corrmon modes --export-matrices` and the FE benchmark; the solver in `fe/` never writes).

use faer::sparse::SparseColMat;
use faer::MatRef;
use std::io::{self, Write};

/// Writes `a` as `coordinate real general` to `w`.
pub fn write_sparse<W: Write>(w: &mut W, a: &SparseColMat<usize, f64>) -> io::Result<()> {
    let (cp, ri, val) = (a.symbolic().col_ptr(), a.symbolic().row_idx(), a.val());
    writeln!(w, "%%MatrixMarket matrix coordinate real general")?;
    writeln!(w, "{} {} {}", a.nrows(), a.ncols(), val.len())?;
    for j in 0..a.ncols() {
        for p in cp[j]..cp[j + 1] {
            writeln!(w, "{} {} {:.16e}", ri[p] + 1, j + 1, val[p])?;
        }
    }
    Ok(())
}

/// Writes `a` as `array real general` (column-major) to `w`.
pub fn write_dense<W: Write>(w: &mut W, a: MatRef<'_, f64>) -> io::Result<()> {
    writeln!(w, "%%MatrixMarket matrix array real general")?;
    writeln!(w, "{} {}", a.nrows(), a.ncols())?;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            writeln!(w, "{:.16e}", a[(i, j)])?;
        }
    }
    Ok(())
}

/// Writes a sparse matrix to the file `path` (buffered).
pub fn save_sparse(path: &std::path::Path, a: &SparseColMat<usize, f64>) -> io::Result<()> {
    let mut f = io::BufWriter::new(std::fs::File::create(path)?);
    write_sparse(&mut f, a)?;
    f.flush()
}

/// Writes a dense matrix to the file `path` (buffered).
pub fn save_dense(path: &std::path::Path, a: MatRef<'_, f64>) -> io::Result<()> {
    let mut f = io::BufWriter::new(std::fs::File::create(path)?);
    write_dense(&mut f, a)?;
    f.flush()
}

/// Writes K₀, M, C, the friction matrices (free DOFs) and the reduced state matrix of `case`
/// of a section's model to `dir`.
pub fn export(
    solver: &crate::fe::model::SectionSolver,
    model: &crate::fe::model::Model,
    dir: &std::path::Path,
    case: &crate::fe::model::Case,
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let wr = |name: &str, a: &SparseColMat<usize, f64>| {
        save_sparse(&dir.join(name), a).map_err(|e| format!("{name}: {e}"))
    };
    wr("K.mtx", &model.k0)?;
    wr("M.mtx", &model.m)?;
    wr("C.mtx", &model.c)?;
    for (i, f) in model.friction.iter().enumerate() {
        wr(&format!("Kf_wheel{}_axis{}.mtx", i / 3, i % 3), f)?;
    }
    let a = solver
        .projection
        .state_matrix(&solver.weights(case), case.damping_scale)
        .map_err(|e| e.to_string())?;
    save_dense(&dir.join("A.mtx"), a.as_ref()).map_err(|e| format!("A.mtx: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::Triplet;

    /// Parses the text back with an independent minimal reader and compares entry by entry.
    #[test]
    fn sparse_and_dense_round_trip_exactly() {
        let t = [
            Triplet::new(0usize, 0usize, 1.0 / 3.0),
            Triplet::new(2, 0, -2.5e-17),
            Triplet::new(1, 2, 7.0e12),
        ];
        let a = SparseColMat::<usize, f64>::try_new_from_triplets(3, 3, &t).unwrap();
        let mut buf = Vec::new();
        write_sparse(&mut buf, &a).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some("%%MatrixMarket matrix coordinate real general")
        );
        assert_eq!(lines.next(), Some("3 3 3"));
        let mut got: Vec<(usize, usize, f64)> = lines
            .map(|l| {
                let f: Vec<&str> = l.split_whitespace().collect();
                (
                    f[0].parse().unwrap(),
                    f[1].parse().unwrap(),
                    f[2].parse().unwrap(),
                )
            })
            .collect();
        got.sort_by_key(|x| (x.1, x.0));
        assert_eq!(
            got,
            vec![(1, 1, 1.0 / 3.0), (3, 1, -2.5e-17), (2, 3, 7.0e12)]
        );

        let d = faer::Mat::<f64>::from_fn(2, 3, |i, j| (i as f64 + 1.0) / (j as f64 + 7.0));
        let mut buf = Vec::new();
        write_dense(&mut buf, d.as_ref()).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some("%%MatrixMarket matrix array real general")
        );
        assert_eq!(lines.next(), Some("2 3"));
        let vals: Vec<f64> = lines.map(|l| l.trim().parse().unwrap()).collect();
        for j in 0..3 {
            for i in 0..2 {
                assert_eq!(vals[j * 2 + i], d[(i, j)]);
            }
        }
    }
}
