//! The MLCP as a [`WindowScorer`]: the shared feature code ([`mlcp_features::window_features`])
//! and the model's batch scoring and stored threshold.

use super::{WindowScorer, WindowTiming};
use mlcp_features::road::RoadFrame;
use mlcp_features::{window_features, StepCache, Traffic};
use mlcp_frame::ActorTrack;
use mlcp_model::Mlcp;

/// Vote shares step by 1/n_trees, far coarser than this: `score ≥ threshold + EPS` is the
/// model's own rule `score > threshold`.
const STRICT_EPS: f64 = 1e-9;

/// Scores windows with a trained MLCP.
pub struct MlcpScorer {
    model: Mlcp,
}

impl MlcpScorer {
    pub fn new(model: Mlcp) -> Self {
        MlcpScorer { model }
    }
    pub fn model(&self) -> &Mlcp {
        &self.model
    }
}

impl WindowScorer for MlcpScorer {
    fn name(&self) -> String {
        let n = &self.model.card().name;
        if n.is_empty() {
            "mlcp".into()
        } else {
            format!("mlcp:{n}")
        }
    }
    fn timing(&self) -> WindowTiming {
        let s = self.model.spec();
        WindowTiming {
            lead_s: s.lead_s,
            window_s: s.window_s,
            step_s: s.step_s,
        }
    }
    fn n_features(&self) -> usize {
        self.model.spec().n_features()
    }
    fn uses_traffic(&self) -> bool {
        true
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
        window_features(self.model.spec(), road, traffic, ego, other, t_end, out).is_ok()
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
        let spec = self.model.spec();
        steps
            .window(spec, road, traffic, ego, other, k, out)
            .is_ok()
    }
    fn score_batch(&self, rows: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.model.score_batch(rows, self.n_features()));
    }
    fn score_batch_above(&self, rows: &[f64], level: f64, out: &mut Vec<f64>) {
        out.clear();
        out.extend(self.model.score_batch_above(rows, self.n_features(), level));
    }
    fn threshold(&self) -> f64 {
        self.model.threshold()
    }
    /// The model alerts when its vote share is strictly above the threshold.
    fn alert_level(&self, p: f64) -> f64 {
        p + STRICT_EPS
    }
}
