//! Exposure of one track: the distance driven and the time covered, robust to position jitter
//! and to gaps in the recording.
//!
//! Summing sample-to-sample distances counts position noise as driving: a stopped car whose
//! position jitters by 10 cm at 20 Hz "drives" about 9 km an hour. Here the distance is summed
//! between *anchor* points at least [`MIN_STEP_M`] apart (a chord of 2 m on a 100 m radius
//! curve is 0.0003 % short of the arc; jitter σ adds about σ² / 2 m per step). A gap longer
//! than `max_gap_s` between two samples ends a stretch: neither its time nor its distance is
//! counted (what happened in it is not observed, and neither are its events).

/// Anchors are at least this far apart (m).
pub const MIN_STEP_M: f64 = 2.0;

/// What a track contributes to the exposure.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Exposure {
    /// Distance driven (m).
    pub distance_m: f64,
    /// Time covered by samples no more than `max_gap_s` apart (s).
    pub time_s: f64,
}

/// The exposure of the samples `(t, x, y)` (equal lengths, `t` increasing).
pub fn exposure(t: &[f64], x: &[f64], y: &[f64], max_gap_s: f64) -> Exposure {
    let n = t.len().min(x.len()).min(y.len());
    let mut out = Exposure::default();
    if n == 0 {
        return out;
    }
    let dist = |a: usize, b: usize| (x[b] - x[a]).hypot(y[b] - y[a]);
    let mut anchor = 0;
    for i in 1..n {
        let dt = t[i] - t[i - 1];
        // A NaN step counts as a gap.
        if dt.is_nan() || dt > max_gap_s {
            out.distance_m += dist(anchor, i - 1);
            anchor = i;
            continue;
        }
        out.time_s += dt;
        let d = dist(anchor, i);
        if d >= MIN_STEP_M {
            out.distance_m += d;
            anchor = i;
        }
    }
    out.distance_m += dist(anchor, n - 1);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn line(dt: f64, secs: f64, v: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = (secs / dt).round() as usize + 1;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let x = t.iter().map(|&t| v * t).collect();
        (t.clone(), x, vec![0.0; n])
    }

    #[test]
    fn straight_line_is_exact() {
        let (t, x, y) = line(0.05, 100.0, 30.0);
        let e = exposure(&t, &x, &y, 1.0);
        assert!((e.distance_m - 3000.0).abs() < 1e-6, "{e:?}");
        assert!((e.time_s - 100.0).abs() < 1e-9);
    }

    #[test]
    fn gaps_are_not_counted() {
        // 0..10 s and 20..30 s at 10 m/s, nothing in between (a 10 s gap).
        let (mut t, mut x, mut y) = line(0.1, 10.0, 10.0);
        let (t2, x2, y2) = line(0.1, 10.0, 10.0);
        t.extend(t2.iter().map(|v| v + 20.0));
        x.extend(x2.iter().map(|v| v + 200.0));
        y.extend(y2);
        let e = exposure(&t, &x, &y, 1.0);
        assert!((e.distance_m - 200.0).abs() < 1e-6, "{e:?}");
        assert!((e.time_s - 20.0).abs() < 1e-9, "{e:?}");
    }

    #[test]
    fn jitter_does_not_become_distance() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        // One hour stopped at 20 Hz with ±0.15 m jitter, then 60 s at 20 m/s with the same jitter.
        let mut t = Vec::new();
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for i in 0..(3600 * 20 + 60 * 20) {
            let ti = i as f64 / 20.0;
            let moving = (ti - 3600.0).max(0.0) * 20.0;
            t.push(ti);
            x.push(moving + rng.gen_range(-0.15..0.15));
            y.push(rng.gen_range(-0.15..0.15));
        }
        let e = exposure(&t, &x, &y, 1.0);
        // The naive sum would be ~10 km.
        assert!((e.distance_m - 1200.0).abs() < 3.0, "{e:?}");
        assert!((e.time_s - 3660.0).abs() < 0.1);
    }

    #[test]
    fn curves_lose_almost_nothing_and_empty_is_zero() {
        let r = 100.0;
        let t: Vec<f64> = (0..=2000).map(|i| i as f64 * 0.05).collect();
        let x: Vec<f64> = t.iter().map(|&t| r * (0.2 * t).cos()).collect();
        let y: Vec<f64> = t.iter().map(|&t| r * (0.2 * t).sin()).collect();
        let arc = r * 0.2 * 100.0;
        let e = exposure(&t, &x, &y, 1.0);
        assert!((e.distance_m - arc).abs() / arc < 1e-4, "{e:?} vs {arc}");
        assert_eq!(exposure(&[], &[], &[], 1.0), Exposure::default());
        assert_eq!(exposure(&[0.0], &[1.0], &[1.0], 1.0), Exposure::default());
        // A NaN time step is a gap, not a panic.
        let e = exposure(&[0.0, f64::NAN, 2.0], &[0.0, 5.0, 10.0], &[0.0; 3], 1.0);
        assert_eq!(e.time_s, 0.0);
    }
}
