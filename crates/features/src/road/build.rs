//! Estimating the reference line from one vehicle's path (the steps in the module docs).

use super::RoadFrame;
use mlcp_frame::ActorTrack;

/// Samples of the path closer in time than this are skipped (s).
const MIN_DT: f64 = 0.099;
/// Below this speed the yaw stands for the direction of travel (m/s).
const MIN_SPEED: f64 = 1.0;
/// Half-baseline of the curvature estimate (s).
const KAPPA_BASE_S: f64 = 0.5;
/// Half-window of the running median of curvature (s).
const MEDIAN_HALF_S: f64 = 5.0;
/// Half-window of the heading and offset corrections (s).
const MEAN_HALF_S: f64 = 30.0;
/// How far in time the path around a moment shapes the reference line there (s): the
/// corrections' half-window plus the median's and the curvature baseline's. A cut of the log
/// that reaches this far beyond a span gives that span the whole log's road frame, up to the
/// rounding of where the integration starts.
pub const CONTEXT_S: f64 = MEAN_HALF_S + MEDIAN_HALF_S + KAPPA_BASE_S;
/// Vertices closer than this merge (m).
const MIN_SPACING: f64 = 0.5;

/// The decimated path, relative to its first point.
struct Path {
    t: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    psi: Vec<f64>,
    /// Cumulative distance along the path (m).
    s: Vec<f64>,
}

pub(super) fn from_track(track: &ActorTrack, lane_width: f64) -> RoadFrame {
    let (ox, oy) = (track.x[0], track.y[0]);
    let p = decimate(track, ox, oy);
    if p.s[p.s.len() - 1] < 2.0 * MIN_SPACING {
        return straight(ox, oy, track.yaw[0], track.t[0], lane_width);
    }
    let kappa = running_median(&p.t, &curvature(&p), MEDIAN_HALF_S);
    let mut psi = integrate_heading(&p, &kappa);
    let err: Vec<f64> = p.psi.iter().zip(&psi).map(|(a, b)| a - b).collect();
    let corr = running_median(&p.t, &err, MEAN_HALF_S);
    psi.iter_mut().zip(&corr).for_each(|(a, c)| *a += c);
    let (mut rx, mut ry) = integrate_position(&p, &psi);
    let off: Vec<f64> = (0..p.t.len())
        .map(|i| {
            let (s, c) = psi[i].sin_cos();
            -(p.x[i] - rx[i]) * s + (p.y[i] - ry[i]) * c
        })
        .collect();
    let shift = running_mean(&p.t, &off, MEAN_HALF_S);
    for i in 0..rx.len() {
        let (s, c) = psi[i].sin_cos();
        rx[i] -= shift[i] * s;
        ry[i] += shift[i] * c;
    }
    let n = rx.len();
    let (t, x, y) = extend(
        &p.t,
        (&rx, &ry),
        [(psi[0], kappa[0]), (psi[n - 1], kappa[n - 1])],
    );
    assemble(ox, oy, &t, &x, &y, lane_width)
}

/// Length of the arcs added beyond both ends of the path (m): other vehicles ahead of the ego
/// at the end of the log (or behind it at the start) still see the curve.
const EXTEND_M: f64 = 150.0;
const EXTEND_STEP_M: f64 = 2.0;

/// The path with arcs of the end headings and curvatures added before its start and after its
/// end (the added vertices carry the end times).
fn extend(
    t: &[f64],
    (x, y): (&[f64], &[f64]),
    ends: [(f64, f64); 2],
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let k = (EXTEND_M / EXTEND_STEP_M) as usize;
    let n = x.len();
    let arc = |x0: f64, y0: f64, psi: f64, kappa: f64, dir: f64| {
        let (mut px, mut py, mut h) = (x0, y0, psi);
        (0..k)
            .map(|_| {
                let hm = h + 0.5 * dir * kappa * EXTEND_STEP_M;
                px += dir * EXTEND_STEP_M * hm.cos();
                py += dir * EXTEND_STEP_M * hm.sin();
                h += dir * kappa * EXTEND_STEP_M;
                (px, py)
            })
            .collect::<Vec<_>>()
    };
    let before = arc(x[0], y[0], ends[0].0, ends[0].1, -1.0);
    let after = arc(x[n - 1], y[n - 1], ends[1].0, ends[1].1, 1.0);
    let mut ot = Vec::with_capacity(n + 2 * k);
    let (mut ox, mut oy) = (Vec::with_capacity(n + 2 * k), Vec::with_capacity(n + 2 * k));
    for &(px, py) in before.iter().rev() {
        ot.push(t[0]);
        ox.push(px);
        oy.push(py);
    }
    ot.extend_from_slice(t);
    ox.extend_from_slice(x);
    oy.extend_from_slice(y);
    for &(px, py) in &after {
        ot.push(t[n - 1]);
        ox.push(px);
        oy.push(py);
    }
    (ot, ox, oy)
}

/// A straight two-vertex line (extended by extrapolation) through (x, y) along `yaw`.
pub(super) fn straight(x: f64, y: f64, yaw: f64, t: f64, lane_width: f64) -> RoadFrame {
    let (s, c) = yaw.sin_cos();
    let t0 = if t.is_finite() { t } else { 0.0 };
    assemble(x, y, &[t0, t0], &[0.0, c], &[0.0, s], lane_width)
}

fn decimate(track: &ActorTrack, ox: f64, oy: f64) -> Path {
    let n = track.len();
    let mut p = Path {
        t: Vec::with_capacity(n),
        x: Vec::with_capacity(n),
        y: Vec::with_capacity(n),
        psi: Vec::with_capacity(n),
        s: Vec::with_capacity(n),
    };
    let mut last_t = f64::NEG_INFINITY;
    for i in 0..n {
        if track.t[i] < last_t + MIN_DT && i + 1 != n {
            continue;
        }
        last_t = track.t[i];
        let (x, y) = (track.x[i] - ox, track.y[i] - oy);
        let speed = track.vx[i].hypot(track.vy[i]);
        let mut psi = if speed > MIN_SPEED {
            track.vy[i].atan2(track.vx[i])
        } else {
            track.yaw[i]
        };
        let s = match (p.x.last(), p.psi.last(), p.s.last()) {
            (Some(&px), Some(&pp), Some(&ps)) => {
                psi = pp + wrap(psi - pp);
                ps + (x - px).hypot(y - p.y[p.y.len() - 1])
            }
            _ => 0.0,
        };
        p.t.push(track.t[i]);
        p.x.push(x);
        p.y.push(y);
        p.psi.push(psi);
        p.s.push(s);
    }
    p
}

/// Curvature dψ/ds over a ±[`KAPPA_BASE_S`] baseline (NaN where the path barely moves).
fn curvature(p: &Path) -> Vec<f64> {
    let n = p.t.len();
    let (mut lo, mut hi) = (0usize, 0usize);
    (0..n)
        .map(|i| {
            while p.t[lo] < p.t[i] - KAPPA_BASE_S {
                lo += 1;
            }
            while hi + 1 < n && p.t[hi + 1] <= p.t[i] + KAPPA_BASE_S {
                hi += 1;
            }
            let ds = p.s[hi] - p.s[lo];
            if ds > 1.0 {
                (p.psi[hi] - p.psi[lo]) / ds
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// Median of the finite values within ±`half` s of each sample (0 when there are none): the
/// element at rank len/2 (in [`f64::total_cmp`] order) of a sorted window that slides with the
/// samples (one insertion and removal per step instead of a selection over the whole window).
fn running_median(t: &[f64], v: &[f64], half: f64) -> Vec<f64> {
    let n = t.len();
    let mut win: Vec<f64> = Vec::new();
    let (mut lo, mut next) = (0usize, 0usize);
    (0..n)
        .map(|i| {
            while t[lo] < t[i] - half {
                remove_sorted(&mut win, v[lo]);
                lo += 1;
            }
            // The window is lo..=hi with hi the last sample within t[i] + half (at least i).
            while next < n && (next <= i || t[next] <= t[i] + half) {
                insert_sorted(&mut win, v[next]);
                next += 1;
            }
            if win.is_empty() {
                return 0.0;
            }
            win[win.len() / 2]
        })
        .collect()
}

fn insert_sorted(win: &mut Vec<f64>, x: f64) {
    if x.is_finite() {
        let at = win.partition_point(|w| w.total_cmp(&x).is_lt());
        win.insert(at, x);
    }
}

fn remove_sorted(win: &mut Vec<f64>, x: f64) {
    if x.is_finite() {
        let at = win.partition_point(|w| w.total_cmp(&x).is_lt());
        win.remove(at);
    }
}

/// Mean of the values within ±`half` s of each sample (prefix sums).
fn running_mean(t: &[f64], v: &[f64], half: f64) -> Vec<f64> {
    let n = t.len();
    let mut pre = Vec::with_capacity(n + 1);
    pre.push(0.0);
    for x in v {
        pre.push(pre[pre.len() - 1] + x);
    }
    let (mut lo, mut hi) = (0usize, 0usize);
    (0..n)
        .map(|i| {
            while t[lo] < t[i] - half {
                lo += 1;
            }
            while hi + 1 < n && t[hi + 1] <= t[i] + half {
                hi += 1;
            }
            (pre[hi + 1] - pre[lo]) / (hi + 1 - lo) as f64
        })
        .collect()
}

fn integrate_heading(p: &Path, kappa: &[f64]) -> Vec<f64> {
    let mut psi = Vec::with_capacity(kappa.len());
    psi.push(p.psi[0]);
    for i in 1..kappa.len() {
        let ds = p.s[i] - p.s[i - 1];
        psi.push(psi[i - 1] + 0.5 * (kappa[i - 1] + kappa[i]) * ds);
    }
    psi
}

fn integrate_position(p: &Path, psi: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = psi.len();
    let (mut x, mut y) = (Vec::with_capacity(n), Vec::with_capacity(n));
    x.push(p.x[0]);
    y.push(p.y[0]);
    for i in 1..n {
        let ds = p.s[i] - p.s[i - 1];
        let (s, c) = (0.5 * (psi[i - 1] + psi[i])).sin_cos();
        x.push(x[i - 1] + ds * c);
        y.push(y[i - 1] + ds * s);
    }
    (x, y)
}

/// Merges close vertices and computes tangents, curvature and arc length.
fn assemble(ox: f64, oy: f64, t: &[f64], x: &[f64], y: &[f64], lane_width: f64) -> RoadFrame {
    let mut r = RoadFrame {
        ox,
        oy,
        px: Vec::with_capacity(x.len()),
        py: Vec::with_capacity(x.len()),
        tx: Vec::new(),
        ty: Vec::new(),
        kappa: Vec::new(),
        s: Vec::with_capacity(x.len()),
        t: Vec::with_capacity(x.len()),
        lane_width,
        lane_width_source: super::LaneWidthSource::Configured,
    };
    for i in 0..x.len() {
        if let (Some(&lx), Some(&ly)) = (r.px.last(), r.py.last()) {
            let d = (x[i] - lx).hypot(y[i] - ly);
            if d < MIN_SPACING && i + 1 != x.len() || d < 1e-6 {
                continue;
            }
            r.s.push(r.s[r.s.len() - 1] + d);
        } else {
            r.s.push(0.0);
        }
        r.px.push(x[i]);
        r.py.push(y[i]);
        r.t.push(t[i]);
    }
    tangents(&mut r);
    r
}

fn tangents(r: &mut RoadFrame) {
    let n = r.px.len();
    let seg: Vec<(f64, f64)> = (0..n - 1)
        .map(|i| {
            let len = r.s[i + 1] - r.s[i];
            ((r.px[i + 1] - r.px[i]) / len, (r.py[i + 1] - r.py[i]) / len)
        })
        .collect();
    for i in 0..n {
        let (a, b) = (seg[i.saturating_sub(1)], seg[i.min(n - 2)]);
        let (tx, ty) = (a.0 + b.0, a.1 + b.1);
        let m = tx.hypot(ty).max(1e-12);
        r.tx.push(tx / m);
        r.ty.push(ty / m);
        let turn = (a.0 * b.1 - a.1 * b.0).atan2(a.0 * b.0 + a.1 * b.1);
        let ds = 0.5 * (r.s[(i + 1).min(n - 1)] - r.s[i.saturating_sub(1)]);
        r.kappa.push(if ds > 0.0 { turn / ds } else { 0.0 });
    }
}

/// Wraps an angle into (-π, π].
fn wrap(a: f64) -> f64 {
    let w = a.rem_euclid(std::f64::consts::TAU);
    if w > std::f64::consts::PI {
        w - std::f64::consts::TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The running median by selection over each whole window (the definition).
    fn naive_median(t: &[f64], v: &[f64], half: f64) -> Vec<f64> {
        (0..t.len())
            .map(|i| {
                let mut w: Vec<f64> = (0..t.len())
                    .filter(|&j| (t[j] >= t[i] - half && t[j] <= t[i] + half) || j == i)
                    .map(|j| v[j])
                    .filter(|x| x.is_finite())
                    .collect();
                if w.is_empty() {
                    return 0.0;
                }
                let m = w.len() / 2;
                *w.select_nth_unstable_by(m, f64::total_cmp).1
            })
            .collect()
    }

    proptest! {
        #[test]
        fn sliding_median_is_the_windowed_median(
            steps in proptest::collection::vec((0.0f64..0.5, -3.0f64..3.0, 0u8..10), 1..120),
            half in 0.0f64..2.0,
        ) {
            let mut t = Vec::new();
            let mut v = Vec::new();
            let mut now = 0.0;
            for (dt, x, kind) in steps {
                now += dt;
                t.push(now);
                // Some NaNs (no curvature) and repeated values.
                v.push(match kind { 0 => f64::NAN, 1 => 1.0, _ => x });
            }
            let got = running_median(&t, &v, half);
            let want = naive_median(&t, &v, half);
            prop_assert_eq!(got.len(), want.len());
            for (g, w) in got.iter().zip(&want) {
                prop_assert_eq!(g.to_bits(), w.to_bits());
            }
        }
    }
}
