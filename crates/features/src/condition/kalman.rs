//! A constant-acceleration Kalman filter with a Rauch–Tung–Striebel smoother for one coordinate
//! of one track segment: state (position, velocity, acceleration), measurements of position and
//! (optionally) velocity, white-jerk process noise. Fixed-size arrays; the per-sample scratch
//! lives in a [`Scratch`] the caller keeps, so nothing is allocated per sample. O(n).

/// 3 × 3 matrices and 3-vectors on the stack.
type M3 = [[f64; 3]; 3];
type V3 = [f64; 3];

/// Noise parameters of one smoothed coordinate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Noise {
    /// Spectral density of the white jerk (units²/s⁵): how fast acceleration may change.
    pub q: f64,
    /// Standard deviation of a position measurement.
    pub sigma_p: f64,
    /// Standard deviation of a velocity measurement; `None`: velocity is not measured.
    pub sigma_v: Option<f64>,
}

/// Per-sample buffers of the forward pass, reused across segments.
#[derive(Default, Debug)]
pub struct Scratch {
    x_pred: Vec<V3>,
    p_pred: Vec<M3>,
    x_filt: Vec<V3>,
    p_filt: Vec<M3>,
}

fn mul(a: &M3, b: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    c
}

fn mul_v(a: &M3, v: &V3) -> V3 {
    [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
}

fn transpose(a: &M3) -> M3 {
    [0, 1, 2].map(|i| [a[0][i], a[1][i], a[2][i]])
}

/// Inverse of a symmetric positive-definite 3 × 3 matrix (adjugate over determinant).
fn inv(m: &M3) -> M3 {
    let [[a, b, c], [d, e, f], [g, h, i]] = *m;
    let (ca, cb, cc) = (e * i - f * h, f * g - d * i, d * h - e * g);
    let det = a * ca + b * cb + c * cc;
    let k = if det.abs() > 0.0 { 1.0 / det } else { 0.0 };
    [
        [ca * k, (c * h - b * i) * k, (b * f - c * e) * k],
        [cb * k, (a * i - c * g) * k, (c * d - a * f) * k],
        [cc * k, (b * g - a * h) * k, (a * e - b * d) * k],
    ]
}

fn transition(dt: f64) -> M3 {
    [[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]]
}

/// Discrete white-jerk process noise over `dt`.
fn process(dt: f64, q: f64) -> M3 {
    let (d2, d3) = (dt * dt, dt * dt * dt);
    let (d4, d5) = (d3 * dt, d3 * d2);
    [
        [q * d5 / 20.0, q * d4 / 8.0, q * d3 / 6.0],
        [q * d4 / 8.0, q * d3 / 3.0, q * d2 / 2.0],
        [q * d3 / 6.0, q * d2 / 2.0, q * dt],
    ]
}

/// Measurement update with position `z` (and velocity `zv` when measured).
fn update(x: &mut V3, p: &mut M3, z: f64, zv: f64, n: &Noise) {
    let rp = n.sigma_p * n.sigma_p;
    match n.sigma_v {
        Some(sv) => {
            let rv = sv * sv;
            let s = [[p[0][0] + rp, p[0][1]], [p[1][0], p[1][1] + rv]];
            let det = s[0][0] * s[1][1] - s[0][1] * s[1][0];
            let si = [
                [s[1][1] / det, -s[0][1] / det],
                [-s[1][0] / det, s[0][0] / det],
            ];
            // K = P Hᵀ S⁻¹ (3 × 2), H picks position and velocity.
            let k: [[f64; 2]; 3] = [0, 1, 2].map(|i| {
                [
                    p[i][0] * si[0][0] + p[i][1] * si[1][0],
                    p[i][0] * si[0][1] + p[i][1] * si[1][1],
                ]
            });
            let (y0, y1) = (z - x[0], zv - x[1]);
            for i in 0..3 {
                x[i] += k[i][0] * y0 + k[i][1] * y1;
            }
            let old = *p;
            for i in 0..3 {
                for j in 0..3 {
                    p[i][j] = old[i][j] - k[i][0] * old[0][j] - k[i][1] * old[1][j];
                }
            }
        }
        None => {
            let s = p[0][0] + rp;
            let k = [p[0][0] / s, p[1][0] / s, p[2][0] / s];
            let y = z - x[0];
            let old = *p;
            for i in 0..3 {
                x[i] += k[i] * y;
                for j in 0..3 {
                    p[i][j] = old[i][j] - k[i] * old[0][j];
                }
            }
        }
    }
}

/// Smooths one segment in place: `pos` and `vel` are the measurements on entry and the smoothed
/// position and velocity on exit; `acc` receives the smoothed acceleration. `t` strictly
/// increasing. `vel` is ignored as a measurement when `noise.sigma_v` is `None`.
pub fn smooth(
    t: &[f64],
    pos: &mut [f64],
    vel: &mut [f64],
    acc: &mut [f64],
    noise: &Noise,
    s: &mut Scratch,
) {
    let n = t.len();
    if n == 0 {
        return;
    }
    for v in [&mut s.x_pred, &mut s.x_filt] {
        v.clear();
        v.resize(n, [0.0; 3]);
    }
    for v in [&mut s.p_pred, &mut s.p_filt] {
        v.clear();
        v.resize(n, [[0.0; 3]; 3]);
    }
    let v0 = if noise.sigma_v.is_some() { vel[0] } else { 0.0 };
    let big = 1e4;
    let mut x: V3 = [pos[0], v0, 0.0];
    let sv0 = noise.sigma_v.map_or(big, |s| s * s);
    let mut p: M3 = [
        [noise.sigma_p * noise.sigma_p, 0.0, 0.0],
        [0.0, sv0, 0.0],
        [0.0, 0.0, 100.0],
    ];
    for k in 0..n {
        if k > 0 {
            let f = transition(t[k] - t[k - 1]);
            x = mul_v(&f, &x);
            let mut pp = mul(&mul(&f, &p), &transpose(&f));
            let q = process(t[k] - t[k - 1], noise.q);
            for i in 0..3 {
                for j in 0..3 {
                    pp[i][j] += q[i][j];
                }
            }
            p = pp;
        }
        s.x_pred[k] = x;
        s.p_pred[k] = p;
        update(&mut x, &mut p, pos[k], vel[k], noise);
        s.x_filt[k] = x;
        s.p_filt[k] = p;
    }
    // Rauch–Tung–Striebel: x_s[k] = x_f[k] + C (x_s[k+1] − x_p[k+1]), C = P_f Fᵀ P_p⁻¹.
    let mut next = s.x_filt[n - 1];
    write(next, n - 1, pos, vel, acc);
    for k in (0..n - 1).rev() {
        let f = transition(t[k + 1] - t[k]);
        let c = mul(&mul(&s.p_filt[k], &transpose(&f)), &inv(&s.p_pred[k + 1]));
        let d = [0, 1, 2].map(|i| next[i] - s.x_pred[k + 1][i]);
        let corr = mul_v(&c, &d);
        next = [0, 1, 2].map(|i| s.x_filt[k][i] + corr[i]);
        write(next, k, pos, vel, acc);
    }
}

fn write(x: V3, k: usize, pos: &mut [f64], vel: &mut [f64], acc: &mut [f64]) {
    pos[k] = x[0];
    vel[k] = x[1];
    acc[k] = x[2];
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic Gaussian sample (Box–Muller over a small LCG) for the noise tests.
    fn gauss(state: &mut u64) -> f64 {
        let mut u = || {
            *state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((*state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (a, b) = (u(), u());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }

    fn noise() -> Noise {
        Noise {
            q: 2.0,
            sigma_p: 0.08,
            sigma_v: Some(0.15),
        }
    }

    #[test]
    fn constant_acceleration_is_recovered_exactly() {
        let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.05).collect();
        let mut p: Vec<f64> = t.iter().map(|&t| 3.0 + 20.0 * t - 1.5 * t * t).collect();
        let mut v: Vec<f64> = t.iter().map(|&t| 20.0 - 3.0 * t).collect();
        let mut a = vec![0.0; t.len()];
        smooth(
            &t,
            &mut p,
            &mut v,
            &mut a,
            &noise(),
            &mut Scratch::default(),
        );
        for k in 10..90 {
            assert!((a[k] + 3.0).abs() < 0.05, "a[{k}] = {}", a[k]);
            assert!((v[k] - (20.0 - 3.0 * t[k])).abs() < 0.01);
        }
    }

    #[test]
    fn tracker_noise_is_removed_from_speed_and_acceleration() {
        // A lane change (quintic, 3.5 m in 3.5 s) sampled at 20 Hz with the tracker
        // noise: position 0.08 m, velocity 0.15 m/s. Differencing gives ~2 m/s² of noise.
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.05).collect();
        let truth = |t: f64| {
            let s = ((t - 3.0) / 3.5).clamp(0.0, 1.0);
            let inside = if s > 0.0 && s < 1.0 { 1.0 } else { 0.0 };
            (
                3.5 * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5)),
                inside * 3.5 * 30.0 * (s * s - 2.0 * s.powi(3) + s.powi(4)) / 3.5,
                inside * 3.5 * 60.0 * (s - 3.0 * s * s + 2.0 * s.powi(3)) / 12.25,
            )
        };
        let mut rng = 7u64;
        let mut p: Vec<f64> = t
            .iter()
            .map(|&t| truth(t).0 + 0.08 * gauss(&mut rng))
            .collect();
        let mut v: Vec<f64> = t
            .iter()
            .map(|&t| truth(t).1 + 0.15 * gauss(&mut rng))
            .collect();
        let mut a = vec![0.0; t.len()];
        smooth(
            &t,
            &mut p,
            &mut v,
            &mut a,
            &noise(),
            &mut Scratch::default(),
        );
        let rms = |f: &dyn Fn(usize) -> f64| {
            ((20..180).map(|k| f(k).powi(2)).sum::<f64>() / 160.0).sqrt()
        };
        let ev = rms(&|k| v[k] - truth(t[k]).1);
        let ea = rms(&|k| a[k] - truth(t[k]).2);
        assert!(ev < 0.07, "velocity rms error {ev}");
        assert!(ea < 0.35, "acceleration rms error {ea}");
    }

    #[test]
    fn position_only_measurements_give_the_velocity() {
        let t: Vec<f64> = (0..60).map(|k| k as f64 * 0.1).collect();
        let mut p: Vec<f64> = t.iter().map(|&t| 25.0 * t).collect();
        let mut v = vec![f64::NAN; t.len()];
        let mut a = vec![0.0; t.len()];
        let n = Noise {
            sigma_v: None,
            ..noise()
        };
        smooth(&t, &mut p, &mut v, &mut a, &n, &mut Scratch::default());
        assert!((v[30] - 25.0).abs() < 1e-6, "{}", v[30]);
    }
}
