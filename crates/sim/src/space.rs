//! The behaviour space of the scripted training families (`[behaviour]` in
//! `configs/generate.toml`): ranges of speeds, lateral speeds, gaps, braking, vehicle sizes, lane
//! widths and sample rates, chosen to cover recorded highway driving rather than one
//! simulator's habits (issue 13), and the seeded draws from them.

use super::tune::ActorTune;
use rand::rngs::StdRng;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// One class of vehicle: its share of the draws and its box size ranges, m.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleClass {
    pub name: String,
    pub share: f64,
    pub length: [f64; 2],
    pub width: [f64; 2],
}

/// The ranges the families draw from (all `[low, high]`, uniform unless said otherwise).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BehaviourSpace {
    /// Scripted family paths per family, as a multiple of `generate --scenarios N`.
    pub scale: f64,
    /// Paths of the `lateral_safe` family (ordinary traffic with lateral motion at a safe
    /// distance), as a multiple of N; 0 leaves the family out. The recipe: 4, like the other
    /// families (with `cut_in_gap` starting at -1.5 m it was chosen at matched false alerts on
    /// the SUMO validation logs; docs/method.md, "The bundled model").
    pub lateral_safe_scale: f64,
    /// Paths of the `dense` family (dense ordinary traffic: many vehicles in every lane, side
    /// by side with the ego, changing lanes with room, wandering inside their lanes), as a
    /// multiple of N (the recipe: 4, like the other families; 0 leaves the family out).
    pub dense_scale: f64,
    /// Paths of each of the `several_adversaries` family (a second vehicle acts too: two
    /// cut-ins, from both sides or one lane, or a leader braking while the adversary cuts into
    /// the gap; the adversary's cut-in collides) and its near-miss twin `near_miss_several`, as
    /// a multiple of N. 0 leaves both out.
    pub several_scale: f64,
    /// Share of the other families' logs (positives and negatives alike) that get background
    /// traffic: `dense_vehicles` vehicles as in a dense scene, placed with room to the scripted
    /// actors, so that traffic around the ego does not tell the classes apart (the recipe: 0.5;
    /// 0 draws nothing).
    pub traffic_share: f64,
    /// How many vehicles a dense scene (or a log's background traffic) has beside the three
    /// actors (a count range).
    pub dense_vehicles: [usize; 2],
    /// Speed of each other lane of a dense scene minus the ego's lane's, m/s.
    pub dense_dv: [f64; 2],
    /// Amplitude of the sideways wander inside the lane of half the vehicles of a dense scene
    /// (the ego too), m (capped by the room the lane leaves).
    pub dense_wander: [f64; 2],
    /// Share of dense scenes whose third vehicle drives 40–90 m away on the ego's far side
    /// instead of beside the ego (the recipe: 0.5; 0 draws nothing, as in the first trials).
    pub dense_far_free: f64,
    /// Share of a dense scene's extra vehicles that change lanes (when there is room).
    pub dense_lane_change: f64,
    /// Share of the ordinary, close-pass and plain cut-in draws (near-miss cut-ins included)
    /// whose third vehicle drives ahead of the adversary in the adversary's lane, 8–40 m
    /// ahead, without hard braking, instead of elsewhere: SUMO's traffic gives almost every
    /// vehicle a leader, and only pushed cut-ins have one here. 0 (the recipe's value) draws
    /// nothing, so the recipe's data are unchanged. Tried at 0.5 over four seeds on the SUMO
    /// validation logs: about half the false alerts at equal thresholds, a little less recall
    /// (docs/, "Seeds matter"); not adopted.
    pub leader_share: f64,
    /// Speed of ordinary traffic's adjacent-lane vehicle ahead minus the ego's, m/s (the
    /// recipe: 0..4, always pulling away). A draw below 0 is a slower vehicle the ego closes
    /// on: half of those change into the ego's lane ahead of it (which then follows), the other
    /// half stay in their lane and are overtaken, as in SUMO's traffic.
    pub ordinary_dv: [f64; 2],
    /// Ego speed in free-flowing traffic, m/s.
    pub ego_speed: [f64; 2],
    /// Ego speed in congestion (stop-and-go following, slow rear-ends), m/s.
    pub congestion_speed: [f64; 2],
    /// Share of the rear-end, near-miss and ordinary draws that are in congestion.
    pub congestion_share: f64,
    /// Largest lateral speed of a lane change or cut-in, m/s (0.3–3 m/s: lane changes of 1–8 s).
    pub lat_speed: [f64; 2],
    /// Bumper gap between the ego and the cutting-in vehicle when its lane change starts, m
    /// (negative: the two overlap along the road, a side-swipe). The recipe: -1.5..18, no
    /// side-swipes from alongside (-6..18 taught ordinary side-by-side driving as a cue).
    pub cut_in_gap: [f64; 2],
    /// The cutting-in vehicle's speed minus the ego's, m/s.
    pub cut_in_dv: [f64; 2],
    /// When the scripted manoeuvre starts, s.
    pub start_t: [f64; 2],
    /// Braking of a cutting-in or leading vehicle, m/s² (positive).
    pub brake: [f64; 2],
    /// Delay from the cut-in to its braking, and from a leader's braking to the pushed
    /// vehicle's escape, s.
    pub reaction: [f64; 2],
    /// Time headway of a followed leader, s.
    pub headway: [f64; 2],
    /// Smallest gap of an accepted near miss, m.
    pub near_miss_gap: [f64; 2],
    /// Lateral speed of a close pass's drift, m/s, and the side clearance it aims for, m.
    pub close_pass_speed: [f64; 2],
    pub close_pass_clearance: [f64; 2],
    /// Lane width, m.
    pub lane_width: [f64; 2],
    /// Recorded sample rates, Hz, drawn uniformly from the list.
    pub record_hz: Vec<f64>,
    /// Share of family paths degraded by tracker noise and message loss before training.
    pub noise_share: f64,
    /// Noise scale relative to `condition::noise::TrackerNoise::default()`.
    pub noise_scale: [f64; 2],
    /// Vehicle classes of the adversaries; the ego is drawn from the first two.
    pub classes: Vec<VehicleClass>,
}

fn class(name: &str, share: f64, length: [f64; 2], width: [f64; 2]) -> VehicleClass {
    VehicleClass {
        name: name.into(),
        share,
        length,
        width,
    }
}

impl Default for BehaviourSpace {
    fn default() -> Self {
        BehaviourSpace {
            scale: 4.0,
            lateral_safe_scale: 4.0,
            dense_scale: 4.0,
            several_scale: 0.0,
            traffic_share: 0.5,
            dense_vehicles: [3, 8],
            dense_dv: [-6.0, 6.0],
            dense_wander: [0.0, 0.5],
            dense_far_free: 0.5,
            dense_lane_change: 0.3,
            leader_share: 0.0,
            ordinary_dv: [0.0, 4.0],
            ego_speed: [5.0, 38.0],
            congestion_speed: [0.5, 12.0],
            congestion_share: 0.25,
            lat_speed: [0.3, 3.0],
            cut_in_gap: [-1.5, 18.0],
            cut_in_dv: [-6.0, 2.0],
            start_t: [3.5, 8.0],
            brake: [3.0, 8.5],
            reaction: [0.3, 2.5],
            headway: [0.5, 2.0],
            near_miss_gap: [0.05, 1.0],
            close_pass_speed: [0.3, 0.8],
            close_pass_clearance: [0.25, 0.9],
            lane_width: [3.0, 3.9],
            record_hz: vec![5.0, 10.0, 20.0, 25.0, 50.0],
            noise_share: 0.3,
            noise_scale: [0.5, 2.0],
            classes: vec![
                class("car", 0.6, [3.5, 5.0], [1.6, 1.9]),
                class("van", 0.15, [5.0, 6.5], [1.9, 2.1]),
                class("truck", 0.15, [8.0, 18.0], [2.4, 2.6]),
                class("bus", 0.1, [10.0, 15.0], [2.5, 2.6]),
            ],
        }
    }
}

/// A uniform draw from `[lo, hi]` (`lo` when the range is empty).
pub fn pick(rng: &mut StdRng, r: [f64; 2]) -> f64 {
    if r[1] > r[0] {
        rng.gen_range(r[0]..r[1])
    } else {
        r[0]
    }
}

impl BehaviourSpace {
    /// The first problem with the ranges, if any (for the config's error message).
    pub fn invalid(&self) -> Option<String> {
        let ranges = [
            ("ego_speed", self.ego_speed),
            ("congestion_speed", self.congestion_speed),
            ("lat_speed", self.lat_speed),
            ("brake", self.brake),
            ("reaction", self.reaction),
            ("headway", self.headway),
            ("near_miss_gap", self.near_miss_gap),
            ("close_pass_speed", self.close_pass_speed),
            ("close_pass_clearance", self.close_pass_clearance),
            ("lane_width", self.lane_width),
            ("noise_scale", self.noise_scale),
            ("dense_wander", self.dense_wander),
        ];
        if let Some((name, r)) = ranges.iter().find(|(_, r)| !(r[0] >= 0.0 && r[1] >= r[0])) {
            return Some(format!("behaviour.{name} = {r:?} must be 0 <= low <= high"));
        }
        if self.lat_speed[0] <= 0.0 || self.lane_width[0] < 2.5 {
            return Some("behaviour.lat_speed must be > 0 and lane_width >= 2.5 m".into());
        }
        if self.record_hz.is_empty() || self.record_hz.iter().any(|&h| !(1.0..=100.0).contains(&h))
        {
            return Some("behaviour.record_hz must list rates in 1..=100 Hz".into());
        }
        if self.classes.len() < 2 || self.classes.iter().any(|c| !valid_class(c)) {
            return Some(
                "behaviour.classes: at least two classes, each share >= 0 and sizes 1..=25 m"
                    .into(),
            );
        }
        let scales = [
            self.scale,
            self.lateral_safe_scale,
            self.dense_scale,
            self.several_scale,
        ];
        if !scales.iter().all(|&x| x >= 0.0) {
            return Some(
                "behaviour.scale, lateral_safe_scale, dense_scale and several_scale must be >= 0"
                    .into(),
            );
        }
        let n = self.dense_vehicles;
        if n[0] > n[1] || n[1] > 40 {
            return Some(format!(
                "behaviour.dense_vehicles = {n:?} must be low <= high <= 40"
            ));
        }
        let dv = self.dense_dv;
        if !(dv[0].is_finite() && dv[1].is_finite() && dv[0] <= dv[1] && dv[0] >= -30.0) {
            return Some(format!(
                "behaviour.dense_dv = {dv:?} must be low <= high, low >= -30 m/s"
            ));
        }
        let shares = [
            self.dense_lane_change,
            self.traffic_share,
            self.dense_far_free,
        ];
        if shares.iter().any(|p| !(0.0..=1.0).contains(p)) {
            return Some(
                "behaviour.dense_lane_change, traffic_share and dense_far_free must be in 0..=1"
                    .into(),
            );
        }
        let dv = self.ordinary_dv;
        if !(dv[0].is_finite() && dv[1].is_finite() && dv[0] <= dv[1] && dv[0] >= -30.0) {
            return Some(format!(
                "behaviour.ordinary_dv = {dv:?} must be low <= high, low >= -30 m/s"
            ));
        }
        if !(0.0..=1.0).contains(&self.leader_share) {
            return Some("behaviour.leader_share must be in 0..=1".into());
        }
        if !(0.0..=1.0).contains(&self.noise_share) || !(0.0..=1.0).contains(&self.congestion_share)
        {
            return Some("behaviour.noise_share and congestion_share must be in 0..=1".into());
        }
        None
    }

    /// A vehicle size drawn from the classes (the ego's from the first two only).
    pub fn size(&self, rng: &mut StdRng, ego: bool) -> (f64, f64) {
        let classes = if ego {
            &self.classes[..2]
        } else {
            &self.classes[..]
        };
        let total: f64 = classes.iter().map(|c| c.share).sum();
        let mut u = rng.gen_range(0.0..total.max(1e-12));
        let c = classes
            .iter()
            .find(|c| {
                u -= c.share;
                u < 0.0
            })
            .unwrap_or(&classes[0]);
        (pick(rng, c.length), pick(rng, c.width))
    }

    /// Sizes and lane-change speeds of the three actors (the ego changes lanes at the lower
    /// half of the range).
    pub fn actors(&self, rng: &mut StdRng) -> [ActorTune; 3] {
        let ego_lat = [
            self.lat_speed[0],
            0.5 * (self.lat_speed[0] + self.lat_speed[1]),
        ];
        [
            (self.size(rng, true), pick(rng, ego_lat)),
            (self.size(rng, false), pick(rng, self.lat_speed)),
            (self.size(rng, false), pick(rng, self.lat_speed)),
        ]
        .map(|(size, lat)| ActorTune {
            size: Some(size),
            lat_speed: Some(lat),
            drift: None,
            wander: None,
        })
    }

    /// A recorded sample rate, Hz.
    pub fn rate(&self, rng: &mut StdRng) -> f64 {
        self.record_hz[rng.gen_range(0..self.record_hz.len())]
    }
}

fn valid_class(c: &VehicleClass) -> bool {
    let size_ok = |r: [f64; 2]| r[0] >= 1.0 && r[1] >= r[0] && r[1] <= 25.0;
    c.share >= 0.0 && size_ok(c.length) && size_ok(c.width)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn defaults_are_valid_and_draws_stay_in_range() {
        let s = BehaviourSpace::default();
        assert_eq!(s.invalid(), None);
        let mut rng = StdRng::seed_from_u64(1);
        let mut longest: f64 = 0.0;
        for _ in 0..500 {
            let a = s.actors(&mut rng);
            let (l, w) = a[0].size.unwrap();
            assert!(
                (3.5..=6.5).contains(&l) && (1.6..=2.1).contains(&w),
                "ego {l} x {w}"
            );
            let lat = a[1].lat_speed.unwrap();
            assert!((0.3..=3.0).contains(&lat));
            longest = longest.max(a[1].size.unwrap().0);
            assert!(s.record_hz.contains(&s.rate(&mut rng)));
        }
        assert!(longest > 12.0, "trucks and buses are drawn");
        let bad = BehaviourSpace {
            lat_speed: [2.0, 1.0],
            ..BehaviourSpace::default()
        };
        assert!(bad.invalid().unwrap().contains("lat_speed"));
    }
}
