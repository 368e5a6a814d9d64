//! Scripted encounters for tests, benchmarks and examples: vehicles at constant speed with
//! optional braking and one smooth (half-cosine) lane change, sampled into a canonical frame.

use mlcp_frame::{FrameBuilder, FrameError, Role, Sample, TrajectoryFrame};

/// One scripted vehicle.
#[derive(Clone, Copy, Debug)]
pub struct Script {
    pub id: u64,
    pub role: Role,
    pub x0: f64,
    pub y0: f64,
    pub v0: f64,
    /// (start time, deceleration m/s²) — brakes until stopped.
    pub brake: Option<(f64, f64)>,
    /// (start time, duration, lateral displacement m).
    pub lane_change: Option<(f64, f64, f64)>,
    pub length: f64,
    pub width: f64,
}

impl Script {
    pub fn new(id: u64, x0: f64, y0: f64, v0: f64) -> Self {
        Script {
            id,
            role: if id == 0 { Role::Ego } else { Role::Other },
            x0,
            y0,
            v0,
            brake: None,
            lane_change: None,
            length: 4.5,
            width: 1.8,
        }
    }
    pub fn brake(mut self, t: f64, decel: f64) -> Self {
        self.brake = Some((t, decel));
        self
    }
    pub fn lane_change(mut self, t: f64, dur: f64, dy: f64) -> Self {
        self.lane_change = Some((t, dur, dy));
        self
    }
    pub fn role(mut self, role: Role) -> Self {
        self.role = role;
        self
    }

    /// (x, vx, ax) at `t`.
    fn longitudinal(&self, t: f64) -> (f64, f64, f64) {
        match self.brake {
            Some((tb, a)) if t > tb => {
                let stop = self.v0 / a;
                let dt = (t - tb).min(stop);
                let x = self.x0 + self.v0 * tb + self.v0 * dt - 0.5 * a * dt * dt;
                let v = self.v0 - a * dt;
                (x, v, if t - tb < stop { -a } else { 0.0 })
            }
            _ => (self.x0 + self.v0 * t, self.v0, 0.0),
        }
    }

    /// (y, vy, ay) at `t`.
    fn lateral(&self, t: f64) -> (f64, f64, f64) {
        use std::f64::consts::PI;
        match self.lane_change {
            Some((t0, dur, dy)) if t > t0 => {
                let u = ((t - t0) / dur).min(1.0);
                let y = self.y0 + dy * (1.0 - (PI * u).cos()) / 2.0;
                if u >= 1.0 {
                    return (y, 0.0, 0.0);
                }
                let w = PI / dur;
                (
                    y,
                    dy * w / 2.0 * (PI * u).sin(),
                    dy * w * w / 2.0 * (PI * u).cos(),
                )
            }
            _ => (self.y0, 0.0, 0.0),
        }
    }

    pub fn sample(&self, t: f64) -> Sample {
        let (x, vx, ax) = self.longitudinal(t);
        let (y, vy, ay) = self.lateral(t);
        let yaw = if vx.hypot(vy) > 0.5 {
            vy.atan2(vx)
        } else {
            0.0
        };
        Sample {
            t,
            actor_id: self.id,
            role: self.role,
            x,
            y,
            yaw,
            vx,
            vy,
            ax,
            ay,
            length: self.length,
            width: self.width,
        }
    }
}

/// The dense traffic of the speed benchmarks: the ego (id 0) at 30 m/s and 8 others (ids 1–8)
/// keeping pace in its lane and the lanes next to it, all inside scan's proximity box.
pub fn pace_pack() -> Vec<Script> {
    const OFFSETS: [(f64, f64); 8] = [
        (-25.0, 0.0),
        (35.0, 0.0),
        (-20.0, 3.5),
        (0.0, 3.5),
        (25.0, 3.5),
        (-15.0, -3.5),
        (5.0, -3.5),
        (45.0, -3.5),
    ];
    let mut scripts = vec![Script::new(0, 0.0, 0.0, 30.0)];
    for (i, &(dx, y)) in OFFSETS.iter().enumerate() {
        scripts.push(Script::new(i as u64 + 1, dx, y, 30.0));
    }
    scripts
}

/// Samples every script every `dt` seconds over `[0, t_end]`.
pub fn try_frame(scripts: &[Script], dt: f64, t_end: f64) -> Result<TrajectoryFrame, FrameError> {
    let n = (t_end / dt).round() as usize;
    let mut b = FrameBuilder::with_capacity(scripts.len() * (n + 1)).trusted();
    for s in scripts {
        for k in 0..=n {
            b.push_sample(s.sample(k as f64 * dt));
        }
    }
    Ok(b.finish()?.0)
}

/// [`try_frame`] for scripts known to be valid (distinct ids, positive sizes, `dt > 0`).
///
/// # Panics
/// When the scripts do not make a valid frame.
pub fn frame(scripts: &[Script], dt: f64, t_end: f64) -> TrajectoryFrame {
    try_frame(scripts, dt, t_end).expect("scripted frame is valid")
}

/// Two fixture logs of the evaluation tests: a cut-in from the left lane that ends in a collision
/// (ego 0 at 30 m/s, other 1 at 27 m/s changing lanes from 1 s over 3 s; 20 Hz, 8 s) and 360 s of
/// ordinary traffic in two lanes (10 Hz).
pub fn cut_in_and_ordinary() -> (TrajectoryFrame, TrajectoryFrame) {
    let cut = frame(
        &[
            Script::new(0, 0.0, 0.0, 30.0),
            Script::new(1, 20.0, 3.5, 27.0).lane_change(1.0, 3.0, -3.5),
        ],
        0.05,
        8.0,
    );
    let safe = frame(
        &[
            Script::new(0, 0.0, 0.0, 30.0),
            Script::new(1, 25.0, 3.5, 30.0),
        ],
        0.1,
        360.0,
    );
    (cut, safe)
}
