//! A scorer that alerts when either of two does: a model (an MLCP) or the time-to-collision
//! rule (`scan --or-ttc S`, or a model card's alert policy). On SUMO's logs the MLCP and the
//! TTC rule alert different collisions (docs/, "The bundled model's alert policy"), so the
//! bundled model's card makes their union its default ([`Policy`]).
//!
//! Each window's row is the model's features followed by two columns: the time to collision at
//! the window's end, and whether the two vehicles head the same way then (within
//! [`super::scorer::SAME_DIRECTION_DEG`]). The score is the model's, set to 0 where they do not
//! (the model was trained on same-direction traffic only: oncoming and crossing traffic is the
//! TTC rule's alone), and raised to 1 where the TTC rule fires, so a TTC alert passes any
//! threshold below 1 and the model's threshold still governs the rest.

use super::scorer::{Source, TtcRule, WindowScorer, WindowTiming};
use super::MlcpScorer;
use mlcp_features::road::RoadFrame;
use mlcp_features::{StepCache, Traffic};
use mlcp_frame::ActorTrack;
use mlcp_model::Mlcp;
use std::cell::RefCell;

/// How a union alerts: the TTC rule's horizon, lateral cap and motion model, and the model's
/// threshold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Union {
    pub ttc_s: f64,
    /// The model's threshold within the union.
    pub threshold: f64,
    /// [`TtcRule::lateral_s`].
    pub lateral_s: Option<f64>,
    /// [`TtcRule::accel`].
    pub accel: bool,
}

/// `--ttc-accel` / `--no-ttc-accel`: whether the TTC rule extrapolates accelerations, when a
/// flag says so; `None` leaves it to the card's policy (none: constant velocity).
pub type AccelFlag = Option<bool>;

/// A policy's scorer, and how it alerts when it is a union.
pub type PolicyScorer = (Box<dyn WindowScorer>, Option<Union>);

/// How a model file alerts: `scan`, `query` and `eval --experiment transfer` read it from
/// their `--model-only` and `--or-ttc` flags.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Policy {
    /// The card's alert policy ([`mlcp_model::card::AlertPolicy`]) if it has one, else the
    /// model alone at its stored threshold.
    Stored,
    /// The model alone at its stored threshold (`--model-only`).
    ModelOnly,
    /// The model at its stored threshold or the TTC rule with this horizon (`--or-ttc S`).
    OrTtc(f64),
}

impl Policy {
    /// The policy of the flags `--model-only` and `--or-ttc S` (which exclude each other).
    pub fn from_flags(model_only: bool, or_ttc: Option<f64>) -> Result<Policy, String> {
        match (model_only, or_ttc) {
            (true, Some(_)) => Err("--model-only and --or-ttc exclude each other".into()),
            (true, None) => Ok(Policy::ModelOnly),
            (false, Some(s)) => Ok(Policy::OrTtc(horizon("--or-ttc", s)?)),
            (false, None) => Ok(Policy::Stored),
        }
    }

    /// `--ttc-lateral S`: a non-negative number of seconds, or `inf` for no cap (the whole
    /// horizon, overriding a card's stored cap).
    pub fn check_ttc_lateral(s: Option<f64>) -> Result<Option<f64>, String> {
        match s {
            Some(s) if s.is_nan() || s < 0.0 => Err(format!(
                "--ttc-lateral {s}: the lateral extrapolation must be a non-negative number of \
                 seconds (or inf for none)"
            )),
            s => Ok(s),
        }
    }

    /// The TTC rule's lateral cap: the `--ttc-lateral` flag's (checked by
    /// [`Policy::check_ttc_lateral`]; `inf`: none) when given, else `stored` (a card's).
    pub fn lateral(flag: Option<f64>, stored: Option<f64>) -> Option<f64> {
        match flag {
            Some(l) if l.is_infinite() => None,
            Some(l) => Some(l),
            None => stored,
        }
    }

    /// Refuses a threshold override `p` of 1 or more for a union: its TTC alerts score 1, so
    /// such a threshold would silence the TTC rule without a word.
    pub fn check_union_threshold(p: Option<f64>) -> Result<(), String> {
        match p {
            Some(p) if p >= 1.0 => Err(format!(
                "--threshold {p}: with the time-to-collision rule in the union (the card's alert \
                 policy or --or-ttc) the rule's alerts score 1, so a threshold of 1 or more would \
                 silence it; use --model-only or --ttc S for one rule alone"
            )),
            _ => Ok(()),
        }
    }

    /// The scorer this policy gives `model`, and how it alerts when it is a union.
    /// `ttc_lateral`: the `--ttc-lateral` flag ([`Policy::lateral`]): the union's TTC rule
    /// extrapolates lateral motion for at most that long ([`TtcRule::lateral_s`]); without it
    /// the card's policy's cap applies (`--or-ttc S` has none). `threshold`: the caller's
    /// `--threshold` override, which becomes the model's threshold within a union (so the
    /// scorer's name says it), refused there when it is 1 or more
    /// ([`Policy::check_union_threshold`]).
    pub fn scorer(
        self,
        model: Mlcp,
        ttc_lateral: Option<f64>,
        threshold: Option<f64>,
    ) -> Result<PolicyScorer, String> {
        self.scorer_with(model, ttc_lateral, None, threshold)
    }

    /// [`Policy::scorer`] with the `--ttc-accel` / `--no-ttc-accel` flag ([`AccelFlag`]): the
    /// union's TTC rule extrapolates accelerations ([`TtcRule::accel`]) when the flag says so,
    /// else when the card's policy does (`--or-ttc S` has none).
    pub fn scorer_with(
        self,
        model: Mlcp,
        ttc_lateral: Option<f64>,
        ttc_accel: AccelFlag,
        threshold: Option<f64>,
    ) -> Result<PolicyScorer, String> {
        let stored = model.card().alert_policy.clone();
        let model_threshold = model.threshold();
        let inner: Box<dyn WindowScorer> = Box::new(MlcpScorer::new(model));
        let (ttc_s, union_threshold, stored_lateral, stored_accel) = match (self, stored) {
            (Policy::ModelOnly, _) | (Policy::Stored, None) => return Ok((inner, None)),
            (Policy::Stored, Some(a)) => (a.ttc_s, Some(a.threshold), a.ttc_lateral_s, a.ttc_accel),
            (Policy::OrTtc(s), _) => (s, None, None, false),
        };
        let accel = ttc_accel.unwrap_or(stored_accel);
        Policy::check_union_threshold(threshold)?;
        let lateral_s = Policy::lateral(ttc_lateral, stored_lateral);
        let mut union = OrTtc::new(inner, ttc_s)
            .with_ttc_lateral(lateral_s)
            .with_ttc_accel(accel);
        if let Some(p) = threshold.or(union_threshold) {
            union = union.with_threshold(p);
        }
        let threshold = threshold.or(union_threshold).unwrap_or(model_threshold);
        Ok((
            Box::new(union),
            Some(Union {
                ttc_s,
                threshold,
                lateral_s,
                accel,
            }),
        ))
    }
}

/// `s` when it is a positive, finite number of seconds (a TTC horizon given as `flag`).
pub fn horizon(flag: &str, s: f64) -> Result<f64, String> {
    if s.is_finite() && s > 0.0 {
        Ok(s)
    } else {
        Err(format!(
            "{flag} {s}: the horizon must be a positive number of seconds"
        ))
    }
}

thread_local! {
    /// The model's columns of a batch, copied out of the wider rows (reused across batches).
    static SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

/// `inner` or the TTC rule.
pub struct OrTtc {
    inner: Box<dyn WindowScorer>,
    ttc: TtcRule,
    /// The model's threshold within the union, when it is not `inner`'s own.
    threshold: Option<f64>,
}

impl OrTtc {
    /// The TTC rule's scan step is the model's, so both are read on the same grid.
    pub fn new(inner: Box<dyn WindowScorer>, ttc_s: f64) -> OrTtc {
        let ttc = TtcRule {
            ttc_s,
            scan_step_s: inner.timing().step_s,
            ..TtcRule::default()
        };
        OrTtc {
            inner,
            ttc,
            threshold: None,
        }
    }
    /// The union with its TTC rule's lateral motion extrapolated for at most `l` seconds.
    pub fn with_ttc_lateral(mut self, l: Option<f64>) -> OrTtc {
        self.ttc.lateral_s = l;
        self
    }
    /// The union with its TTC rule extrapolating accelerations ([`TtcRule::accel`]).
    pub fn with_ttc_accel(mut self, accel: bool) -> OrTtc {
        self.ttc.accel = accel;
        self
    }
    /// The union with the model alerting above `p` instead of at its own threshold.
    pub fn with_threshold(self, p: f64) -> OrTtc {
        OrTtc {
            threshold: Some(p),
            ..self
        }
    }
    pub fn inner(&self) -> &dyn WindowScorer {
        self.inner.as_ref()
    }

    /// The union's two columns at `t` from one pair of states: the TTC rule's time to
    /// collision, and 1 where the two head the same way ([`super::scorer::same_direction`]),
    /// else 0. `false` when a track has no state at `t`.
    fn ttc_and_direction(
        &self,
        ego: &ActorTrack,
        other: &ActorTrack,
        t: f64,
        out: &mut [f64],
    ) -> bool {
        let (Some(e), Some(o)) = (ego.at(t), other.at(t)) else {
            return false;
        };
        out[0] = self.ttc.ttc(&e, &o);
        out[1] = f64::from(u8::from(super::scorer::same_direction(&e, &o)));
        true
    }
}

impl WindowScorer for OrTtc {
    fn name(&self) -> String {
        match self.threshold {
            Some(p) => format!("{}@{p}|{}", self.inner.name(), self.ttc.name()),
            None => format!("{}|{}", self.inner.name(), self.ttc.name()),
        }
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
        self.inner.n_features() + 2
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
        let (model, rest) = out.split_at_mut(self.inner.n_features());
        self.inner.features(road, traffic, ego, other, t_end, model)
            && self.ttc_and_direction(ego, other, t_end, rest)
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
        let (model, rest) = out.split_at_mut(self.inner.n_features());
        let t_end = k as f64 * self.inner.timing().step_s;
        self.inner
            .grid_features(steps, road, traffic, ego, other, k, model)
            && self.ttc_and_direction(ego, other, t_end, rest)
    }
    fn score_batch(&self, rows: &[f64], out: &mut Vec<f64>) {
        let mut sources = Vec::with_capacity(rows.len() / self.n_features());
        self.union_scores(rows, f64::INFINITY, f64::NEG_INFINITY, out, &mut sources);
    }
    fn score_batch_above(&self, rows: &[f64], level: f64, out: &mut Vec<f64>) {
        let mut sources = Vec::with_capacity(rows.len() / self.n_features());
        self.union_scores(rows, level, level, out, &mut sources);
    }
    /// The model's scores, raised to 1 where the TTC rule fires; each window's source says
    /// which of the two put it at or above `level`. The model's scores below `level` are not
    /// exact.
    fn score_batch_sources(
        &self,
        rows: &[f64],
        level: f64,
        out: &mut Vec<f64>,
        sources: &mut Vec<Source>,
    ) {
        self.union_scores(rows, level, level, out, sources);
    }
    fn threshold(&self) -> f64 {
        self.threshold.unwrap_or_else(|| self.inner.threshold())
    }
    fn alert_level(&self, p: f64) -> f64 {
        self.inner.alert_level(p)
    }
    fn union_parts(&self) -> Option<(&dyn WindowScorer, f64, TtcRule)> {
        Some((self.inner.as_ref(), self.threshold(), self.ttc))
    }
}

impl OrTtc {
    /// The union's scores and sources at `level`; the model part scored exactly at or above
    /// `model_level` (everywhere at minus infinity).
    fn union_scores(
        &self,
        rows: &[f64],
        level: f64,
        model_level: f64,
        out: &mut Vec<f64>,
        sources: &mut Vec<Source>,
    ) {
        let nf = self.inner.n_features();
        SCRATCH.with(|scratch| {
            let mut model = scratch.borrow_mut();
            model.clear();
            for row in rows.chunks_exact(nf + 2) {
                model.extend_from_slice(&row[..nf]);
            }
            self.inner.score_batch_above(&model, model_level, out);
        });
        sources.clear();
        for (score, row) in out.iter_mut().zip(rows.chunks_exact(nf + 2)) {
            // Outside same-direction traffic the model has no say (see the module docs).
            if row[nf + 1] == 0.0 {
                *score = 0.0;
            }
            let mut src = Source::NONE;
            if *score >= level {
                src = src.or(Source::MODEL);
            }
            if row[nf] <= self.ttc.ttc_s {
                *score = 1.0;
                src = src.or(Source::TTC);
            }
            sources.push(src);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{scan_frame, EventKind, ScanSettings};
    use mlcp_fault::FaultConfig;
    use mlcp_testkit::scripted::{cut_in_and_ordinary, Script};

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

    fn alerts(f: &mlcp_frame::TrajectoryFrame, s: &dyn WindowScorer) -> Vec<(f64, f64)> {
        let scan = scan_frame(f, s, &ScanSettings::default(), &FaultConfig::default()).unwrap();
        scan.events
            .iter()
            .filter(|e| e.kind == EventKind::Alert)
            .map(|e| (e.start_t, e.end_t))
            .collect()
    }

    /// The shared small test forest (threshold 0.3) named `t`, with `policy` on its card.
    fn model(policy: Option<mlcp_model::card::AlertPolicy>) -> Mlcp {
        let (m, _) = mlcp_testkit::small_model();
        let card = mlcp_model::ModelCard {
            name: "t".into(),
            alert_policy: policy,
            ..m.card().clone()
        };
        Mlcp::new(m.spec().clone(), m.forest().unwrap().clone(), 0.3, card).unwrap()
    }

    #[test]
    fn the_card_s_alert_policy_is_the_default_and_model_only_sets_it_aside() {
        let a = mlcp_model::card::AlertPolicy {
            ttc_s: 2.5,
            threshold: 0.4,
            ttc_lateral_s: None,
            ttc_accel: false,
            method: "given".into(),
        };
        let union = |ttc_s, threshold, lateral_s| {
            Some(Union {
                ttc_s,
                threshold,
                lateral_s,
                accel: false,
            })
        };
        let nf = mlcp_features::FeatureSpec::default().n_features();
        let (s, u) = Policy::Stored
            .scorer(model(Some(a.clone())), None, None)
            .unwrap();
        assert_eq!(u, union(2.5, 0.4, None));
        assert_eq!(s.threshold(), 0.4);
        assert_eq!(s.n_features(), nf + 2);
        assert_eq!(s.name(), "mlcp:t@0.4|ttc<2.5s");
        let (s, u) = Policy::ModelOnly
            .scorer(model(Some(a.clone())), None, None)
            .unwrap();
        assert_eq!(u, None);
        assert_eq!((s.threshold(), s.n_features()), (0.3, nf));
        let (s, u) = Policy::Stored.scorer(model(None), None, None).unwrap();
        assert_eq!(u, None);
        assert_eq!((s.threshold(), s.n_features()), (0.3, nf));
        // An explicit --or-ttc keeps the model's stored threshold, whatever the card's policy.
        let (s, u) = Policy::OrTtc(1.5)
            .scorer(model(Some(a.clone())), None, None)
            .unwrap();
        assert_eq!(u, union(1.5, 0.3, None));
        assert_eq!((s.threshold(), s.n_features()), (0.3, nf + 2));
        // A --threshold override is the union's model threshold, and its name says so.
        let (s, u) = Policy::Stored
            .scorer(model(Some(a.clone())), None, Some(0.2))
            .unwrap();
        assert_eq!(u, union(2.5, 0.2, None));
        assert_eq!(
            (s.threshold(), s.name().as_str()),
            (0.2, "mlcp:t@0.2|ttc<2.5s")
        );
        // A stored lateral cap applies unless --ttc-lateral replaces it (inf: none);
        // --or-ttc S does not take the card's cap.
        let capped = mlcp_model::card::AlertPolicy {
            ttc_lateral_s: Some(1.5),
            ..a
        };
        let (s, u) = Policy::Stored
            .scorer(model(Some(capped.clone())), None, None)
            .unwrap();
        assert_eq!(u, union(2.5, 0.4, Some(1.5)));
        assert_eq!(s.name(), "mlcp:t@0.4|ttc<2.5s,lat1.5s");
        let (_, u) = Policy::Stored
            .scorer(model(Some(capped.clone())), Some(0.5), None)
            .unwrap();
        assert_eq!(u, union(2.5, 0.4, Some(0.5)));
        let (s, u) = Policy::Stored
            .scorer(model(Some(capped.clone())), Some(f64::INFINITY), None)
            .unwrap();
        assert_eq!(u, union(2.5, 0.4, None));
        assert_eq!(s.name(), "mlcp:t@0.4|ttc<2.5s");
        let (_, u) = Policy::OrTtc(2.0)
            .scorer(model(Some(capped)), None, None)
            .unwrap();
        assert_eq!(u, union(2.0, 0.3, None));
    }

    #[test]
    fn policy_flags_refuse_bad_horizons_and_both_at_once() {
        assert_eq!(Policy::from_flags(false, None), Ok(Policy::Stored));
        assert_eq!(Policy::from_flags(true, None), Ok(Policy::ModelOnly));
        assert_eq!(Policy::from_flags(false, Some(2.0)), Ok(Policy::OrTtc(2.0)));
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = Policy::from_flags(false, Some(bad)).unwrap_err();
            assert!(e.contains("positive number of seconds"), "{e}");
        }
        assert!(Policy::from_flags(true, Some(2.0))
            .unwrap_err()
            .contains("exclude each other"));
        assert_eq!(Policy::check_ttc_lateral(Some(1.5)), Ok(Some(1.5)));
        assert_eq!(Policy::check_ttc_lateral(None), Ok(None));
        assert!(Policy::check_ttc_lateral(Some(-1.0)).is_err());
        assert!(Policy::check_ttc_lateral(Some(f64::NAN)).is_err());
        assert_eq!(
            Policy::check_ttc_lateral(Some(f64::INFINITY)),
            Ok(Some(f64::INFINITY))
        );
        assert_eq!(Policy::lateral(Some(f64::INFINITY), Some(1.5)), None);
        assert_eq!(Policy::lateral(None, Some(1.5)), Some(1.5));
        assert_eq!(Policy::lateral(Some(0.5), None), Some(0.5));
        assert!(Policy::check_union_threshold(Some(0.99)).is_ok());
        assert!(Policy::check_union_threshold(None).is_ok());
        assert!(Policy::check_union_threshold(Some(1.0))
            .unwrap_err()
            .contains("silence it"));
    }

    #[test]
    fn the_union_with_a_silent_model_alerts_as_the_ttc_rule_does() {
        let (cut, safe) = cut_in_and_ordinary();
        let or = OrTtc::new(Box::new(Fixed(0.0, 2)), 2.5);
        assert_eq!(or.name(), "never|ttc<2.5s");
        assert_eq!(or.n_features(), 4);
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
        // Rows: (model feature, TTC, same direction): TTC 1 s; beyond the horizon; beyond the
        // horizon with the other heading another way (the model has no say there); TTC 1 s
        // with the other heading another way (the rule still fires).
        let inf = f64::INFINITY;
        or.score_batch(
            &[0.0, 1.0, 1.0, 0.0, inf, 1.0, 0.0, inf, 0.0, 0.0, 1.0, 0.0],
            &mut out,
        );
        assert_eq!(out, vec![1.0, 0.4, 0.0, 1.0]);
    }

    #[test]
    fn the_union_s_model_scores_same_direction_traffic_only() {
        // An oncoming car in the next lane: the model (always 0.9) may not alert on it, the
        // TTC rule (which sees it pass) does not either; a car ahead in the same lane heading
        // the same way is the model's.
        let oncoming = mlcp_testkit::scripted::frame(
            &[
                Script::new(0, 0.0, 0.0, 10.0),
                // Driving at −10 m/s: heading the other way.
                Script::new(1, 80.0, 3.5, -10.0),
            ],
            0.1,
            8.0,
        );
        let or = OrTtc::new(Box::new(Fixed(0.9, 1)), 2.5);
        assert!(
            alerts(&oncoming, &or).is_empty(),
            "{:?}",
            alerts(&oncoming, &or)
        );
        let ahead = mlcp_testkit::scripted::frame(
            &[
                Script::new(0, 0.0, 0.0, 10.0),
                Script::new(1, 20.0, 0.0, 10.0),
            ],
            0.1,
            8.0,
        );
        assert!(!alerts(&ahead, &or).is_empty());
    }
}
