//! Curved roads: the simulator integrates in road coordinates (x along the road, y across it),
//! and a recorded frame is then bent onto an arc of curvature κ about the ego's starting lane
//! centre (so the radius is the ego lane's, and the ego's own distances along the road are kept
//! exactly; a vehicle one lane over sees its distances scaled by 1 − κ·3.5 m, 0.35 % at
//! R = 1000 m). The mapping is exact kinematics — positions, headings, velocities and accelerations
//! (with the centripetal term) — so a bent log shows the same encounter on a curved road.
//! [`CurveConfig`] (`[sim.road.curve]`) draws κ per path: straight with probability
//! `straight_share`, else a radius log-uniform in `radius_m`, turning left or right equally.

use mlcp_frame::{FrameBuilder, FrameError, Sample, TrajectoryFrame};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// The radius range of curved roads (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CurveConfig {
    /// Smallest and largest radius of the ego lane's centre line, m.
    pub radius_m: [f64; 2],
    /// Share of straight roads (0..1).
    pub straight_share: f64,
}

impl Default for CurveConfig {
    fn default() -> Self {
        CurveConfig {
            radius_m: [250.0, 5000.0],
            straight_share: 0.25,
        }
    }
}

impl CurveConfig {
    /// Whether the values are usable (radii ≥ 100 m, ordered; share in [0, 1]).
    pub fn is_valid(&self) -> bool {
        let [lo, hi] = self.radius_m;
        lo.is_finite()
            && hi.is_finite()
            && lo >= 100.0
            && hi >= lo
            && (0.0..=1.0).contains(&self.straight_share)
    }

    /// The curvature (1/m, > 0 turning left) of the road for `seed`.
    pub fn draw(&self, seed: u64) -> f64 {
        let mut rng = StdRng::seed_from_u64(seed ^ 0xC0_5EED_CAFE);
        if rng.gen::<f64>() < self.straight_share {
            return 0.0;
        }
        let [lo, hi] = self.radius_m;
        let r = (lo.ln() + rng.gen::<f64>() * (hi.ln() - lo.ln())).exp();
        if rng.gen::<bool>() {
            1.0 / r
        } else {
            -1.0 / r
        }
    }
}

/// One sample of a straight-road frame on the arc of curvature `kappa` bent about the line
/// `y = y0` (which keeps its place at x = 0).
pub fn bend_sample(s: &Sample, kappa: f64, y0: f64) -> Sample {
    if kappa == 0.0 {
        return *s;
    }
    let h = kappa * s.x;
    let (sh, ch) = h.sin_cos();
    let (cx, cy) = (sh / kappa, y0 + (1.0 - ch) / kappa);
    let d = s.y - y0;
    let q = 1.0 - kappa * d;
    let (v_t, v_n) = (s.vx * q, s.vy);
    let a_t = s.ax * q - 2.0 * kappa * s.vx * s.vy;
    let a_n = kappa * s.vx * s.vx * q + s.ay;
    let world = |t: f64, n: f64| (t * ch - n * sh, t * sh + n * ch);
    let (vx, vy) = world(v_t, v_n);
    let (ax, ay) = world(a_t, a_n);
    Sample {
        x: cx - d * sh,
        y: cy + d * ch,
        yaw: s.yaw + h,
        vx,
        vy,
        ax,
        ay,
        ..*s
    }
}

/// The straight-road `frame` bent onto an arc of curvature `kappa` about the ego's first
/// lateral position (the first actor's without an ego); the same frame for 0.
pub fn bend_frame(frame: &TrajectoryFrame, kappa: f64) -> Result<TrajectoryFrame, FrameError> {
    if kappa == 0.0 {
        return Ok(frame.clone());
    }
    let tracks = frame.tracks();
    let y0 = tracks
        .iter()
        .find(|t| t.role == mlcp_frame::Role::Ego)
        .or(tracks.first())
        .map_or(0.0, |t| t.y[0]);
    let mut b = FrameBuilder::with_capacity(frame.len()).trusted();
    for tr in &tracks {
        for i in 0..tr.len() {
            b.push_sample(bend_sample(&tr.sample(i), kappa, y0));
        }
    }
    Ok(b.finish()?.0)
}

/// `frame` rotated by `theta` (rad) about the map origin and then moved by (`ox`, `oy`) m: the
/// same log in another map frame (positions, headings, velocities and accelerations).
pub fn rigid_frame(
    frame: &TrajectoryFrame,
    theta: f64,
    ox: f64,
    oy: f64,
) -> Result<TrajectoryFrame, FrameError> {
    use std::f64::consts::{PI, TAU};
    let (s, c) = theta.sin_cos();
    let rot = |x: f64, y: f64| (c * x - s * y, s * x + c * y);
    let mut b = FrameBuilder::with_capacity(frame.len()).trusted();
    for tr in frame.tracks() {
        for i in 0..tr.len() {
            let p = tr.sample(i);
            let ((x, y), (vx, vy), (ax, ay)) = (rot(p.x, p.y), rot(p.vx, p.vy), rot(p.ax, p.ay));
            b.push_sample(Sample {
                x: x + ox,
                y: y + oy,
                yaw: (p.yaw + theta + PI).rem_euclid(TAU) - PI,
                vx,
                vy,
                ax,
                ay,
                ..p
            });
        }
    }
    Ok(b.finish()?.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_frame::Role;

    fn sample(x: f64, y: f64, vx: f64, vy: f64) -> Sample {
        Sample {
            t: 0.0,
            actor_id: 0,
            role: Role::Ego,
            x,
            y,
            yaw: 0.0,
            vx,
            vy,
            ax: 0.0,
            ay: 0.0,
            length: 4.6,
            width: 1.9,
        }
    }

    #[test]
    fn bent_positions_lie_on_the_arc_with_the_road_heading() {
        let kappa = 1.0 / 250.0;
        let b = bend_sample(&sample(100.0, 7.0, 25.0, 0.0), kappa, 0.0);
        // Distance from the circle's centre (0, R) is R − d.
        let r = (b.x.powi(2) + (b.y - 250.0).powi(2)).sqrt();
        assert!((r - 243.0).abs() < 1e-9, "r {r}");
        assert!((b.yaw - 0.4).abs() < 1e-12);
        // Speed scales with the lane's radius; centripetal acceleration v²/r towards the centre.
        let v = b.vx.hypot(b.vy);
        assert!((v - 25.0 * 243.0 / 250.0).abs() < 1e-9);
        let a = b.ax.hypot(b.ay);
        assert!((a - v * v / 243.0).abs() < 1e-9, "a {a}");
        let right = bend_sample(&sample(100.0, 0.0, 25.0, 0.0), -kappa, 0.0);
        assert!(right.y < 0.0 && (right.yaw + 0.4).abs() < 1e-12);
    }

    #[test]
    fn velocities_are_the_derivative_of_positions() {
        let kappa = -1.0 / 400.0;
        let at = |t: f64| {
            bend_sample(
                &sample(10.0 + 20.0 * t, 3.0 + 0.8 * t, 20.0, 0.8),
                kappa,
                7.0,
            )
        };
        let (a, b, m) = (at(0.999), at(1.001), at(1.0));
        assert!(((b.x - a.x) / 0.002 - m.vx).abs() < 1e-6);
        assert!(((b.y - a.y) / 0.002 - m.vy).abs() < 1e-6);
    }

    #[test]
    fn draws_cover_both_directions_and_straight() {
        let c = CurveConfig::default();
        let k: Vec<f64> = (0..400).map(|s| c.draw(s)).collect();
        assert!(k.contains(&0.0));
        assert!(k.iter().any(|&x| x > 0.0) && k.iter().any(|&x| x < 0.0));
        assert!(k.iter().all(|&x| x.abs() <= 1.0 / 250.0 + 1e-12));
        assert!(
            c.is_valid()
                && !CurveConfig {
                    radius_m: [50.0, 10.0],
                    ..c
                }
                .is_valid()
        );
    }

    #[test]
    fn a_rigid_motion_and_its_inverse_give_the_log_back() {
        let log =
            crate::scenario::simulate_scenario(crate::scenario::ScenarioKind::CutInCollision, 3);
        let (theta, ox, oy) = (2.1, 6.9e6, -5.6e6);
        let moved = rigid_frame(&log.frame, theta, ox, oy).unwrap();
        let (tr0, tr1) = (log.frame.tracks(), moved.tracks());
        // The first ego sample lands where the rotation puts it.
        let (p, q) = (tr0[0].sample(0), tr1[0].sample(0));
        let (s, c) = theta.sin_cos();
        assert!((q.x - (c * p.x - s * p.y + ox)).abs() < 1e-6);
        assert!((q.y - (s * p.x + c * p.y + oy)).abs() < 1e-6);
        assert!((q.vx.hypot(q.vy) - p.vx.hypot(p.vy)).abs() < 1e-9);
        // Moving back (offset first undone by the inverse rotation) gives the log back.
        let (bx, by) = (-(c * ox + s * oy), -(-s * ox + c * oy));
        let back = rigid_frame(&moved, -theta, bx, by).unwrap();
        for (a, b) in tr0.iter().zip(back.tracks().iter()) {
            for i in 0..a.len() {
                let (p, q) = (a.sample(i), b.sample(i));
                assert!((p.x - q.x).abs() < 1e-6 && (p.y - q.y).abs() < 1e-6);
                assert!((p.vx - q.vx).abs() < 1e-9 && (p.vy - q.vy).abs() < 1e-9);
                let dyaw = (p.yaw - q.yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                assert!(dyaw.abs() < 1e-9);
            }
        }
    }
}
