//! The dense complex eigenvalue step alone (`fe::eigen::general_eigen`, values and vectors, one
//! core) on a state matrix exported by `fe_bench` or `corrmon modes --export-matrices`
//! (Matrix Market array format). Usage: cargo run --release --example dense_eigen_bench A.mtx
use std::io::BufRead;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .ok_or("usage: dense_eigen_bench A.mtx")?;
    let file = std::io::BufReader::new(std::fs::File::open(&path)?);
    let mut lines = file
        .lines()
        .map_while(Result::ok)
        .filter(|l| !l.starts_with('%'));
    let dims = lines.next().ok_or("no size line")?;
    let mut it = dims.split_whitespace().map(|v| v.parse::<usize>());
    let (n, m) = (it.next().ok_or("rows")??, it.next().ok_or("cols")??);
    let vals: Vec<f64> = lines
        .map(|l| l.trim().parse::<f64>())
        .collect::<Result<_, _>>()?;
    if vals.len() != n * m {
        return Err(format!("{path}: {} values for {n}x{m}", vals.len()).into());
    }
    // Matrix Market array format is column-major.
    let a = faer::Mat::<f64>::from_fn(n, m, |i, j| vals[j * n + i]);
    let t = std::time::Instant::now();
    let (lambda, _v) = corrmon::fe::eigen::general_eigen(a.as_ref(), true)?;
    println!(
        "{n}x{m}: {} eigenpairs in {:.2} s (values and vectors, residuals checked)",
        lambda.len(),
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
