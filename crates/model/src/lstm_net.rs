//! A trained LSTM over a window's per-step feature sequence, as stored in a model file: its
//! weights, the step-feature standardisation, and a plain-Rust forward pass (so loading and
//! scoring never need candle; training does, behind the `lstm` feature, in [`super::lstm`]).
//!
//! Architecture: one LSTM layer (PyTorch/candle gate order i, f, g, o; both biases) over the
//! standardised step vectors, oldest step first; the last hidden state goes through one linear
//! unit to a logit; the score is its sigmoid, in [0, 1].

use serde::{Deserialize, Serialize};

/// LSTM training settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LstmParams {
    pub hidden: usize,
    /// Adam(W) learning rate.
    pub lr: f64,
    pub batch: usize,
    pub max_epochs: usize,
    /// Stop after this many epochs without a better validation loss (best weights kept).
    pub patience: usize,
    /// Seeds the initial weights and the batch order.
    pub seed: u64,
}

impl Default for LstmParams {
    fn default() -> Self {
        LstmParams {
            hidden: 32,
            lr: 3e-3,
            batch: 64,
            max_epochs: 150,
            patience: 15,
            seed: 0,
        }
    }
}

/// How training went.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LstmReport {
    pub params: LstmParams,
    pub fit_windows: usize,
    pub validation_windows: usize,
    pub epochs_run: usize,
    pub best_epoch: usize,
    pub best_validation_loss: f64,
    pub train_time_s: f64,
}

impl LstmReport {
    /// The report of weights that were not trained here (hand-set, in tests and examples).
    pub fn untrained(params: LstmParams) -> LstmReport {
        LstmReport {
            params,
            fit_windows: 0,
            validation_windows: 0,
            epochs_run: 0,
            best_epoch: 0,
            best_validation_loss: f64::NAN,
            train_time_s: 0.0,
        }
    }
}

/// The weights (f32, row-major as candle and PyTorch store them) and standardisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LstmNet {
    pub input: usize,
    pub hidden: usize,
    /// Per step-feature mean and 1/std (training windows, all steps).
    pub mean: Vec<f64>,
    pub scale: Vec<f64>,
    /// 4H × input.
    pub w_ih: Vec<f32>,
    /// 4H × H.
    pub w_hh: Vec<f32>,
    pub b_ih: Vec<f32>,
    pub b_hh: Vec<f32>,
    /// H.
    pub w_out: Vec<f32>,
    pub b_out: f32,
    pub report: LstmReport,
}

/// Per-thread scratch for [`LstmNet::logit`].
pub struct Scratch {
    h: Vec<f32>,
    c: Vec<f32>,
    gates: Vec<f32>,
    x: Vec<f32>,
}

fn sigmoid(v: f32) -> f32 {
    1.0 / (1.0 + (-v).exp())
}

impl LstmNet {
    /// Checks that the weight shapes agree and every value is finite.
    pub fn validate(&self) -> Result<(), String> {
        let (d, h) = (self.input, self.hidden);
        let shapes = [
            ("w_ih", self.w_ih.len(), 4 * h * d),
            ("w_hh", self.w_hh.len(), 4 * h * h),
            ("b_ih", self.b_ih.len(), 4 * h),
            ("b_hh", self.b_hh.len(), 4 * h),
            ("w_out", self.w_out.len(), h),
            ("mean", self.mean.len(), d),
            ("scale", self.scale.len(), d),
        ];
        if d == 0 || h == 0 {
            return Err(format!("LSTM input {d} and hidden {h} must be positive"));
        }
        for (name, got, want) in shapes {
            if got != want {
                return Err(format!("LSTM `{name}` has {got} values, expected {want}"));
            }
        }
        let finite = [&self.w_ih, &self.w_hh, &self.b_ih, &self.b_hh, &self.w_out]
            .iter()
            .all(|w| w.iter().all(|v| v.is_finite()))
            && self.b_out.is_finite();
        if !finite {
            return Err("LSTM weights contain NaN or infinity".into());
        }
        Ok(())
    }

    /// The architecture, optimiser and how training went, in one sentence (card and tables).
    pub fn describe(&self) -> String {
        let (p, r) = (&self.report.params, &self.report);
        format!(
            "LSTM (candle-nn on the CPU): 1 layer, {} standardised step features in, hidden {}, last hidden state -> 1 linear logit, sigmoid score; AdamW (lr {}, weight decay 0.01), batch {}, seed {}; fit on {} windows, early stopping on {} validation windows (best epoch {} of {} run, patience {}, max {}); {:.1} s",
            self.input, self.hidden, p.lr, p.batch, p.seed, r.fit_windows, r.validation_windows,
            r.best_epoch, r.epochs_run, p.patience, p.max_epochs, r.train_time_s
        )
    }

    pub fn scratch(&self) -> Scratch {
        Scratch {
            h: vec![0.0; self.hidden],
            c: vec![0.0; self.hidden],
            gates: vec![0.0; 4 * self.hidden],
            x: vec![0.0; self.input],
        }
    }

    /// The logit of one window (`n_steps × input` raw values, step-major).
    pub fn logit(&self, window: &[f64], s: &mut Scratch) -> f32 {
        let (d, h) = (self.input, self.hidden);
        s.h.fill(0.0);
        s.c.fill(0.0);
        for step in window.chunks_exact(d) {
            for (j, (x, v)) in s.x.iter_mut().zip(step).enumerate() {
                *x = ((v - self.mean[j]) * self.scale[j]) as f32;
            }
            for (r, g) in s.gates.iter_mut().enumerate() {
                let wi = &self.w_ih[r * d..(r + 1) * d];
                let wh = &self.w_hh[r * h..(r + 1) * h];
                *g = self.b_ih[r]
                    + self.b_hh[r]
                    + wi.iter().zip(&s.x).map(|(a, b)| a * b).sum::<f32>()
                    + wh.iter().zip(&s.h).map(|(a, b)| a * b).sum::<f32>();
            }
            let (gi, rest) = s.gates.split_at(h);
            let (gf, rest) = rest.split_at(h);
            let (gg, go) = rest.split_at(h);
            let cells = s.c.iter_mut().zip(s.h.iter_mut());
            for ((((c, hk), i), f), (g, o)) in cells.zip(gi).zip(gf).zip(gg.iter().zip(go)) {
                *c = sigmoid(*f) * *c + sigmoid(*i) * g.tanh();
                *hk = sigmoid(*o) * c.tanh();
            }
        }
        self.b_out + self.w_out.iter().zip(&s.h).map(|(a, b)| a * b).sum::<f32>()
    }

    /// Scores (sigmoid of the logit) of row-major windows of `n_features` values, in parallel.
    pub fn score_rows(&self, rows: &[f64], n_features: usize) -> Vec<f64> {
        use rayon::prelude::*;
        rows.par_chunks(n_features.max(1))
            .map_init(|| self.scratch(), |s, r| sigmoid(self.logit(r, s)) as f64)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> LstmNet {
        LstmNet {
            input: 1,
            hidden: 1,
            mean: vec![0.0],
            scale: vec![1.0],
            // Gates i, f, g, o.
            w_ih: vec![0.0, 0.0, 1.0, 0.0],
            w_hh: vec![0.0; 4],
            b_ih: vec![0.0; 4],
            b_hh: vec![0.0; 4],
            w_out: vec![2.0],
            b_out: -0.5,
            report: LstmReport::untrained(LstmParams::default()),
        }
    }

    #[test]
    fn forward_matches_a_hand_computation() {
        let net = tiny();
        net.validate().unwrap();
        // One step x = 1: i = f = o = σ(0) = 0.5, g = tanh(1); c = 0.5 tanh(1); h = 0.5 tanh(c).
        let c = 0.5 * 1f32.tanh();
        let h = 0.5 * c.tanh();
        let mut s = net.scratch();
        assert!((net.logit(&[1.0], &mut s) - (2.0 * h - 0.5)).abs() < 1e-6);
        // Two steps: the cell carries over with forget gate 0.5.
        let c2 = 0.5 * c + 0.5 * 1f32.tanh();
        let h2 = 0.5 * c2.tanh();
        assert!((net.logit(&[1.0, 1.0], &mut s) - (2.0 * h2 - 0.5)).abs() < 1e-6);
        let scores = net.score_rows(&[1.0, 1.0, 0.0, 0.0], 2);
        assert!((scores[0] - 1.0 / (1.0 + (-(2.0 * h2 - 0.5) as f64).exp())).abs() < 1e-6);
        assert!((scores[1] - 1.0 / (1.0 + 0.5f64.exp())).abs() < 1e-6);
    }

    #[test]
    fn bad_shapes_and_values_are_rejected() {
        let mut net = tiny();
        net.w_hh.pop();
        assert!(net.validate().unwrap_err().contains("w_hh"));
        let mut net = tiny();
        net.b_out = f32::NAN;
        assert!(net.validate().is_err());
    }
}
