//! Runs of received chunks: the samples of one stream that follow one another without a gap,
//! held as the chunks arrived (shared, never copied), and the [`Piece`]s of them that a
//! passage's segments are made of; the finite stretches of a range of samples.
//!
//! Role: storage below the assembler. Sample `i` of a run is at time `t0 + i / fs` (s,
//! relative to the run's reference time).

use std::collections::VecDeque;
use std::sync::Arc;

/// One chunk's samples as received, shared by the run and the passages that use them (the
/// assembler never copies samples; a passage's segments are copied out of these where the
/// passage is consumed, see [`Passage::materialise`]).
#[derive(Debug)]
pub(super) struct ChunkSamples {
    pub(super) samples: Vec<f32>,
    /// No NaN or infinite sample (the common case: segmenting skips the chunk).
    pub(super) finite: bool,
}

/// Samples `[offset, offset + len)` of one received chunk.
#[derive(Debug, Clone)]
pub(super) struct Piece {
    chunk: Arc<ChunkSamples>,
    offset: usize,
    pub(super) len: usize,
}

impl Piece {
    pub(super) fn samples(&self) -> &[f32] {
        &self.chunk.samples[self.offset..self.offset + self.len]
    }
}

/// A run of chunks that follow one another without a gap (may contain non-finite samples).
/// Sample `i` of the run is at time `t0 + i / fs`.
#[derive(Debug)]
pub(super) struct Run {
    pub(super) t0: f64,
    pub(super) fs: f64,
    chunks: VecDeque<Arc<ChunkSamples>>,
    /// Samples of the first chunk already pruned away.
    skip: usize,
    /// Samples in the run.
    pub(super) len: usize,
}

impl Run {
    pub(super) fn new(t0: f64, fs: f64, chunk: Arc<ChunkSamples>) -> Run {
        let len = chunk.samples.len();
        Run {
            t0,
            fs,
            chunks: VecDeque::from([chunk]),
            skip: 0,
            len,
        }
    }

    pub(super) fn extend(&mut self, chunk: Arc<ChunkSamples>) {
        self.len += chunk.samples.len();
        self.chunks.push_back(chunk);
    }

    pub(super) fn t_end(&self) -> f64 {
        self.t0 + self.len as f64 / self.fs
    }

    /// True when the run already holds exactly `samples` from time `t0` on (bit for bit, to
    /// the nearest sample): a duplicate of a chunk received before.
    pub(super) fn holds(&self, t0: f64, samples: &[f32]) -> bool {
        let i = ((t0 - self.t0) * self.fs).round();
        if !(i >= 0.0 && i as usize + samples.len() <= self.len) || samples.is_empty() {
            return false;
        }
        let i = i as usize;
        let mut k = 0;
        for p in self.pieces(i, i + samples.len()) {
            let x = p.samples();
            if x.iter()
                .zip(&samples[k..k + x.len()])
                .any(|(a, b)| a.to_bits() != b.to_bits())
            {
                return false;
            }
            k += x.len();
        }
        k == samples.len()
    }

    /// Drops the first `n` samples (at most all of them); `t0` stays the time of sample 0.
    pub(super) fn drop_front(&mut self, n: usize) {
        let n = n.min(self.len);
        self.len -= n;
        self.t0 += n as f64 / self.fs;
        self.skip += n;
        while let Some(c) = self.chunks.front() {
            if self.skip < c.samples.len() {
                break;
            }
            self.skip -= c.samples.len();
            self.chunks.pop_front();
        }
    }

    /// Samples `[i0, i1)` of the run, as pieces of the chunks that hold them.
    pub(super) fn pieces(&self, i0: usize, i1: usize) -> Vec<Piece> {
        let mut out = Vec::new();
        // Position of chunk `c`'s first sample in run indices.
        let mut start = 0usize;
        let mut skip = self.skip;
        for c in &self.chunks {
            let n = c.samples.len() - skip;
            let (a, b) = (i0.max(start), i1.min(start + n));
            if a < b {
                out.push(Piece {
                    chunk: c.clone(),
                    offset: skip + (a - start),
                    len: b - a,
                });
            }
            start += n;
            skip = 0;
            if start >= i1 {
                break;
            }
        }
        out
    }
}

/// The finite stretches of run samples `[i0, i0 + total)` held by `pieces`, as run index ranges.
pub(super) fn finite_stretches(pieces: &[Piece], i0: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut open: Option<usize> = None;
    let mut at = i0;
    for p in pieces {
        if p.chunk.finite {
            open.get_or_insert(at);
        } else {
            let x = p.samples();
            let mut k = 0;
            while k < x.len() {
                match open {
                    None => match x[k..].iter().position(|v| v.is_finite()) {
                        Some(j) => {
                            open = Some(at + k + j);
                            k += j + 1;
                        }
                        None => k = x.len(),
                    },
                    Some(s) => match first_non_finite(&x[k..]) {
                        Some(j) => {
                            if at + k + j > s {
                                out.push((s, at + k + j));
                            }
                            open = None;
                            k += j + 1;
                        }
                        None => k = x.len(),
                    },
                }
            }
        }
        at += p.len;
    }
    if let Some(s) = open {
        if at > s {
            out.push((s, at));
        }
    }
    out
}

/// The pieces of `pieces` (starting at run index `i0`) that hold run samples `[a, b)`.
pub(super) fn cut_pieces(pieces: &[Piece], i0: usize, a: usize, b: usize) -> Vec<Piece> {
    let mut out = Vec::new();
    let mut at = i0;
    for p in pieces {
        let (lo, hi) = (a.max(at), b.min(at + p.len));
        if lo < hi {
            out.push(Piece {
                chunk: p.chunk.clone(),
                offset: p.offset + (lo - at),
                len: hi - lo,
            });
        }
        at += p.len;
        if at >= b {
            break;
        }
    }
    out
}

/// Index of the first NaN or infinite value in `x`: blocks of 64 checked without branches
/// (vectorised), the position looked for only in the block that has one.
fn first_non_finite(x: &[f32]) -> Option<usize> {
    const BLOCK: usize = 64;
    const EXPONENT: u32 = 0x7f80_0000;
    for (b, block) in x.chunks(BLOCK).enumerate() {
        // A value is NaN or infinite exactly when its exponent bits are all ones, the
        // largest the mask can give (an integer maximum vectorises; a float sum would not).
        let top = block.iter().map(|v| v.to_bits() & EXPONENT).max();
        if top == Some(EXPONENT) {
            return block
                .iter()
                .position(|v| !v.is_finite())
                .map(|p| b * BLOCK + p);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blocked scan finds what a plain left-to-right scan finds: NaN, ±∞ or nothing,
    /// at every position within and across blocks, on signals of every length up to 200.
    #[test]
    fn first_non_finite_is_the_plain_scan() {
        let plain = |x: &[f32]| x.iter().position(|v| !v.is_finite());
        for n in 0..200usize {
            let base: Vec<f32> = (0..n)
                .map(|i| ((i * 37 % 101) as f32 - 50.0) * 1e3)
                .collect();
            assert_eq!(first_non_finite(&base), None, "n {n}");
            for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                for at in (0..n).step_by(7).chain(n.checked_sub(1)) {
                    let mut x = base.clone();
                    x[at] = bad;
                    if at + 70 < n {
                        x[at + 70] = f32::NAN;
                    }
                    assert_eq!(first_non_finite(&x), plain(&x), "n {n} at {at} {bad}");
                    assert_eq!(first_non_finite(&x), Some(at));
                }
            }
        }
        // The largest finite values are finite.
        assert_eq!(
            first_non_finite(&[f32::MAX, f32::MIN, f32::MIN_POSITIVE]),
            None
        );
    }

    /// A small deterministic generator for the tests below.
    fn lcg(state: &mut u64) -> u64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *state >> 33
    }

    /// A run's pieces and its finite stretches are those of the same samples held flat: random
    /// chunk sizes, non-finite values at random places (some at chunk edges, some chunks all
    /// non-finite), front drops, every range checked against a plain scan of the flat copy.
    #[test]
    fn run_pieces_and_finite_stretches_are_the_flat_ones() {
        let mut seed = 7u64;
        for case in 0..40 {
            let mut flat: Vec<f32> = Vec::new();
            let mut run: Option<Run> = None;
            let mut dropped = 0usize;
            for k in 0..(5 + case % 7) {
                let n = 1 + (lcg(&mut seed) % 40) as usize;
                let mut x: Vec<f32> = (0..n).map(|i| (flat.len() + i) as f32).collect();
                match lcg(&mut seed) % 5 {
                    0 => x.iter_mut().for_each(|v| *v = f32::NAN),
                    1 => {
                        let at = (lcg(&mut seed) as usize) % n;
                        x[at] = f32::INFINITY;
                        x[0] = f32::NAN;
                    }
                    2 => {
                        let at = (lcg(&mut seed) as usize) % n;
                        x[at] = f32::NEG_INFINITY;
                        x[n - 1] = f32::NAN;
                    }
                    _ => {}
                }
                flat.extend_from_slice(&x);
                let finite = x.iter().all(|v| v.is_finite());
                let c = Arc::new(ChunkSamples { samples: x, finite });
                match &mut run {
                    None => run = Some(Run::new(0.0, 1.0, c)),
                    Some(r) => r.extend(c),
                }
                if k == 3 {
                    let d = (lcg(&mut seed) % 30) as usize;
                    let r = run.as_mut().unwrap();
                    let d = d.min(r.len);
                    r.drop_front(d);
                    dropped += d;
                }
            }
            let r = run.unwrap();
            let live = &flat[dropped..];
            assert_eq!(r.len, live.len());
            assert_eq!(r.t0, dropped as f64);
            for _ in 0..30 {
                let i0 = (lcg(&mut seed) as usize) % (live.len() + 1);
                let i1 = i0 + (lcg(&mut seed) as usize) % (live.len() - i0 + 1);
                let pieces = r.pieces(i0, i1);
                let joined: Vec<f32> = pieces.iter().flat_map(|p| p.samples().to_vec()).collect();
                let want = &live[i0..i1];
                assert_eq!(joined.len(), want.len(), "case {case} [{i0}, {i1})");
                assert!(joined
                    .iter()
                    .zip(want)
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
                // Plain scan for the maximal finite stretches.
                let mut plain = Vec::new();
                let mut start = None;
                for (k, v) in want.iter().enumerate() {
                    match (v.is_finite(), start) {
                        (true, None) => start = Some(i0 + k),
                        (false, Some(s)) => {
                            plain.push((s, i0 + k));
                            start = None;
                        }
                        _ => {}
                    }
                }
                if let Some(s) = start {
                    plain.push((s, i1));
                }
                let got = finite_stretches(&pieces, i0);
                assert_eq!(got, plain, "case {case} [{i0}, {i1})");
                for &(a, b) in &got {
                    let cut: Vec<f32> = cut_pieces(&pieces, i0, a, b)
                        .iter()
                        .flat_map(|p| p.samples().to_vec())
                        .collect();
                    assert_eq!(cut, live[a..b].to_vec());
                }
            }
        }
    }
}
