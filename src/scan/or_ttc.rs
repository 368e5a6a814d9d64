//! A scorer that alerts when either of two does: a model (an MLCP) or the time-to-collision
//! rule (`scan --or-ttc S`). On SUMO's logs the MLCP and the TTC rule alert different
//! collisions (README, "The bundled model since stop 27"), so their union is a candidate
//! operating point; it is not the default.
//!
//! Each window's row is the model's features followed by one column, the time to collision at
//! the window's end. The score is the model's, raised to 1 where the TTC rule fires, so a TTC
//! alert passes any threshold below 1 and the model's threshold still governs the rest.

use super::scorer::{TtcRule, WindowScorer, WindowTiming};
use crate::features::{StepCache, Traffic};
use crate::frame::ActorTrack;
use crate::road::RoadFrame;
use std::cell::RefCell;

thread_local! {
    /// The model's columns of a batch, copied out of the wider rows (reused across batches).
    static SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

/// `inner` or the TTC rule.
pub struct OrTtc {
    inner: Box<dyn WindowScorer>,
    ttc: TtcRule,
}

impl OrTtc {
    /// The TTC rule's scan step is the model's, so both are read on the same grid.
    pub fn new(inner: Box<dyn WindowScorer>, ttc_s: f64) -> OrTtc {
        let ttc = TtcRule {
            ttc_s,
            scan_step_s: inner.timing().step_s,
            ..TtcRule::default()
        };
        OrTtc { inner, ttc }
    }
    pub fn inner(&self) -> &dyn WindowScorer {
        self.inner.as_ref()
    }
}

impl WindowScorer for OrTtc {
    fn name(&self) -> String {
        format!("{}|{}", self.inner.name(), self.ttc.name())
    }
    /// The model's windows; the lead is the longer of the two, so that a collision within
    /// either's horizon of an alert is matched to it.
    fn timing(&self) -> WindowTiming {
        let t = self.inner.timing();
        WindowTiming {
            lead_s: t.lead_s.max(self.ttc.ttc_s),
            ..t
        }
    }
    fn n_features(&self) -> usize {
        self.inner.n_features() + 1
    }
    fn uses_traffic(&self) -> bool {
        self.inner.uses_traffic()
    }
    fn features(
        &self,
        road: &RoadFrame,
        traffic: &Traffic,
        ego: &ActorTrack,
        other: &ActorTrack,
        t_end: f64,
        out: &mut [f64],
    ) -> bool {
        let (model, ttc) = out.split_at_mut(self.inner.n_features());
        self.inner.features(road, traffic, ego, other, t_end, model)
            && self.ttc.features(road, traffic, ego, other, t_end, ttc)
    }
    fn grid_features(
        &self,
        steps: &mut StepCache,
        road: &RoadFrame,
        traffic: &Traffic,
        ego: &ActorTrack,
        other: &ActorTrack,
        k: i64,
        out: &mut [f64],
    ) -> bool {
        let (model, ttc) = out.split_at_mut(self.inner.n_features());
        let t_end = k as f64 * self.inner.timing().step_s;
        self.inner
            .grid_features(steps, road, traffic, ego, other, k, model)
            && self.ttc.features(road, traffic, ego, other, t_end, ttc)
    }
    fn score_batch(&self, rows: &[f64], out: &mut Vec<f64>) {
        let nf = self.inner.n_features();
        SCRATCH.with(|scratch| {
            let mut model = scratch.borrow_mut();
            model.clear();
            for row in rows.chunks_exact(nf + 1) {
                model.extend_from_slice(&row[..nf]);
            }
            self.inner.score_batch(&model, out);
        });
        for (score, row) in out.iter_mut().zip(rows.chunks_exact(nf + 1)) {
            if row[nf] <= self.ttc.ttc_s {
                *score = 1.0;
            }
        }
    }
    fn threshold(&self) -> f64 {
        self.inner.threshold()
    }
    fn alert_level(&self, p: f64) -> f64 {
        self.inner.alert_level(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fault::FaultConfig;
    use crate::scan::scripted::cut_in_and_ordinary;
    use crate::scan::{scan_frame, EventKind, ScanSettings};

    /// Scores `score` everywhere from `nf` feature columns, each the window's end time, and
    /// checks that it is given only its own columns. `Fixed(0.0, 2)` is silent: with it the
    /// union is the TTC rule.
    struct Fixed(f64, usize);
    impl WindowScorer for Fixed {
        fn name(&self) -> String {
            if self.0 == 0.0 { "never" } else { "fixed" }.into()
        }
        fn timing(&self) -> WindowTiming {
            WindowTiming {
                lead_s: 1.0,
                window_s: 0.0,
                step_s: 0.2,
            }
        }
        fn n_features(&self) -> usize {
            self.1
        }
        fn features(
            &self,
            _: &RoadFrame,
            _: &Traffic,
            _: &ActorTrack,
            _: &ActorTrack,
            t_end: f64,
            out: &mut [f64],
        ) -> bool {
            out.fill(t_end);
            true
        }
        fn score_batch(&self, rows: &[f64], out: &mut Vec<f64>) {
            let nf = self.1;
            assert_eq!(rows.len() % nf, 0, "the model sees its own columns only");
            assert!(rows.chunks_exact(nf).all(|r| r.iter().all(|&x| x == r[0])));
            out.clear();
            out.extend(rows.chunks_exact(nf).map(|_| self.0));
        }
        fn threshold(&self) -> f64 {
            0.5
        }
    }

    fn alerts(f: &crate::frame::TrajectoryFrame, s: &dyn WindowScorer) -> Vec<(f64, f64)> {
        let scan = scan_frame(f, s, &ScanSettings::default(), &FaultConfig::default()).unwrap();
        scan.events
            .iter()
            .filter(|e| e.kind == EventKind::Alert)
            .map(|e| (e.start_t, e.end_t))
            .collect()
    }

    #[test]
    fn the_union_with_a_silent_model_alerts_as_the_ttc_rule_does() {
        let (cut, safe) = cut_in_and_ordinary();
        let or = OrTtc::new(Box::new(Fixed(0.0, 2)), 2.5);
        assert_eq!(or.name(), "never|ttc<2.5s");
        assert_eq!(or.n_features(), 3);
        assert_eq!(or.timing().lead_s, 2.5);
        let ttc = TtcRule::default();
        let got = alerts(&cut, &or);
        assert!(!got.is_empty(), "the cut-in is alerted");
        assert_eq!(got, alerts(&cut, &ttc));
        assert_eq!(alerts(&cut, &Fixed(0.0, 2)), vec![]);
        assert_eq!(alerts(&safe, &or), alerts(&safe, &ttc));
    }

    #[test]
    fn a_ttc_alert_raises_the_score_to_one_and_keeps_the_model_score_elsewhere() {
        let or = OrTtc::new(Box::new(Fixed(0.4, 1)), 2.5);
        let mut out = Vec::new();
        // Rows: (model feature, TTC): 1 s and beyond the horizon.
        or.score_batch(&[0.0, 1.0, 0.0, f64::INFINITY], &mut out);
        assert_eq!(out, vec![1.0, 0.4]);
    }
}
