//! Per-actor variation of the simulated world for the scripted training families: vehicle size
//! (small cars to trucks and buses), lane-change lateral speed, and the ego's scripted lane
//! change and inattention. The defaults change nothing, so the CE search and the classic
//! scenarios run exactly as before.

use super::vehicle::VehicleParams;
use serde::{Deserialize, Serialize};

/// One actor's size and lane-change speed; `None` keeps the shared [`VehicleParams`] and the
/// shared lateral controller.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ActorTune {
    /// Box length and width, m (the wheelbase follows at 60 % of the length).
    pub size: Option<(f64, f64)>,
    /// Largest lateral speed of a lane change, m/s (the approach to the target eases off at
    /// 1 m/s per metre of remaining offset).
    pub lat_speed: Option<f64>,
    /// From this time, s, the actor steers to this lateral position, m, whatever its plan says
    /// (a slow drift towards the ego, for close passes; the ego's own drift inside its lane).
    pub drift: Option<(f64, f64)>,
    /// A slow sideways wander about the lateral target inside the lane, as drivers (and SUMO's
    /// sublane model) show: amplitude m, period s, phase rad (dense traffic only).
    pub wander: Option<(f64, f64, f64)>,
}

impl ActorTune {
    /// The lateral target at time `t`: the drift target once it is active, else `planned`,
    /// plus the wander when there is one.
    #[inline]
    pub fn target_y(&self, t: f64, planned: f64) -> f64 {
        let y = match self.drift {
            Some((t0, y)) if t >= t0 => y,
            _ => planned,
        };
        match self.wander {
            Some((amp, period, phase)) => {
                y + amp * (std::f64::consts::TAU * t / period.max(1e-3) + phase).sin()
            }
            None => y,
        }
    }
}

/// What the ego does beyond its ADAS.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EgoScript {
    /// From this time, s, the ego keeps the centre of this lane instead of its starting one.
    pub lane_change: Option<(f64, usize)>,
    /// Between these times, s, the ego neither follows nor brakes: it holds its speed (an
    /// inattentive driver with the ADAS off); it reacts again afterwards.
    pub inattentive: Option<(f64, f64)>,
}

impl EgoScript {
    /// True when the ego ignores the road ahead at time `t`.
    #[inline]
    pub fn is_inattentive(&self, t: f64) -> bool {
        self.inattentive.is_some_and(|(a, b)| t >= a && t < b)
    }

    /// The lane the ego keeps at time `t`, given its starting lane.
    #[inline]
    pub fn lane_at(&self, t: f64, start_lane: usize) -> usize {
        match self.lane_change {
            Some((t0, lane)) if t >= t0 => lane,
            _ => start_lane,
        }
    }
}

/// `base` with `tune`'s size applied.
pub fn actor_params(base: &VehicleParams, tune: &ActorTune) -> VehicleParams {
    match tune.size {
        Some((length, width)) => VehicleParams {
            length,
            width,
            wheelbase: 0.6 * length,
            ..*base
        },
        None => *base,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_change_nothing_and_sizes_apply() {
        let p = VehicleParams::default();
        assert_eq!(actor_params(&p, &ActorTune::default()), p);
        let truck = actor_params(
            &p,
            &ActorTune {
                size: Some((16.0, 2.5)),
                ..ActorTune::default()
            },
        );
        let drift = ActorTune {
            drift: Some((5.0, 1.2)),
            ..ActorTune::default()
        };
        assert_eq!(
            (drift.target_y(4.9, 3.5), drift.target_y(5.0, 3.5)),
            (3.5, 1.2)
        );
        let wander = ActorTune {
            wander: Some((0.4, 8.0, 0.0)),
            ..ActorTune::default()
        };
        assert!(
            (wander.target_y(2.0, 3.5) - 3.9).abs() < 1e-12,
            "a quarter period: the crest"
        );
        assert!((wander.target_y(8.0, 3.5) - 3.5).abs() < 1e-12);
        assert_eq!(
            (truck.length, truck.width, truck.wheelbase),
            (16.0, 2.5, 9.6)
        );
        let s = EgoScript {
            lane_change: Some((3.0, 1)),
            inattentive: Some((2.0, 4.0)),
        };
        assert_eq!((s.lane_at(2.9, 2), s.lane_at(3.0, 2)), (2, 1));
        assert!(!s.is_inattentive(1.9) && s.is_inattentive(2.0) && !s.is_inattentive(4.0));
    }
}
