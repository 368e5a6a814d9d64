//! Kinematic tracks for the counterfactuals: owned tracks on a common time grid (recorded motion
//! resampled, then extrapolated past its last usable sample with the simulator's bicycle model),
//! and contact / smallest-gap checks between them.

use mlcp_frame::geom::Obb;
use mlcp_frame::{ActorTrack, Role, Sample};
use mlcp_scan::collision::first_contact;
use mlcp_sim::{VehicleParams, VehicleState};

/// Time step of the counterfactual grids and contact checks (s): the scanner's contact step.
pub const GRID_STEP_S: f64 = 0.05;

/// One actor's motion owned in columns, so that counterfactual motion can be handed to the
/// scanner's collision check as an [`ActorTrack`].
#[derive(Clone, Debug)]
pub struct OwnedTrack {
    pub actor_id: u64,
    pub role: Role,
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub yaw: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub ax: Vec<f64>,
    pub ay: Vec<f64>,
    pub length: Vec<f64>,
    pub width: Vec<f64>,
}

impl OwnedTrack {
    pub fn new(actor_id: u64, role: Role) -> Self {
        OwnedTrack {
            actor_id,
            role,
            t: Vec::new(),
            x: Vec::new(),
            y: Vec::new(),
            yaw: Vec::new(),
            vx: Vec::new(),
            vy: Vec::new(),
            ax: Vec::new(),
            ay: Vec::new(),
            length: Vec::new(),
            width: Vec::new(),
        }
    }

    pub fn clear(&mut self) {
        for c in [
            &mut self.t,
            &mut self.x,
            &mut self.y,
            &mut self.yaw,
            &mut self.vx,
            &mut self.vy,
            &mut self.ax,
            &mut self.ay,
            &mut self.length,
            &mut self.width,
        ] {
            c.clear();
        }
    }

    pub fn push(&mut self, s: &Sample) {
        self.t.push(s.t);
        self.x.push(s.x);
        self.y.push(s.y);
        self.yaw.push(s.yaw);
        self.vx.push(s.vx);
        self.vy.push(s.vy);
        self.ax.push(s.ax);
        self.ay.push(s.ay);
        self.length.push(s.length);
        self.width.push(s.width);
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// A borrowed view for the frame-based code (interpolation, collision checks).
    pub fn view(&self) -> ActorTrack<'_> {
        ActorTrack {
            actor_id: self.actor_id,
            role: self.role,
            class: Default::default(),
            t: &self.t,
            x: &self.x,
            y: &self.y,
            yaw: &self.yaw,
            vx: &self.vx,
            vy: &self.vy,
            ax: &self.ax,
            ay: &self.ay,
            length: &self.length,
            width: &self.width,
        }
    }

    /// The box at sample `i`.
    pub fn obb(&self, i: usize) -> Obb {
        Obb::new(
            self.x[i],
            self.y[i],
            self.yaw[i],
            self.length[i],
            self.width[i],
        )
    }

    /// The last sample.
    pub fn last(&self) -> Option<Sample> {
        (!self.is_empty()).then(|| self.view().sample(self.len() - 1))
    }
}

/// Grid times `t0, t0 + dt, …` up to `t1` (inclusive within rounding).
pub fn grid(t0: f64, t1: f64) -> impl Iterator<Item = f64> + Clone {
    let n = ((t1 - t0) / GRID_STEP_S + 1e-9).floor().max(0.0) as usize;
    (0..=n).map(move |k| t0 + k as f64 * GRID_STEP_S)
}

/// The simulator state of a sample: speed along the heading and the acceleration along it.
pub fn vehicle_state(s: &Sample) -> VehicleState {
    let (sn, cs) = s.yaw.sin_cos();
    let v = (s.vx * cs + s.vy * sn).max(0.0);
    VehicleState {
        x: s.x,
        y: s.y,
        yaw: s.yaw,
        v,
        a: s.ax * cs + s.ay * sn,
        steer: 0.0,
        vx: v * cs,
        vy: v * sn,
        ax: s.ax,
        ay: s.ay,
    }
}

/// The simulator's vehicle limits with the recorded box size.
pub fn params_for(s: &Sample) -> VehicleParams {
    VehicleParams {
        length: s.length,
        width: s.width,
        ..VehicleParams::default()
    }
}

/// A sample from a simulator state.
pub fn sample_of(v: &VehicleState, like: &Sample, t: f64) -> Sample {
    Sample {
        t,
        x: v.x,
        y: v.y,
        yaw: v.yaw,
        vx: v.vx,
        vy: v.vy,
        ax: v.ax,
        ay: v.ay,
        ..*like
    }
}

/// Continues `out` on the grid up to `t1` from its last sample with the bicycle model: the
/// vehicle holds its position across the road and drives along the road axis `(ux, uy)` with the
/// wheels straight, keeping its recorded deceleration until it stops (an accelerating vehicle
/// holds its speed). Nothing happens when `out` is empty.
pub fn extrapolate(out: &mut OwnedTrack, t1: f64, (ux, uy): (f64, f64)) {
    let Some(last) = out.last() else { return };
    let p = params_for(&last);
    let yaw = uy.atan2(ux);
    let v = (last.vx * ux + last.vy * uy).max(0.0);
    let accel = (last.ax * ux + last.ay * uy).min(0.0);
    let mut st = VehicleState {
        x: last.x,
        y: last.y,
        yaw,
        v,
        a: accel,
        steer: 0.0,
        vx: v * ux,
        vy: v * uy,
        ax: accel * ux,
        ay: accel * uy,
    };
    let mut t = last.t;
    while t + GRID_STEP_S <= t1 + 1e-9 {
        st.step(&p, accel, 0.0, GRID_STEP_S);
        t += GRID_STEP_S;
        out.push(&sample_of(&st, &last, t));
    }
}

/// Resamples `tr` on the grid over `[t0, t1]`: the recorded motion up to `usable_end`, then
/// [`extrapolate`]d along the road axis. Grid times before the track starts are skipped.
pub fn resample(
    tr: &ActorTrack,
    (t0, t1): (f64, f64),
    usable_end: f64,
    axis: (f64, f64),
    out: &mut OwnedTrack,
) {
    out.clear();
    out.actor_id = tr.actor_id;
    out.role = tr.role;
    let (start, end) = tr.time_range();
    let end = end.min(usable_end);
    for t in grid(t0, t1) {
        if t > end + 1e-9 {
            break;
        }
        if t < start - 1e-9 {
            continue;
        }
        if let Some(s) = tr.at(t.max(start)) {
            out.push(&Sample { t, ..s });
        }
    }
    extrapolate(out, t1, axis);
}

/// Box separation is computed exactly when the boxes' circumscribed circles are closer than
/// this (m); farther apart, the circle gap (a lower bound) stands in.
pub const EXACT_WITHIN_M: f64 = 50.0;

/// The smallest box-to-box separation of `a` and `b` over their common grid samples (negative:
/// overlapping) and when it occurred. Both tracks must be on the same grid. Separations above
/// `exact_within` m are lower bounds (circle gaps), which is all a feasibility check needs.
pub fn min_separation(a: &OwnedTrack, b: &OwnedTrack, exact_within: f64) -> Option<(f64, f64)> {
    let (a0, b0) = (a.t.first()?, b.t.first()?);
    let shift = ((b0 - a0) / GRID_STEP_S).round() as i64;
    let (mut i, mut j) = if shift >= 0 {
        (shift as usize, 0usize)
    } else {
        (0usize, (-shift) as usize)
    };
    let mut best: Option<(f64, f64)> = None;
    while i < a.len() && j < b.len() {
        let (oa, ob) = (a.obb(i), b.obb(j));
        let (dx, dy) = (oa.cx - ob.cx, oa.cy - ob.cy);
        let radii = oa.radius() + ob.radius();
        let reach = radii + exact_within;
        let sep = if dx * dx + dy * dy > reach * reach {
            (dx * dx + dy * dy).sqrt() - radii
        } else {
            oa.separation(&ob)
        };
        if best.is_none_or(|(s, _)| sep < s) {
            best = Some((sep, a.t[i]));
        }
        i += 1;
        j += 1;
    }
    best
}

/// The smallest circle gap (centre distance − both circumscribed radii) of `a` and `b` over
/// their common grid samples: a lower bound on their box separation.
pub fn min_circle_gap(a: &OwnedTrack, b: &OwnedTrack) -> f64 {
    min_separation(a, b, f64::NEG_INFINITY).map_or(f64::INFINITY, |m| m.0)
}

/// First contact of two owned tracks (the scanner's check, refined to 1 ms).
pub fn contact(a: &OwnedTrack, b: &OwnedTrack) -> Option<f64> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    first_contact(&a.view(), &b.view(), GRID_STEP_S)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mlcp_testkit::scripted::{frame, Script};

    #[test]
    fn resample_keeps_recorded_motion_then_brakes_to_a_stop() {
        let f = frame(&[Script::new(0, 0.0, 0.0, 20.0).brake(1.0, 4.0)], 0.1, 2.0);
        let tr = f.track(0).unwrap();
        let mut o = OwnedTrack::new(0, Role::Other);
        resample(&tr, (0.0, 10.0), 2.0, (1.0, 0.0), &mut o);
        assert!((o.t[1] - 0.05).abs() < 1e-12);
        let at = |t: f64| o.view().at(t).unwrap();
        assert!((at(1.5).x - tr.at(1.5).unwrap().x).abs() < 1e-9);
        // From 2 s at 16 m/s braking 4 m/s² (jerk-limited start): stops 32 m later, near 6 s.
        let end = o.last().unwrap();
        assert!((end.t - 10.0).abs() < 1e-9);
        assert!(end.vx.abs() < 1e-9, "{}", end.vx);
        let stop = at(2.0).x + 32.0;
        assert!((end.x - stop).abs() < 1.0, "{} vs {stop}", end.x);
    }

    #[test]
    fn separation_on_a_shared_grid() {
        let f = frame(
            &[
                Script::new(0, 0.0, 0.0, 20.0),
                Script::new(1, 30.0, 0.0, 10.0),
            ],
            0.05,
            5.0,
        );
        let mut a = OwnedTrack::new(0, Role::Other);
        let mut b = OwnedTrack::new(0, Role::Other);
        resample(&f.track(0).unwrap(), (0.0, 2.4), 5.0, (1.0, 0.0), &mut a);
        resample(&f.track(1).unwrap(), (1.0, 2.4), 5.0, (1.0, 0.0), &mut b);
        // Gap 25.5 m closing at 10 m/s: 1.5 m at 2.4 s.
        let (sep, t) = min_separation(&a, &b, EXACT_WITHIN_M).unwrap();
        assert!(
            (sep - 1.5).abs() < 1e-6 && (t - 2.4).abs() < 1e-9,
            "{sep} {t}"
        );
        assert_eq!(contact(&a, &b), None);
    }
}
