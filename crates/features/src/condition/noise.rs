//! Recorded-data realism for tests and evaluation: Gaussian tracker noise on the other actors'
//! position, velocity and heading, and lost object messages (every other actor's sample at a
//! dropped time step goes, as when one `ObjectArray` is lost). Seeded, deterministic.

use mlcp_frame::{FrameBuilder, FrameError, RawSample, Role, TrajectoryFrame};

/// How a log is degraded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackerNoise {
    pub sigma_pos_m: f64,
    pub sigma_vel_mps: f64,
    pub sigma_yaw_rad: f64,
    /// Fraction of time steps whose object samples are dropped.
    pub drop_fraction: f64,
}

impl Default for TrackerNoise {
    /// Issue 12's figures: 0.08 m, 0.15 m/s, 0.01 rad, 2 % of object messages lost.
    fn default() -> Self {
        TrackerNoise {
            sigma_pos_m: 0.08,
            sigma_vel_mps: 0.15,
            sigma_yaw_rad: 0.01,
            drop_fraction: 0.02,
        }
    }
}

/// A small seeded generator (SplitMix64) with Gaussian draws (Box–Muller).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self) -> f64 {
        ((self.next() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn gauss(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

/// Whether the object message at time `t` is lost: a hash of the time step, so every actor
/// loses the same steps.
fn dropped(t: f64, seed: u64, fraction: f64) -> bool {
    let step = (t * 1000.0).round() as i64 as u64;
    let mut r = Rng(seed ^ step.wrapping_mul(0xD6E8_FEB8_6659_FD93));
    r.uniform() < fraction
}

/// `frame` as a tracker would have delivered it (see the module docs). The ego is untouched;
/// other actors keep at least their first and last sample.
pub fn degrade(
    frame: &TrajectoryFrame,
    noise: &TrackerNoise,
    seed: u64,
) -> Result<TrajectoryFrame, FrameError> {
    let mut rng = Rng(seed);
    let mut b = FrameBuilder::with_capacity(frame.len()).trusted();
    for tr in frame.tracks() {
        let n = tr.len();
        for i in 0..n {
            let s = tr.sample(i);
            let mut raw = RawSample::from(s);
            raw.class = tr.class;
            if tr.role == Role::Other {
                if i > 0 && i + 1 < n && dropped(s.t, seed, noise.drop_fraction) {
                    continue;
                }
                raw.x += noise.sigma_pos_m * rng.gauss();
                raw.y += noise.sigma_pos_m * rng.gauss();
                raw.vx += noise.sigma_vel_mps * rng.gauss();
                raw.vy += noise.sigma_vel_mps * rng.gauss();
                raw.yaw = Some(s.yaw + noise.sigma_yaw_rad * rng.gauss());
                // A tracker differences its noisy velocities: accelerations are left to the
                // frame builder, as for a log without them.
                raw.ax = None;
                raw.ay = None;
            }
            b.push(raw);
        }
    }
    Ok(b.finish()?.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_testkit::scripted::{frame, Script};

    #[test]
    fn noise_and_loss_are_seeded_and_spare_the_ego() {
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 20.0),
                Script::new(1, 30.0, 3.5, 20.0),
            ],
            0.05,
            60.0,
        );
        let a = degrade(&f, &TrackerNoise::default(), 1).unwrap();
        let b = degrade(&f, &TrackerNoise::default(), 1).unwrap();
        assert_eq!(a.df(), b.df());
        let (e0, e1) = (f.track(0).unwrap(), a.track(0).unwrap());
        assert_eq!(e0.x, e1.x);
        let (o0, o1) = (f.track(1).unwrap(), a.track(1).unwrap());
        let lost = 1.0 - o1.len() as f64 / o0.len() as f64;
        assert!((0.01..0.03).contains(&lost), "lost {lost}");
        let i = o1.len() / 2;
        let j = o0.t.iter().position(|&t| t == o1.t[i]).unwrap();
        let dy: f64 = (o1.y[i] - o0.y[j]).abs();
        assert!(dy > 0.0 && dy < 0.5, "{dy}");
    }
}
