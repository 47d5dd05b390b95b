//! The run driver (role: source): [`simulate`] checks the scenario, builds the contact model,
//! the rail roughness grids and the simulated wheels, then walks the sample grid block by
//! block — integrating every wheel's 2-DOF model over the block, rendering each sensor's
//! signal, building the messages — and hands them to the sink in nondecreasing log-time
//! order; at the end it computes the [`Truth`]. SI units; see the module `sim` for the physics.

use super::messages::{self, Clock};
use super::roughness::{self, Grid, Ring};
use super::sensors::{self, Block};
use super::truth::{passages, wayside};
use super::{frequency_fixed, signatures};
use super::{
    rng_stream, section_idx, side_idx, side_of, ContactModel, Motion, Result, Scenario, SimMessage,
    Timed, Truth, STREAM_CORRUGATION, STREAM_RAIL, STREAM_WHEEL,
};
use crate::config::{Line, Side};
use rand::Rng;
use std::f64::consts::PI;

/// One simulated wheel.
pub(super) struct Channel {
    pub wheelset: u16,
    pub side: Side,
    pub offset_m: f64,
    x: [f64; 4],
    u_prev: f64,
    wheel: Option<Ring>,
    /// This block's axle-box (wheel) acceleration, m/s².
    pub wheel_accel: Vec<f64>,
    /// This block's rail acceleration under the wheel, m/s²; only for wheels on the side of a
    /// rail sensor.
    pub rail_accel: Option<Vec<f64>>,
}

/// Runs the scenario on the line, hands every message to `sink` in nondecreasing log-time
/// order and returns the truth. Fails on an invalid scenario (before any message) or when the
/// sink fails.
pub fn simulate(
    line: &Line,
    scenario: &Scenario,
    sink: &mut dyn FnMut(Timed) -> Result<()>,
) -> Result<Truth> {
    let (start_m, end_m) = scenario.check(line)?;
    let vehicle = &line.vehicle;
    let model = ContactModel::new(vehicle, &scenario.track)
        .map_err(|m| scenario.err("track.p2_frequency_hz", m))?;
    let fs = scenario.sample_rate_hz;
    let os = scenario.oversample;
    let h = 1.0 / (fs * os as f64);
    let disc = model.discretise(h);
    let motion = Motion::new(&scenario.speed_profile, start_m, end_m);
    let mut duration = motion.duration_s();
    if let Some(d) = scenario.duration_s {
        duration = duration.min(d);
    }
    let n_samples = ((duration * fs).round() as u64).max(1);
    let offsets = &vehicle.wheelset_offsets_m;
    let max_offset = offsets.last().copied().unwrap_or(0.0);
    let circ = vehicle.wheel_circumference_m();
    let seed = scenario.seed;

    // Rail roughness grids, one per side.
    let dx = scenario.roughness.grid_mm * 1e-3;
    let x_end = motion.at(n_samples as f64 / fs + 0.01).0;
    let x_lo = start_m - max_offset - 2.0;
    let x_hi = x_end + 2.0;
    let n_grid = ((x_hi - x_lo) / dx).ceil() as usize + 4;
    let mut rails = [Grid::zeros(x_lo, dx, n_grid), Grid::zeros(x_lo, dx, n_grid)];
    let mut broadband_rms_um = None;
    if let Some(b) = &scenario.roughness.broadband {
        for (i, g) in rails.iter_mut().enumerate() {
            let mut rng = rng_stream(seed, STREAM_RAIL + i as u64);
            roughness::fill_broadband(&mut g.values, dx, b, &mut rng);
        }
        broadband_rms_um = Some(roughness::broadband_variance(b).sqrt() * 1e6);
    }
    let mut rng_c = rng_stream(seed, STREAM_CORRUGATION);
    for c in &scenario.roughness.corrugation {
        let si = section_idx(line, &c.section);
        let s = &line.sections[si];
        let side = side_of(line, si, c.rail);
        let phase = rng_c.gen::<f64>() * 2.0 * PI;
        roughness::add_corrugation(
            &mut rails[side_idx(side)],
            s.start_m,
            s.end_m,
            c.wavelength_mm * 1e-3,
            c.amplitude_um * 1e-6,
            c.taper_m,
            phase,
        );
    }

    // Wheels to simulate: every axle-box sensor's wheel, and every wheel on a rail sensor's side.
    let sig = &scenario.vehicle_signatures;
    let mut wanted: Vec<(u16, Side, bool)> = Vec::new();
    let mut want = |k: u16, side: Side, rail: bool| {
        if let Some(w) = wanted.iter_mut().find(|w| w.0 == k && w.1 == side) {
            w.2 |= rail;
        } else {
            wanted.push((k, side, rail));
        }
    };
    for s in &scenario.sensors.axle_box {
        want(s.wheelset, s.side.side(), false);
    }
    for s in &scenario.sensors.rail {
        for k in 1..=offsets.len() as u16 {
            want(k, s.side.side(), true);
        }
    }
    wanted.sort_by_key(|w| (w.0, side_idx(w.1)));
    let mut rng_w = rng_stream(seed, STREAM_WHEEL);
    let mut channels: Vec<Channel> = Vec::new();
    for &(k, side, need_rail) in &wanted {
        let wheel = signatures::wheel_ring(sig, k, side, circ, dx, &mut rng_w);
        channels.push(Channel {
            wheelset: k,
            side,
            offset_m: offsets[k as usize - 1],
            x: [0.0; 4],
            u_prev: 0.0,
            wheel,
            wheel_accel: Vec::new(),
            rail_accel: need_rail.then(Vec::new),
        });
    }
    let gear = signatures::gear(
        sig,
        vehicle.gear_teeth,
        circ,
        dx,
        offsets.len() as u16,
        &mut rng_w,
    );
    let mut ffs = frequency_fixed::states(line, scenario);

    let (mut sensors, truth_sensors) = sensors::sensors(scenario, &channels, &motion, max_offset);

    let clock = Clock::new(scenario);
    let (t0_ns, lat_ns) = (clock.t0_ns, clock.lat_ns);

    let chunk = scenario.chunk_len as u64;
    let n_blocks = n_samples.div_ceil(chunk);
    let n_pos = (duration * scenario.position_rate_hz).floor() as u64 + 1;
    let mut pos_j = 0u64;
    let mut n_accel = 0u64;
    let mut n_position = 0u64;
    let mut cursor = motion.cursor();
    let mut x_lead: Vec<f64> = Vec::with_capacity(chunk as usize);
    let block_dt = chunk as f64 / fs;
    let mut out: Vec<Timed> = Vec::new();
    let mut samples = vec![0f64; chunk as usize];

    let position_msg = |j: u64| messages::position(&clock, line, scenario, &motion, j);

    for b in 0..n_blocks {
        let n0 = b * chunk;
        let len = (chunk.min(n_samples - n0)) as usize;
        x_lead.clear();
        for c in channels.iter_mut() {
            c.wheel_accel.clear();
            if let Some(r) = c.rail_accel.as_mut() {
                r.clear();
            }
        }
        // Integrate the wheels over this block.
        for i in 0..len {
            let n = n0 + i as u64;
            let xl;
            if n == 0 {
                xl = start_m;
                for c in channels.iter_mut() {
                    let xk = xl - c.offset_m;
                    let u =
                        rails[side_idx(c.side)].at(xk) + c.wheel.as_ref().map_or(0.0, |w| w.at(xk));
                    c.x = model.equilibrium(u);
                    c.u_prev = u;
                }
            } else {
                let mut x_sub = 0.0;
                for sub in 1..=os as u64 {
                    let t = ((n - 1) * os as u64 + sub) as f64 * h;
                    x_sub = cursor.at(t).0;
                    for c in channels.iter_mut() {
                        let xk = x_sub - c.offset_m;
                        let u = rails[side_idx(c.side)].at(xk)
                            + c.wheel.as_ref().map_or(0.0, |w| w.at(xk));
                        disc.step(&mut c.x, c.u_prev, u);
                        c.u_prev = u;
                    }
                }
                xl = x_sub;
            }
            x_lead.push(xl);
            for c in channels.iter_mut() {
                c.wheel_accel.push(disc.wheel_accel(&c.x, c.u_prev));
                if let Some(r) = c.rail_accel.as_mut() {
                    r.push(disc.rail_accel(&c.x, c.u_prev));
                }
            }
        }
        // Frequency-fixed multipliers at the block's end.
        let t_block0 = n0 as f64 / fs;
        let ff_next: Vec<(f64, f64)> = ffs
            .iter_mut()
            .map(|f| {
                f.advance(block_dt);
                f.multiplier()
            })
            .collect();

        let last_ns = clock.t_ns(n0 + len as u64 - 1);
        let horizon = t0_ns + last_ns + lat_ns;
        while pos_j < n_pos {
            let t = pos_j as f64 / scenario.position_rate_hz;
            if t0_ns + (t * 1e9).round() as u64 + lat_ns > horizon {
                break;
            }
            if let Some(m) = position_msg(pos_j) {
                out.push(m);
            }
            pos_j += 1;
        }

        let block = Block {
            n0,
            t0_s: t_block0,
            fs,
            x_lead: &x_lead,
            channels: &channels,
            gear: gear.as_ref(),
            ffs: &ffs,
            ff_next: &ff_next,
            line,
        };
        for s in sensors.iter_mut() {
            if !s.render(&block, &mut samples[..len]) {
                continue;
            }
            if let Some(m) = messages::accel(&clock, s, &samples[..len], n0, t_block0, fs) {
                out.push(m);
            }
        }
        for (f, next) in ffs.iter_mut().zip(ff_next) {
            f.m_prev = next;
        }
        out.sort_by_key(|m| m.log_time_ns);
        for m in out.drain(..) {
            match m.msg {
                SimMessage::Accel(_) => n_accel += 1,
                SimMessage::Position(_) => n_position += 1,
            }
            sink(m)?;
        }
    }
    while pos_j < n_pos {
        if let Some(m) = position_msg(pos_j) {
            n_position += 1;
            sink(m)?;
        }
        pos_j += 1;
    }

    let passages = passages(line, scenario, &model, &motion, start_m, duration);
    let wayside_passages = wayside(line, scenario, &model, &motion);
    Ok(Truth {
        line_id: line.line_id.clone(),
        seed,
        start_time_ns: t0_ns,
        sample_rate_hz: fs,
        chunk_len: scenario.chunk_len,
        oversample: os,
        position_rate_hz: scenario.position_rate_hz,
        start_m,
        end_m: motion.at(duration).0,
        duration_s: duration,
        n_samples,
        model,
        broadband_rms_um,
        sensors: truth_sensors,
        passages,
        wayside_passages,
        n_accel_messages: n_accel,
        n_position_messages: n_position,
        damage: scenario.damage.clone(),
    })
}
