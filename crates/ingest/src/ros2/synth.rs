//! Synthetic highway traffic as a canonical frame, for MCAP round trips, tests and the decoding
//! benchmark: an ego weaving gently along x and `n_others` vehicles in three lanes, sampled at a
//! fixed rate. Seeded, deterministic; the ego's accelerations are left to the frame builder (as
//! the MCAP reader does), the others' are analytic.

use mlcp_frame::{FrameBuilder, FrameError, RawSample, Role, TrajectoryFrame};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// `duration_s` seconds at `hz` of the ego (actor 0) and `n_others` others (ids 1..=n).
pub fn synthetic_frame(
    duration_s: f64,
    hz: f64,
    n_others: usize,
    seed: u64,
) -> Result<TrajectoryFrame, FrameError> {
    let mut rng = StdRng::seed_from_u64(seed);
    let n = (duration_s * hz).round().max(1.0) as usize;
    let mut b = FrameBuilder::with_capacity(n * (n_others + 1)).trusted();
    // Ego: x = v t, y = A sin(w t).
    let (v, a, w) = (20.0, 1.2, 0.15);
    for i in 0..n {
        let t = i as f64 / hz;
        let (vx, vy) = (v, a * w * (w * t).cos());
        b.push(RawSample {
            t,
            actor_id: 0,
            role: Role::Ego,
            x: v * t,
            y: a * (w * t).sin(),
            yaw: Some(vy.atan2(vx)),
            vx,
            vy,
            ax: None,
            ay: None,
            length: 4.7,
            width: 1.9,
            class: Default::default(),
        });
    }
    for k in 0..n_others {
        let lane = [-3.5, 0.0, 3.5][k % 3];
        let x0 = rng.gen_range(-200.0..200.0);
        let v0 = rng.gen_range(15.0..30.0);
        let (amp, freq) = (rng.gen_range(0.5..2.0), rng.gen_range(0.05..0.3));
        let (length, width) = (rng.gen_range(3.8..5.5), rng.gen_range(1.6..2.1));
        for i in 0..n {
            let t = i as f64 / hz;
            let vx = v0 + amp * (freq * t).sin();
            let ax = amp * freq * (freq * t).cos();
            let vy = 0.3 * (0.5 * freq * t).cos();
            let ay = -0.15 * freq * (0.5 * freq * t).sin();
            b.push(RawSample {
                t,
                actor_id: k as u64 + 1,
                role: Role::Other,
                x: x0 + v0 * t - amp / freq * ((freq * t).cos() - 1.0),
                y: lane + 0.6 / freq * (0.5 * freq * t).sin(),
                yaw: Some(vy.atan2(vx)),
                vx,
                vy,
                ax: Some(ax),
                ay: Some(ay),
                length,
                width,
                class: Default::default(),
            });
        }
    }
    b.finish().map(|(f, _)| f)
}
