//! Training the LSTM detector with candle on the CPU (the `lstm` feature): seeded initial
//! weights (candle's CPU generator cannot be seeded, so they are drawn here), seeded batch order,
//! Adam(W) on a numerically stable binary cross-entropy, early stopping on the validation windows
//! only (the best epoch's weights are kept). The result is a plain [`LstmNet`], which loads and
//! scores without candle.

use crate::data::WindowSet;
use candle_core::{DType, Device, Tensor, Var};
use candle_nn::rnn::{LSTMConfig, LSTM, RNN};
use candle_nn::{AdamW, Optimizer, ParamsAdamW, VarBuilder};
use mlcp_model::lstm_net::{LstmNet, LstmParams, LstmReport};
use mlcp_model::ModelError;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use std::collections::HashMap;
use std::time::Instant;

fn err(e: candle_core::Error) -> ModelError {
    ModelError::Training(format!("LSTM (candle): {e}"))
}

/// The trainable parameters, named as candle's LSTM expects them.
struct Params {
    w_ih: Var,
    w_hh: Var,
    b_ih: Var,
    b_hh: Var,
    w_out: Var,
    b_out: Var,
}

impl Params {
    /// PyTorch's initialisation: every weight uniform in ±1/√hidden, from `seed`.
    fn init(d: usize, h: usize, seed: u64) -> candle_core::Result<Params> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let k = 1.0 / (h as f32).sqrt();
        let mut var = |shape: &[usize]| {
            let n: usize = shape.iter().product();
            let v: Vec<f32> = (0..n).map(|_| rng.gen_range(-k..k)).collect();
            Var::from_vec(v, shape, &Device::Cpu)
        };
        Ok(Params {
            w_ih: var(&[4 * h, d])?,
            w_hh: var(&[4 * h, h])?,
            b_ih: var(&[4 * h])?,
            b_hh: var(&[4 * h])?,
            w_out: var(&[1, h])?,
            b_out: var(&[1])?,
        })
    }

    fn vars(&self) -> Vec<Var> {
        [
            &self.w_ih,
            &self.w_hh,
            &self.b_ih,
            &self.b_hh,
            &self.w_out,
            &self.b_out,
        ]
        .into_iter()
        .cloned()
        .collect()
    }

    /// Logits `[batch]` of standardised sequences `[batch, steps, d]`, through candle-nn's LSTM.
    fn logits(&self, xs: &Tensor, d: usize, h: usize) -> candle_core::Result<Tensor> {
        let ts: HashMap<String, Tensor> = [
            ("weight_ih_l0", &self.w_ih),
            ("weight_hh_l0", &self.w_hh),
            ("bias_ih_l0", &self.b_ih),
            ("bias_hh_l0", &self.b_hh),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v.as_tensor().clone()))
        .collect();
        let vb = VarBuilder::from_tensors(ts, DType::F32, &Device::Cpu);
        let lstm = LSTM::new(d, h, LSTMConfig::default(), vb)?;
        let states = lstm.seq(xs)?;
        let last = &states[states.len() - 1].h;
        last.matmul(&self.w_out.as_tensor().t()?)?
            .broadcast_add(self.b_out.as_tensor())?
            .squeeze(1)
    }

    fn values(v: &Var) -> candle_core::Result<Vec<f32>> {
        v.as_tensor().flatten_all()?.to_vec1()
    }
}

/// Mean binary cross-entropy of logits `z` against 0/1 targets `y`:
/// softplus(z) − y·z with softplus(z) = max(z, 0) + ln(1 + e^−|z|).
fn bce(z: &Tensor, y: &Tensor) -> candle_core::Result<Tensor> {
    let softplus = (z.relu()? + z.abs()?.neg()?.exp()?.affine(1.0, 1.0)?.log()?)?;
    (softplus - (z * y)?)?.mean_all()
}

/// Standardised f32 sequences `[n, steps, d]` and targets `[n]` of the rows `idx` of `set`.
fn batch(
    set: &WindowSet,
    idx: &[usize],
    mean: &[f64],
    scale: &[f64],
) -> candle_core::Result<(Tensor, Tensor)> {
    let d = mean.len();
    let steps = set.n_features / d;
    let mut xs = Vec::with_capacity(idx.len() * set.n_features);
    for &i in idx {
        for (j, v) in set.row(i).iter().enumerate() {
            xs.push(((v - mean[j % d]) * scale[j % d]) as f32);
        }
    }
    let ys: Vec<f32> = idx.iter().map(|&i| set.y[i] as f32).collect();
    Ok((
        Tensor::from_vec(xs, (idx.len(), steps, d), &Device::Cpu)?,
        Tensor::from_vec(ys, idx.len(), &Device::Cpu)?,
    ))
}

/// Fits on the rows of `set` where `val` is false and early-stops on those where it is true.
pub fn fit(
    set: &WindowSet,
    val: &[bool],
    step_dim: usize,
    p: &LstmParams,
) -> Result<LstmNet, ModelError> {
    let fit: Vec<usize> = (0..set.len()).filter(|&i| !val[i]).collect();
    let vidx: Vec<usize> = (0..set.len()).filter(|&i| val[i]).collect();
    if fit.is_empty() || vidx.is_empty() || step_dim == 0 || set.n_features % step_dim != 0 {
        return Err(ModelError::Training(format!(
            "LSTM needs fit and validation windows of whole steps: {} fit, {} validation, {} features in steps of {step_dim}",
            fit.len(),
            vidx.len(),
            set.n_features
        )));
    }
    let t0 = Instant::now();
    let (mean, scale) = mlcp_model::dtw_svm::step_standardisation(&set_rows(set, &fit), step_dim);
    let (h, d) = (p.hidden, step_dim);
    let params = Params::init(d, h, p.seed).map_err(err)?;
    let mut opt = AdamW::new(
        params.vars(),
        ParamsAdamW {
            lr: p.lr,
            ..Default::default()
        },
    )
    .map_err(err)?;
    let (vx, vy) = batch(set, &vidx, &mean, &scale).map_err(err)?;
    let mut rng = rand::rngs::StdRng::seed_from_u64(p.seed ^ 0x5eed);
    let mut order = fit.clone();
    let mut best: (f64, usize, Vec<Vec<f32>>) = (f64::INFINITY, 0, Vec::new());
    let mut epochs = 0;
    for epoch in 1..=p.max_epochs {
        epochs = epoch;
        order.shuffle(&mut rng);
        for chunk in order.chunks(p.batch.max(1)) {
            let (x, y) = batch(set, chunk, &mean, &scale).map_err(err)?;
            let loss = bce(&params.logits(&x, d, h).map_err(err)?, &y).map_err(err)?;
            opt.backward_step(&loss).map_err(err)?;
        }
        let vl: f32 = bce(&params.logits(&vx, d, h).map_err(err)?, &vy)
            .and_then(|l| l.to_scalar())
            .map_err(err)?;
        if (vl as f64) < best.0 {
            let snap = params
                .vars()
                .iter()
                .map(Params::values)
                .collect::<candle_core::Result<_>>()
                .map_err(err)?;
            best = (vl as f64, epoch, snap);
        } else if epoch - best.1 >= p.patience {
            break;
        }
    }
    let w = best.2;
    if w.len() != 6 {
        return Err(ModelError::Training(
            "LSTM validation loss was never finite".into(),
        ));
    }
    let net = LstmNet {
        input: d,
        hidden: h,
        mean,
        scale,
        w_ih: w[0].clone(),
        w_hh: w[1].clone(),
        b_ih: w[2].clone(),
        b_hh: w[3].clone(),
        w_out: w[4].clone(),
        b_out: w[5][0],
        report: LstmReport {
            params: *p,
            fit_windows: fit.len(),
            validation_windows: vidx.len(),
            epochs_run: epochs,
            best_epoch: best.1,
            best_validation_loss: best.0,
            train_time_s: t0.elapsed().as_secs_f64(),
        },
    };
    net.validate().map_err(ModelError::Training)?;
    Ok(net)
}

fn set_rows(set: &WindowSet, idx: &[usize]) -> Vec<f64> {
    idx.iter()
        .flat_map(|&i| set.row(i).iter().copied())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sequences of 10 steps × 2: positives ramp up in feature 0 late in the window.
    fn ramps(n: usize, seed: u64) -> WindowSet {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for i in 0..n {
            let pos = i % 2 == 0;
            let start = rng.gen_range(3..7);
            for s in 0..10 {
                let ramp = if pos && s >= start {
                    (s - start) as f64
                } else {
                    0.0
                };
                x.push(ramp + rng.gen_range(-0.5..0.5));
                x.push(rng.gen_range(-1.0..1.0));
            }
            y.push(pos as u8);
        }
        WindowSet {
            lead_s: 1.0,
            n_features: 20,
            x,
            y,
            path_index: (0..n).collect(),
            skipped: 0,
            late_avoider: Vec::new(),
        }
    }

    fn small() -> LstmParams {
        LstmParams {
            hidden: 8,
            lr: 1e-2,
            batch: 32,
            max_epochs: 40,
            patience: 8,
            seed: 3,
        }
    }

    #[test]
    fn learns_late_ramps_and_is_deterministic() {
        let set = ramps(200, 1);
        let val: Vec<bool> = (0..200).map(|i| i % 5 == 0).collect();
        let a = fit(&set, &val, 2, &small()).unwrap();
        let b = fit(&set, &val, 2, &small()).unwrap();
        // Same seed, same weights, bit for bit (only the measured training time differs).
        let weights = |n: &LstmNet| {
            (
                n.w_ih.clone(),
                n.w_hh.clone(),
                n.b_ih.clone(),
                n.b_hh.clone(),
                n.w_out.clone(),
                n.b_out,
            )
        };
        assert_eq!(weights(&a), weights(&b));
        assert_eq!(a.report.best_epoch, b.report.best_epoch);
        assert!(a.report.best_epoch < a.report.epochs_run || a.report.epochs_run == 40);
        let test = ramps(100, 2);
        let s = a.score_rows(&test.x, 20);
        assert_eq!(s, b.score_rows(&test.x, 20));
        // Another seed starts elsewhere.
        let c = fit(&set, &val, 2, &LstmParams { seed: 4, ..small() }).unwrap();
        assert_ne!(weights(&a), weights(&c));
        let right = s
            .iter()
            .zip(&test.y)
            .filter(|(s, &y)| (**s > 0.5) == (y == 1))
            .count();
        assert!(right >= 90, "{right}/100");
    }

    #[test]
    fn plain_forward_matches_candle() {
        let set = ramps(20, 4);
        let p = Params::init(2, 5, 9).unwrap();
        let idx: Vec<usize> = (0..20).collect();
        let (mean, scale) = (vec![0.0, 0.0], vec![1.0, 1.0]);
        let (x, _) = batch(&set, &idx, &mean, &scale).unwrap();
        let candle: Vec<f32> = p.logits(&x, 2, 5).unwrap().to_vec1().unwrap();
        let v = |v: &Var| Params::values(v).unwrap();
        let net = LstmNet {
            input: 2,
            hidden: 5,
            mean,
            scale,
            w_ih: v(&p.w_ih),
            w_hh: v(&p.w_hh),
            b_ih: v(&p.b_ih),
            b_hh: v(&p.b_hh),
            w_out: v(&p.w_out),
            b_out: v(&p.b_out)[0],
            report: LstmReport::untrained(small()),
        };
        let mut s = net.scratch();
        for (i, c) in candle.iter().enumerate() {
            let plain = net.logit(set.row(i), &mut s);
            assert!((plain - c).abs() < 1e-5, "{plain} vs {c}");
        }
    }

    #[test]
    fn no_validation_windows_is_an_error() {
        let set = ramps(20, 5);
        let e = fit(&set, &[false; 20], 2, &small()).unwrap_err();
        assert!(e.to_string().contains("validation"), "{e}");
    }
}
