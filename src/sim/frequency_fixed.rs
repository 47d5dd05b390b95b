//! Frequency-fixed components (role: source, part of the excitation): A·(1 + a(t))·cos(2πft +
//! φ(t)) on the axle-box sensors whose wheel runs on the component's rail while it is in its
//! section, with 0.5 m raised-cosine gates at the section ends; a(t) an Ornstein–Uhlenbeck
//! process (2 s time constant), φ(t) a random walk, both updated once per chunk and
//! interpolated linearly within it. Frequencies in rad/s internally, chainage in m, amplitudes
//! in m/s².

use super::roughness;
use super::{rng_stream, section_idx, side_of, Scenario, STREAM_FF};
use crate::config::{Line, Side};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::f64::consts::PI;

/// Length of the raised-cosine gates at the section ends, m.
const GATE_M: f64 = 0.5;

/// One frequency-fixed component during the run.
pub(super) struct FfState {
    section: usize,
    pub side: Side,
    omega: f64,
    amplitude: f64,
    wander_amp: f64,
    wander_phase: f64,
    rng: ChaCha8Rng,
    a: f64,
    phi: f64,
    /// The complex multiplier at the start of the current chunk.
    pub m_prev: (f64, f64),
}

/// The scenario's frequency-fixed components, each with its own random stream.
pub(super) fn states(line: &Line, scenario: &Scenario) -> Vec<FfState> {
    let seed = scenario.seed;
    scenario
        .frequency_fixed
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let si = section_idx(line, &f.section);
            let mut rng = rng_stream(seed, STREAM_FF + i as u64);
            let phi = rng.gen::<f64>() * 2.0 * PI;
            let mut st = FfState {
                section: si,
                side: side_of(line, si, f.rail),
                omega: 2.0 * PI * f.frequency_hz,
                amplitude: f.amplitude_mps2,
                wander_amp: f.amplitude_wander,
                wander_phase: f.phase_wander_rad_per_sqrt_s,
                rng,
                a: 0.0,
                phi,
                m_prev: (0.0, 0.0),
            };
            st.m_prev = st.multiplier();
            st
        })
        .collect()
}

impl FfState {
    /// The complex multiplier A·(1 + a)·e^{iφ} now.
    pub fn multiplier(&self) -> (f64, f64) {
        let g = self.amplitude * (1.0 + self.a);
        (g * self.phi.cos(), g * self.phi.sin())
    }

    /// Advances the amplitude and phase wander by `dt` seconds.
    pub fn advance(&mut self, dt: f64) {
        let tau = 2.0;
        let rho = (-dt / tau).exp();
        let na: f64 = self.rng.sample(StandardNormal);
        let np: f64 = self.rng.sample(StandardNormal);
        self.a = self.a * rho + self.wander_amp * (1.0 - rho * rho).sqrt() * na;
        self.phi += self.wander_phase * dt.sqrt() * np;
    }

    /// Adds this component to one block of an axle-box signal: `samples[i]` at time
    /// `t_block0 + i/fs` with the leading wheelset at `x_lead[i]` and the sensor's wheelset
    /// `offset_m` behind it; `next` is the multiplier at the block's end.
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &self,
        next: (f64, f64),
        line: &Line,
        offset_m: f64,
        x_lead: &[f64],
        t_block0: f64,
        fs: f64,
        samples: &mut [f64],
    ) {
        let len = x_lead.len();
        let sec = &line.sections[self.section];
        let x_a = x_lead[0] - offset_m;
        let x_b = x_lead[len - 1] - offset_m;
        if x_b < sec.start_m || x_a > sec.end_m {
            return;
        }
        // Phasor e^{i w t} by rotation from an exact start.
        let ph = (self.omega * t_block0).rem_euclid(2.0 * PI);
        let (mut zr, mut zi) = (ph.cos(), ph.sin());
        let (rr, ri) = ((self.omega / fs).cos(), (self.omega / fs).sin());
        let (m0, m1) = (self.m_prev, next);
        for i in 0..len {
            let xk = x_lead[i] - offset_m;
            if xk >= sec.start_m && xk <= sec.end_m {
                let g = roughness::taper(xk - sec.start_m, GATE_M)
                    * roughness::taper(sec.end_m - xk, GATE_M);
                let w = i as f64 / len as f64;
                let mr = m0.0 + w * (m1.0 - m0.0);
                let mi = m0.1 + w * (m1.1 - m0.1);
                samples[i] += g * (zr * mr - zi * mi);
            }
            let nzr = zr * rr - zi * ri;
            zi = zr * ri + zi * rr;
            zr = nzr;
        }
    }
}
