//! Perturbations of one actor's recorded motion, in road coordinates (the ego's road frame,
//! [`mlcp_features::road::RoadFrame`], so on a curve "across the road" follows the curve): its lateral
//! profile delayed (a lane change started later or earlier) and shifted across the road, and its
//! longitudinal motion shifted and sped up or slowed down from the window start. A
//! [`PerturbScene`] applies one to the recorded track on the counterfactual grid and measures the
//! smallest gap to every other actor (recorded motion, extrapolated past its usable end).

use super::kin::{grid, min_circle_gap, min_separation, resample, OwnedTrack};
use super::kin::{EXACT_WITHIN_M, GRID_STEP_S};
use mlcp_features::road::RoadFrame;
use mlcp_frame::{ActorTrack, Sample};
use serde::Serialize;

/// A change to an actor's recorded motion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Perturbation {
    /// The lateral profile runs this much later (s; negative = earlier).
    pub delay_s: f64,
    /// Shift across the road (m, + = left).
    pub lateral_m: f64,
    /// Speed change along the road from the window start (m/s, + = faster).
    pub speed_mps: f64,
    /// Shift along the road (m, + = ahead).
    pub offset_m: f64,
}

impl Perturbation {
    /// From the search's vector `[delay, lateral, speed, offset]`.
    pub fn from_array(v: [f64; 4]) -> Self {
        Perturbation {
            delay_s: v[0],
            lateral_m: v[1],
            speed_mps: v[2],
            offset_m: v[3],
        }
    }
    pub fn to_array(self) -> [f64; 4] {
        [self.delay_s, self.lateral_m, self.speed_mps, self.offset_m]
    }
    /// The same change scaled by `k`.
    pub fn scaled(self, k: f64) -> Self {
        Self::from_array(self.to_array().map(|v| v * k))
    }
}

/// How close the perturbed actor came to the others.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Clearance {
    /// Smallest box separation (m; negative = overlapping) and when, with whom.
    pub separation_m: f64,
    pub t: f64,
    pub with: u64,
}

/// The perturbed actor, the others, the road axis and the grid.
pub struct PerturbScene {
    pub actor_id: u64,
    /// The target's recorded motion up to its usable end (its recorded contact), then
    /// extrapolated along the road, on the grid from `t0 − BASE_LEAD_S` (room for delays).
    pub base: OwnedTrack,
    /// Unit vector along the road at the window start (others are extrapolated along it).
    pub axis: (f64, f64),
    /// The road frame the perturbation is applied in.
    road: RoadFrame,
    /// Grid span: window start to the counterfactual horizon.
    pub t0: f64,
    pub t1: f64,
    pub others: Vec<OwnedTrack>,
    /// Per base sample: position and speed across the road.
    lat: Vec<(f64, f64)>,
    /// Per base sample: position along the road and the road's unit tangent there.
    along: Vec<(f64, f64, f64)>,
    /// Range of the base's position across the road (m).
    lat_range: f64,
    /// Others by their smallest circle gap to the base track: (gap, index into `others`).
    by_distance: Vec<(f64, usize)>,
}

/// The base track starts this long before the window (s): the largest delay searched.
pub const BASE_LEAD_S: f64 = 3.0;

impl PerturbScene {
    /// `target` with its usable end, in `road`; `others`: every other actor with its usable
    /// end (extrapolated along `axis` past it).
    pub fn new(
        (target, usable_end): (ActorTrack, f64),
        road: &RoadFrame,
        axis: (f64, f64),
        (t0, t1): (f64, f64),
        others: &[(ActorTrack, f64)],
    ) -> Self {
        let others: Vec<OwnedTrack> = others
            .iter()
            .map(|(tr, end)| {
                let mut o = OwnedTrack::new(tr.actor_id, tr.role);
                resample(tr, (t0, t1), *end, axis, &mut o);
                o
            })
            .collect();
        let mut base = OwnedTrack::new(target.actor_id, target.role);
        resample(&target, (t0 - BASE_LEAD_S, t1), usable_end, axis, &mut base);
        let mut hint = road.seg_at_time(t0);
        type Split = (Vec<(f64, f64)>, Vec<(f64, f64, f64)>);
        let (lat, along): Split = (0..base.len())
            .map(|i| {
                let f = road.project(base.x[i], base.y[i], hint);
                hint = f.seg;
                let (_, vd) = f.rotate(base.vx[i], base.vy[i]);
                ((f.d, vd), (f.s, f.tx, f.ty))
            })
            .unzip();
        let lat_range = lat
            .iter()
            .map(|l: &(f64, f64)| l.0)
            .fold(f64::NEG_INFINITY, f64::max)
            - lat.iter().map(|l| l.0).fold(f64::INFINITY, f64::min);
        let mut by_distance: Vec<(f64, usize)> = others
            .iter()
            .enumerate()
            .map(|(k, o)| (min_circle_gap(&base, o), k))
            .collect();
        by_distance.sort_by(|a, b| a.0.total_cmp(&b.0));
        PerturbScene {
            lat_range: if lat_range.is_finite() {
                lat_range
            } else {
                0.0
            },
            by_distance,
            lat,
            along,
            road: road.clone(),
            actor_id: target.actor_id,
            base,
            axis,
            t0,
            t1,
            others,
        }
    }

    /// A buffer for [`Self::apply`].
    pub fn buffer(&self) -> OwnedTrack {
        OwnedTrack::new(self.base.actor_id, self.base.role)
    }

    /// Grid index and weight of time `t` on the base track (clamped to it).
    fn index(&self, t: f64) -> (usize, f64) {
        let n = self.base.len();
        let f = ((t - self.base.t[0]) / GRID_STEP_S).clamp(0.0, n.saturating_sub(1) as f64);
        let i = (f.floor() as usize).min(n.saturating_sub(2));
        (i, f - i as f64)
    }

    /// The base track's position and speed across the road at `t` (interpolated, clamped).
    fn lateral(&self, t: f64) -> (f64, f64) {
        let (i, w) = self.index(t);
        let a = self.lat[i];
        let b = self.lat.get(i + 1).copied().unwrap_or(a);
        (a.0 + w * (b.0 - a.0), a.1 + w * (b.1 - a.1))
    }

    /// The perturbed target on the grid into `out`.
    pub fn apply(&self, p: &Perturbation, out: &mut OwnedTrack) {
        out.clear();
        out.actor_id = self.base.actor_id;
        out.role = self.base.role;
        let Some(&start) = self.base.t.first() else {
            return;
        };
        let view = self.base.view();
        for t in grid(self.t0, self.t1) {
            if t < start - 1e-9 {
                continue;
            }
            // t is on the base's grid: the nearest index is the sample.
            let (i, w) = self.index(t);
            let j = if w > 0.5 { i + 1 } else { i }.min(self.base.len() - 1);
            let base = view.sample(j);
            let (d_b, vd_b) = self.lat[j];
            let (s_b, ux, uy) = self.along[j];
            let (d_s, vd_s) = self.lateral(t - p.delay_s);
            let dd = d_s - d_b + p.lateral_m;
            let ds = p.offset_m + p.speed_mps * (t - self.t0);
            // The move in road coordinates, as a world displacement of the recorded position.
            let (x0, y0) = self.road.to_world(s_b, d_b);
            let (x1, y1) = self.road.to_world(s_b + ds, d_b + dd);
            let dvd = vd_s - vd_b;
            let vx = base.vx + p.speed_mps * ux - dvd * uy;
            let vy = base.vy + p.speed_mps * uy + dvd * ux;
            let yaw = if vx.hypot(vy) > 0.5 {
                vy.atan2(vx)
            } else {
                base.yaw
            };
            out.push(&Sample {
                t,
                x: base.x + (x1 - x0),
                y: base.y + (y1 - y0),
                yaw,
                vx,
                vy,
                ..base
            });
        }
    }

    /// The smallest separation of the perturbed target from every other actor.
    pub fn clearance(&self, p: &Perturbation, buf: &mut OwnedTrack) -> Clearance {
        self.clearance_within(p, buf, EXACT_WITHIN_M)
    }

    /// How far the change can move the target from its base track (m): a bound on the centre
    /// displacement at any time.
    fn reach(&self, p: &Perturbation) -> f64 {
        let lat = if p.delay_s != 0.0 {
            self.lat_range
        } else {
            0.0
        };
        p.offset_m.abs() + p.speed_mps.abs() * (self.t1 - self.t0) + p.lateral_m.abs() + lat
    }

    /// [`Self::clearance`], exact only within `exact_within` m (see [`min_separation`]). Others
    /// that the change cannot bring closer than the best separation so far are skipped: their
    /// circle gap to the base track minus [`Self::reach`] bounds their separation from below.
    pub fn clearance_within(
        &self,
        p: &Perturbation,
        buf: &mut OwnedTrack,
        exact_within: f64,
    ) -> Clearance {
        self.apply(p, buf);
        let reach = self.reach(p);
        let mut best = Clearance {
            separation_m: f64::INFINITY,
            t: self.t0,
            with: self.actor_id,
        };
        for &(far, k) in &self.by_distance {
            if far - reach >= best.separation_m {
                break;
            }
            let o = &self.others[k];
            if let Some((s, t)) = min_separation(buf, o, exact_within) {
                if s < best.separation_m {
                    best = Clearance {
                        separation_m: s,
                        t,
                        with: o.actor_id,
                    };
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_frame::Role;
    use mlcp_testkit::scripted::{frame, Script};

    #[test]
    fn delay_and_shifts_move_the_recorded_motion() {
        let f = frame(
            &[Script::new(1, 10.0, 3.5, 20.0).lane_change(1.0, 2.0, -3.5)],
            0.05,
            6.0,
        );
        let tr = f.track(1).unwrap();
        let road = RoadFrame::straight(0.0, 0.0, 0.0, 3.5);
        let scene = PerturbScene::new((tr, 6.0), &road, (1.0, 0.0), (0.0, 6.0), &[]);
        let mut out = OwnedTrack::new(0, Role::Other);
        let p = Perturbation {
            delay_s: 1.0,
            lateral_m: 0.5,
            speed_mps: -2.0,
            offset_m: -3.0,
        };
        scene.apply(&p, &mut out);
        let at = |t: f64| out.view().at(t).unwrap();
        // Mid-lane-change is now at 3 s instead of 2 s, half a metre further left.
        assert!((at(3.0).y - (1.75 + 0.5)).abs() < 1e-6, "{}", at(3.0).y);
        assert!((at(0.5).y - 4.0).abs() < 1e-9);
        // 2 m/s slower from 0 and 3 m back: at 4 s, 11 m behind the recording.
        assert!((at(4.0).x - (10.0 + 80.0 - 11.0)).abs() < 1e-6);
        assert!((at(4.0).vx - 18.0).abs() < 1e-9);
        assert_eq!(scene.apply_len(&Perturbation::default()), tr.len());
    }

    /// On a 250 m curve (either way), a shift across the road by one lane keeps the actor one
    /// lane over along the whole curve, and a shift along it keeps it in its lane; a straight
    /// axis through the start (the old model) would leave the lane within seconds.
    #[test]
    fn shifts_across_and_along_follow_a_curve() {
        let straight = frame(
            &[
                Script::new(0, 0.0, 0.0, 25.0),
                Script::new(1, 10.0, 3.5, 25.0),
            ],
            0.05,
            10.0,
        );
        for kappa in [1.0 / 250.0, -1.0 / 250.0] {
            let f = mlcp_sim::bend_frame(&straight, kappa).unwrap();
            let (e, o) = (f.track(0).unwrap(), f.track(1).unwrap());
            let road = RoadFrame::from_track(&e, 3.5);
            let (sy, cy) = e.yaw[0].sin_cos();
            let scene = PerturbScene::new((o, 10.0), &road, (cy, sy), (0.0, 8.0), &[]);
            let mut out = OwnedTrack::new(0, Role::Other);
            let p = Perturbation {
                lateral_m: -3.5,
                offset_m: 6.0,
                ..Perturbation::default()
            };
            scene.apply(&p, &mut out);
            let v = out.view();
            assert!(v.len() >= 40, "{}", v.len());
            for i in 0..v.len() {
                let fo = road.project(v.x[i], v.y[i], road.seg_at_time(v.t[i]));
                let rec = o.at(v.t[i]).unwrap();
                let fr = road.project(rec.x, rec.y, road.seg_at_time(v.t[i]));
                assert!(fo.d.abs() < 0.05, "{kappa} t {}: d {}", v.t[i], fo.d);
                assert!(
                    (fo.s - fr.s - 6.0).abs() < 0.05,
                    "{kappa}: ds {}",
                    fo.s - fr.s
                );
                // Its heading still follows the road.
                let (tx, ty) = (fo.tx, fo.ty);
                let h = (v.vx[i] * tx + v.vy[i] * ty) / v.vx[i].hypot(v.vy[i]);
                assert!(h > 0.999, "{kappa}: {h}");
            }
            // The chord through the start: 8 s at 25 m/s on R = 250 m is 0.8 rad of arc.
            let chord_d = |x: f64, y: f64| -(x - e.x[0]) * sy + (y - e.y[0]) * cy;
            let last = v.len() - 1;
            assert!((chord_d(v.x[last], v.y[last])).abs() > 10.0);
        }
    }

    impl PerturbScene {
        fn apply_len(&self, p: &Perturbation) -> usize {
            let mut o = OwnedTrack::new(0, Role::Other);
            self.apply(p, &mut o);
            o.len()
        }
    }
}
