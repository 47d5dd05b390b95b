//! Building blocks of the track's supports: beam node positions over the model (ends, seats,
//! bay divisions), the tiling of slabs and ladder beams, beam points with lever arms,
//! tributary lengths, and the substructure builder with its beams and distributed spring
//! layers (CA mortar, subgrade).

use crate::fe::beam::{BeamLine, BeamSection};
use crate::fe::substructure::{Group, PointRef, Substructure};
use crate::fe::FeError;

/// Node positions of a support beam over [z0, z1]: ends, seats and `per_bay` divisions of
/// each bay, and `extra` points inside, sorted and de-duplicated (1 mm).
pub(super) fn beam_points(
    z0: f64,
    z1: f64,
    spacing: f64,
    per_bay: usize,
    extra: &[f64],
) -> Vec<f64> {
    let mut pts = vec![z0, z1];
    let n_div = (((z1 - z0) / spacing).ceil() as usize + 2) * per_bay;
    let start = (z0 / spacing).floor() * spacing;
    for k in 0..=n_div {
        let z = start + spacing * k as f64 / per_bay as f64 + 0.5 * spacing;
        if z > z0 && z < z1 {
            pts.push(z);
        }
    }
    pts.extend(extra.iter().copied().filter(|&z| z > z0 && z < z1));
    pts.sort_by(f64::total_cmp);
    pts.dedup_by(|a, b| (*a - *b).abs() < 1e-3);
    pts
}

/// Tiles [0, L] with pieces of length `piece`, one centred on `zc`; returns (start, end) cut
/// to the model.
pub(super) fn tiles(length: f64, piece: f64, zc: f64) -> Vec<(f64, f64)> {
    let mut s = zc - piece / 2.0;
    while s > 0.0 {
        s -= piece;
    }
    let mut out = Vec::new();
    while s < length - 1e-9 {
        let (a, b) = (s.max(0.0), (s + piece).min(length));
        if b - a > 1e-3 {
            out.push((a, b));
        }
        s += piece;
    }
    out
}

/// Index of the beam node nearest to `z`.
pub(super) fn nearest(line: &BeamLine, z: f64) -> usize {
    let mut best = 0;
    for (i, p) in line.nodes.iter().enumerate() {
        if (p[2] - z).abs() < (line.nodes[best][2] - z).abs() {
            best = i;
        }
    }
    best
}

/// A point of a beam node with the lever arm to `p`.
pub(super) fn beam_point(line: &BeamLine, node: usize, p: [f64; 3]) -> PointRef {
    let d = line.dofs[node];
    let c = line.nodes[node];
    PointRef::beam_node(
        [d[0], d[1], d[2]],
        [d[3], d[4], d[5]],
        [p[0] - c[0], p[1] - c[1], p[2] - c[2]],
    )
}

/// Tributary lengths of sorted points, with the segment ends as bounds.
pub(super) fn tributary(pts: &[f64]) -> Vec<f64> {
    (0..pts.len())
        .map(|i| {
            let a = if i == 0 {
                pts[0]
            } else {
                0.5 * (pts[i - 1] + pts[i])
            };
            let b = if i + 1 == pts.len() {
                pts[i]
            } else {
                0.5 * (pts[i] + pts[i + 1])
            };
            b - a
        })
        .collect()
}

pub(super) struct Builder {
    pub(super) sub: Substructure,
}

impl Builder {
    pub(super) fn grow(&mut self, n: usize, g: Group) -> usize {
        let o = self.sub.n_dof;
        self.sub.n_dof += n;
        self.sub.group.extend(std::iter::repeat_n(g, n));
        o
    }
    pub(super) fn beam(
        &mut self,
        z: &[f64],
        x: f64,
        y: f64,
        sec: &BeamSection,
    ) -> Result<BeamLine, FeError> {
        let o = self.grow(6 * z.len(), Group::Support);
        let line = BeamLine::along_axis(2, [x, y, 0.0], z, o)?;
        line.assemble(sec, [0.0, 1.0, 0.0], &mut self.sub.k, &mut self.sub.m)?;
        Ok(line)
    }
    /// Distributed layer between `a(node)` and `b(node)` points of beam nodes (b None:
    /// ground): per node tributary length ℓ, vertical kv·ℓ split at ±w/(2√3), horizontal.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn layer(
        &mut self,
        top: &BeamLine,
        y_top: f64,
        bottom: Option<(&BeamLine, f64)>,
        w: f64,
        kv: f64,
        kh: [f64; 2],
        cv: f64,
        ch: [f64; 2],
    ) {
        let zs: Vec<f64> = top.nodes.iter().map(|p| p[2]).collect();
        let trib = tributary(&zs);
        let a = w / (2.0 * 3f64.sqrt());
        for (i, &l) in trib.iter().enumerate() {
            let c = top.nodes[i];
            for s in [-1.0, 1.0] {
                let p = [c[0] + s * a, y_top, c[2]];
                let pa = beam_point(top, i, p);
                let pb = bottom.map(|(b, _)| beam_point(b, nearest(b, c[2]), p));
                self.sub.add_spring(
                    &pa,
                    pb.as_ref(),
                    [0.0, 1.0, 0.0],
                    0.5 * kv * l,
                    0.5 * cv * l,
                );
            }
            let p = [c[0], y_top, c[2]];
            let pa = beam_point(top, i, p);
            let pb = bottom.map(|(b, _)| beam_point(b, nearest(b, c[2]), p));
            self.sub
                .add_spring(&pa, pb.as_ref(), [1.0, 0.0, 0.0], kh[0] * l, ch[0] * l);
            self.sub
                .add_spring(&pa, pb.as_ref(), [0.0, 0.0, 1.0], kh[1] * l, ch[1] * l);
        }
    }
}
