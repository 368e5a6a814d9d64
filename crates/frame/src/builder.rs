//! Builds a [`TrajectoryFrame`] from samples in any order: sorts, merges agreeing duplicates,
//! derives missing heading and accelerations, checks units, then validates. Readers that already
//! hold whole columns hand them over at once ([`Columns`], [`FrameBuilder::from_columns`]); input
//! already in (actor, t) order is neither copied nor sorted again.

use super::schema::{self, ObjectClass, RawSample, Role};
use super::{FrameError, TrajectoryFrame};
use polars::prelude::*;

/// Speeds above this (m/s, 360 km/h) are not a road vehicle's.
const MAX_PLAUSIBLE_SPEED: f64 = 100.0;
/// Below this speed (m/s) the heading is not taken from the velocity but carried over.
const MIN_SPEED_FOR_HEADING: f64 = 0.5;

/// Collects samples column by column; [`FrameBuilder::finish`] turns them into a frame.
#[derive(Default, Debug, Clone)]
pub struct FrameBuilder {
    t: Vec<f64>,
    actor_id: Vec<u64>,
    role: Vec<Role>,
    x: Vec<f64>,
    y: Vec<f64>,
    yaw: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    ax: Vec<f64>,
    ay: Vec<f64>,
    length: Vec<f64>,
    width: Vec<f64>,
    class: Vec<ObjectClass>,
    missing_yaw: Vec<bool>,
    missing_acc: Vec<bool>,
    any_missing: bool,
    check_units: bool,
    rebase_time: bool,
}

/// Whole columns for [`FrameBuilder::from_columns`], filled row by row with [`Columns::push`]
/// (so every column has the same length). A NaN `ax` or `ay` means "absent": the builder
/// derives it, as for `None` in a [`RawSample`]; `yaw` is taken as given.
#[derive(Default, Debug, Clone)]
pub struct Columns {
    t: Vec<f64>,
    actor_id: Vec<u64>,
    role: Vec<Role>,
    /// x, y, yaw, vx, vy, ax, ay, length, width.
    f: [Vec<f64>; 9],
    /// Per row; empty means `unknown` throughout.
    class: Vec<ObjectClass>,
}

impl Columns {
    /// Empty columns with room for `n` rows.
    pub fn with_capacity(n: usize) -> Self {
        Columns {
            t: Vec::with_capacity(n),
            actor_id: Vec::with_capacity(n),
            role: Vec::with_capacity(n),
            f: std::array::from_fn(|_| Vec::with_capacity(n)),
            class: Vec::new(),
        }
    }

    /// Adds one row: `kin` is x, y, yaw, vx, vy, ax, ay; `size` is (length, width).
    #[inline]
    pub fn push(&mut self, t: f64, actor_id: u64, role: Role, kin: [f64; 7], size: (f64, f64)) {
        self.t.push(t);
        self.actor_id.push(actor_id);
        self.role.push(role);
        for (col, v) in self.f.iter_mut().zip(kin) {
            col.push(v);
        }
        self.f[7].push(size.0);
        self.f[8].push(size.1);
    }

    /// Columns filled elsewhere (e.g. in parallel): `f` is x, y, yaw, vx, vy, ax, ay, length,
    /// width. `None` unless every column has as many rows as `t`.
    pub fn from_vecs(
        t: Vec<f64>,
        actor_id: Vec<u64>,
        role: Vec<Role>,
        f: [Vec<f64>; 9],
    ) -> Option<Self> {
        let n = t.len();
        let same = actor_id.len() == n && role.len() == n && f.iter().all(|c| c.len() == n);
        same.then_some(Columns {
            t,
            actor_id,
            role,
            f,
            class: Vec::new(),
        })
    }

    /// The same columns with a class per row; `None` unless `class` has one per row.
    pub fn with_classes(mut self, class: Vec<ObjectClass>) -> Option<Self> {
        (class.len() == self.t.len()).then(|| {
            self.class = class;
            self
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

impl FrameBuilder {
    /// A builder holding `c` (moved, not copied), with unit checks on like [`FrameBuilder::new`].
    pub fn from_columns(c: Columns) -> Self {
        let [x, y, yaw, vx, vy, ax, ay, length, width] = c.f;
        let class = if c.class.is_empty() {
            vec![ObjectClass::Unknown; c.t.len()]
        } else {
            c.class
        };
        let missing_acc: Vec<bool> = ax
            .iter()
            .zip(&ay)
            .map(|(a, b)| a.is_nan() || b.is_nan())
            .collect();
        FrameBuilder {
            any_missing: missing_acc.iter().any(|&m| m),
            missing_yaw: vec![false; c.t.len()],
            missing_acc,
            t: c.t,
            actor_id: c.actor_id,
            role: c.role,
            x,
            y,
            yaw,
            vx,
            vy,
            ax,
            ay,
            length,
            width,
            class,
            check_units: true,
            rebase_time: false,
        }
    }

    /// An empty builder. Unit plausibility checks (speeds that look like km/h) are on.
    pub fn new() -> Self {
        FrameBuilder {
            check_units: true,
            ..Default::default()
        }
    }

    /// An empty builder with room for `n` samples.
    pub fn with_capacity(n: usize) -> Self {
        let mut b = FrameBuilder::new();
        b.reserve(n);
        b
    }

    /// Turns the unit plausibility checks off (for data known to be SI, such as the simulator's).
    pub fn trusted(mut self) -> Self {
        self.check_units = false;
        self
    }

    /// Shifts time so that the first sample of the log is at `t = 0` (the canonical convention),
    /// for sources whose clock starts elsewhere.
    pub fn rebase_time(mut self) -> Self {
        self.rebase_time = true;
        self
    }

    /// Reserves room for `n` more samples.
    pub fn reserve(&mut self, n: usize) {
        self.t.reserve(n);
        self.actor_id.reserve(n);
        self.role.reserve(n);
        self.class.reserve(n);
        for v in [
            &mut self.x,
            &mut self.y,
            &mut self.yaw,
            &mut self.vx,
            &mut self.vy,
            &mut self.ax,
            &mut self.ay,
            &mut self.length,
            &mut self.width,
        ] {
            v.reserve(n);
        }
        self.missing_yaw.reserve(n);
        self.missing_acc.reserve(n);
    }

    /// Number of samples pushed so far.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when nothing was pushed.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Adds one sample.
    #[inline]
    pub fn push(&mut self, s: RawSample) {
        self.t.push(s.t);
        self.actor_id.push(s.actor_id);
        self.role.push(s.role);
        self.x.push(s.x);
        self.y.push(s.y);
        self.yaw.push(s.yaw.unwrap_or(f64::NAN));
        self.vx.push(s.vx);
        self.vy.push(s.vy);
        self.ax.push(s.ax.unwrap_or(f64::NAN));
        self.ay.push(s.ay.unwrap_or(f64::NAN));
        self.length.push(s.length);
        self.width.push(s.width);
        self.class.push(s.class);
        let my = s.yaw.is_none();
        let ma = s.ax.is_none() || s.ay.is_none();
        self.missing_yaw.push(my);
        self.missing_acc.push(ma);
        self.any_missing |= my || ma;
    }

    /// Adds one fully known sample.
    #[inline]
    pub fn push_sample(&mut self, s: schema::Sample) {
        self.push(s.into());
    }

    /// Sorts, merges duplicates, derives missing values, checks and validates. Returns the frame
    /// and the warnings (what had to be fixed) for the user.
    pub fn finish(mut self) -> Result<(TrajectoryFrame, Vec<String>), FrameError> {
        if self.t.is_empty() {
            return Err(FrameError::Empty);
        }
        let mut warnings = Vec::new();
        if let Some(i) = super::first_bad(&self.t, false) {
            return Err(FrameError::NonFinite {
                column: schema::T.into(),
                value: self.t[i],
                actor_id: self.actor_id[i],
                t: self.t[i],
            });
        }
        if self.rebase_time {
            let t0 = self.t.iter().copied().fold(f64::INFINITY, f64::min);
            if t0 != 0.0 {
                self.t.iter_mut().for_each(|t| *t -= t0);
                warnings.push(format!(
                    "time shifted by {:+} s so that the log's first sample is at t = 0",
                    -t0
                ));
            }
        }
        let n = self.t.len();
        let (actor_major, _) = self.order();
        if !actor_major {
            // Time-major input (one message per time step, as bags store it) is normal: group
            // the rows by actor, keeping their order within each actor (a stable sort).
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_by_key(|&i| self.actor_id[i]);
            self.permute(&order);
        }
        if !self.order().1 {
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_by(|&a, &b| {
                self.actor_id[a]
                    .cmp(&self.actor_id[b])
                    .then(self.t[a].total_cmp(&self.t[b]))
            });
            self.permute(&order);
            warnings.push("rows were not in time order per actor; sorted them".to_string());
        }
        let dropped = self.merge_duplicates()?;
        if dropped > 0 {
            warnings.push(format!(
                "{dropped} duplicate row(s) with identical values were dropped"
            ));
        }
        if self.any_missing {
            self.derive_missing();
        }
        if self.check_units {
            self.check_plausible_units()?;
        }
        let n = self.t.len();
        // Columns are moved into Polars (`from_vec` does not copy, `Column::new` would).
        let f = |name: &str, v: Vec<f64>| Float64Chunked::from_vec(name.into(), v).into_column();
        // The role strings are gathered from a two-value column (a copy of 16-byte views),
        // not pushed one by one.
        let values = StringChunked::from_slice(
            schema::ROLE.into(),
            &[Role::Ego.as_str(), Role::Other.as_str()],
        );
        let index: Vec<IdxSize> = self
            .role
            .iter()
            .map(|r| IdxSize::from(*r == Role::Other))
            .collect();
        let roles = values.take(&IdxCa::from_vec(PlSmallStr::EMPTY, index))?;
        let names = ObjectClass::ALL.map(ObjectClass::as_str);
        let class_values = StringChunked::from_slice(schema::CLASS.into(), &names);
        let class_index: Vec<IdxSize> = self.class.iter().map(|c| c.code() as IdxSize).collect();
        let classes = class_values.take(&IdxCa::from_vec(PlSmallStr::EMPTY, class_index))?;
        let cols = vec![
            f(schema::T, self.t),
            UInt64Chunked::from_vec(schema::ACTOR_ID.into(), self.actor_id).into_column(),
            roles.into_column(),
            f(schema::X, self.x),
            f(schema::Y, self.y),
            f(schema::YAW, self.yaw),
            f(schema::VX, self.vx),
            f(schema::VY, self.vy),
            f(schema::AX, self.ax),
            f(schema::AY, self.ay),
            f(schema::LENGTH, self.length),
            f(schema::WIDTH, self.width),
            classes.into_column(),
        ];
        let df = DataFrame::new(n, cols)?;
        Ok((TrajectoryFrame::new(df)?, warnings))
    }

    /// Whether the rows are grouped by ascending actor id, and whether time never goes back
    /// within an actor: one branch-free pass over both columns (vectorised).
    fn order(&self) -> (bool, bool) {
        let (ids, t) = (&self.actor_id, &self.t);
        let mut grouped = true;
        let mut sorted = true;
        for (i, w) in ids.windows(2).enumerate() {
            grouped &= w[0] <= w[1];
            sorted &= (w[0] != w[1]) | (t[i] <= t[i + 1]);
        }
        (grouped, sorted)
    }

    fn permute(&mut self, order: &[usize]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[usize]) {
            let out: Vec<T> = order.iter().map(|&i| v[i]).collect();
            *v = out;
        }
        apply(&mut self.t, order);
        apply(&mut self.actor_id, order);
        apply(&mut self.role, order);
        apply(&mut self.class, order);
        for v in self.floats_mut() {
            apply(v, order);
        }
        apply(&mut self.missing_yaw, order);
        apply(&mut self.missing_acc, order);
    }

    fn floats_mut(&mut self) -> [&mut Vec<f64>; 9] {
        [
            &mut self.x,
            &mut self.y,
            &mut self.yaw,
            &mut self.vx,
            &mut self.vy,
            &mut self.ax,
            &mut self.ay,
            &mut self.length,
            &mut self.width,
        ]
    }

    /// Drops rows that repeat (t, actor_id) with identical values; errors on disagreeing ones.
    fn merge_duplicates(&mut self) -> Result<usize, FrameError> {
        let n = self.t.len();
        let has_dup = self
            .actor_id
            .windows(2)
            .zip(self.t.windows(2))
            .fold(false, |d, (i, t)| d | ((i[0] == i[1]) & (t[0] == t[1])));
        if !has_dup {
            return Ok(0);
        }
        let names = [
            schema::X,
            schema::Y,
            schema::YAW,
            schema::VX,
            schema::VY,
            schema::AX,
            schema::AY,
            schema::LENGTH,
            schema::WIDTH,
        ];
        let mut keep = vec![true; n];
        let mut last = 0;
        for i in 1..n {
            if self.actor_id[i] == self.actor_id[last] && self.t[i] == self.t[last] {
                let floats = [
                    &self.x,
                    &self.y,
                    &self.yaw,
                    &self.vx,
                    &self.vy,
                    &self.ax,
                    &self.ay,
                    &self.length,
                    &self.width,
                ];
                for (k, col) in floats.iter().enumerate() {
                    let (a, b) = (col[last], col[i]);
                    let same =
                        (a.is_nan() && b.is_nan()) || (a - b).abs() <= 1e-9 * (1.0 + a.abs());
                    if !same {
                        return Err(FrameError::ConflictingDuplicate {
                            actor_id: self.actor_id[i],
                            t: self.t[i],
                            column: names[k].into(),
                            a,
                            b,
                        });
                    }
                }
                if self.role[i] != self.role[last] {
                    return Err(FrameError::RoleChange {
                        actor_id: self.actor_id[i],
                        t: self.t[i],
                    });
                }
                keep[i] = false;
            } else {
                last = i;
            }
        }
        let order: Vec<usize> = (0..n).filter(|&i| keep[i]).collect();
        let dropped = n - order.len();
        self.permute(&order);
        Ok(dropped)
    }

    /// Heading from the velocity (carried over while standing), accelerations by central
    /// finite differences of the velocity, per actor.
    fn derive_missing(&mut self) {
        let n = self.t.len();
        let mut start = 0;
        while start < n {
            let mut end = start + 1;
            while end < n && self.actor_id[end] == self.actor_id[start] {
                end += 1;
            }
            // Most actors miss nothing (only the ego's accelerations, for a bag): skip them.
            let missing = |m: &[bool]| m.iter().fold(false, |a, &b| a | b);
            if missing(&self.missing_yaw[start..end]) || missing(&self.missing_acc[start..end]) {
                self.derive_span(start, end);
            }
            start = end;
        }
    }

    fn derive_span(&mut self, a: usize, b: usize) {
        // Heading: from velocity where moving; else the nearest moving sample's, else 0.
        let mut last: Option<f64> = None;
        for i in a..b {
            if self.missing_yaw[i] {
                let (vx, vy) = (self.vx[i], self.vy[i]);
                if vx.hypot(vy) >= MIN_SPEED_FOR_HEADING {
                    self.yaw[i] = vy.atan2(vx);
                } else if let Some(y) = last {
                    self.yaw[i] = y;
                }
            }
            if self.yaw[i].is_finite() {
                last = Some(self.yaw[i]);
            }
        }
        let first = (a..b).find_map(|i| self.yaw[i].is_finite().then_some(self.yaw[i]));
        for i in a..b {
            if !self.yaw[i].is_finite() && self.missing_yaw[i] {
                self.yaw[i] = first.unwrap_or(0.0);
            }
        }
        // Accelerations.
        for i in a..b {
            if !self.missing_acc[i] {
                continue;
            }
            let (p, q) = (
                if i > a { i - 1 } else { i },
                if i + 1 < b { i + 1 } else { i },
            );
            let dt = self.t[q] - self.t[p];
            let (ax, ay) = if p != q && dt > 0.0 {
                (
                    (self.vx[q] - self.vx[p]) / dt,
                    (self.vy[q] - self.vy[p]) / dt,
                )
            } else {
                (0.0, 0.0)
            };
            if self.ax[i].is_nan() {
                self.ax[i] = ax;
            }
            if self.ay[i].is_nan() {
                self.ay[i] = ay;
            }
        }
    }

    /// Catches the usual unit mistakes: speeds in km/h (3.6x what the positions say) and speeds
    /// no road vehicle reaches.
    fn check_plausible_units(&self) -> Result<(), FrameError> {
        let n = self.t.len();
        let mut start = 0;
        while start < n {
            let mut end = start + 1;
            while end < n && self.actor_id[end] == self.actor_id[start] {
                end += 1;
            }
            let id = self.actor_id[start];
            let mut ratios = Vec::new();
            for i in start..end {
                let sp = self.vx[i].hypot(self.vy[i]);
                if sp.is_finite() && sp > MAX_PLAUSIBLE_SPEED {
                    return Err(FrameError::Implausible {
                        actor_id: id,
                        what: format!(
                            "speed {sp:.1} at t = {} is above {MAX_PLAUSIBLE_SPEED} m/s; are vx/vy in m/s?",
                            self.t[i]
                        ),
                    });
                }
                if i > start {
                    let dt = self.t[i] - self.t[i - 1];
                    let moved = (self.x[i] - self.x[i - 1]).hypot(self.y[i] - self.y[i - 1]);
                    if dt > 0.0 && dt < 1.0 && moved / dt > 2.0 {
                        ratios.push(sp / (moved / dt));
                    }
                }
            }
            if ratios.len() >= 5 {
                ratios.sort_by(f64::total_cmp);
                let med = ratios[ratios.len() / 2];
                if (2.5..5.0).contains(&med) {
                    return Err(FrameError::Implausible {
                        actor_id: id,
                        what: format!(
                            "the stated speed is {med:.2}x the speed from the positions: vx/vy look like km/h, not m/s"
                        ),
                    });
                }
            }
            start = end;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(t: f64, id: u64, x: f64, vx: f64) -> RawSample {
        RawSample {
            t,
            actor_id: id,
            role: if id == 0 { Role::Ego } else { Role::Other },
            x,
            y: 0.0,
            yaw: None,
            vx,
            vy: 0.0,
            ax: None,
            ay: None,
            length: 4.5,
            width: 1.8,
            class: Default::default(),
        }
    }

    fn line(id: u64, n: usize, v: f64, a: f64) -> Vec<RawSample> {
        (0..n)
            .map(|i| {
                let t = i as f64 * 0.1;
                raw(t, id, v * t + 0.5 * a * t * t, v + a * t)
            })
            .collect()
    }

    #[test]
    fn whole_columns_match_row_by_row_pushes() {
        let rows: Vec<RawSample> = line(2, 10, 20.0, 1.0)
            .into_iter()
            .chain(line(0, 10, 25.0, 0.0))
            .map(|mut r| {
                r.yaw = Some(0.0);
                if r.actor_id == 2 {
                    (r.ax, r.ay) = (Some(1.0), Some(0.0));
                }
                r
            })
            .collect();
        let mut by_row = FrameBuilder::new();
        let mut cols = Columns::with_capacity(rows.len());
        for r in &rows {
            by_row.push(*r);
            let nan = f64::NAN;
            cols.push(
                r.t,
                r.actor_id,
                r.role,
                [
                    r.x,
                    r.y,
                    0.0,
                    r.vx,
                    r.vy,
                    r.ax.unwrap_or(nan),
                    r.ay.unwrap_or(nan),
                ],
                (r.length, r.width),
            );
        }
        assert_eq!(cols.len(), 20);
        let (a, wa) = by_row.finish().unwrap();
        let (b, wb) = FrameBuilder::from_columns(cols).finish().unwrap();
        assert!(a.df().equals(b.df()));
        assert_eq!(wa, wb);
        // The ego's missing accelerations were derived (0 at constant speed), not left NaN.
        assert!(b.track(0).unwrap().ax.iter().all(|&v| v == 0.0));
        assert!(Columns::from_vecs(vec![0.0], vec![], vec![], Default::default()).is_none());
    }

    #[test]
    fn sorts_unsorted_rows_and_warns() {
        let mut b = FrameBuilder::new();
        let mut rows = line(1, 10, 20.0, 0.0);
        rows.extend(line(0, 10, 25.0, 0.0));
        rows.reverse();
        for r in rows {
            b.push(r);
        }
        let (f, w) = b.finish().unwrap();
        assert_eq!(f.actor_ids(), vec![0, 1]);
        assert!(w.iter().any(|w| w.contains("sorted")));
        let tr = f.track(0).unwrap();
        assert!(tr.t.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(f.ego_id(), Some(0));
    }

    #[test]
    fn derives_heading_and_acceleration() {
        let mut b = FrameBuilder::new();
        for r in line(3, 20, 10.0, 2.0) {
            b.push(r);
        }
        let (f, _) = b.finish().unwrap();
        let tr = f.track(3).unwrap();
        assert!(tr.yaw.iter().all(|y| y.abs() < 1e-12));
        for &a in tr.ax {
            assert!((a - 2.0).abs() < 1e-9, "ax = {a}");
        }
    }

    #[test]
    fn identical_duplicates_are_dropped_conflicting_ones_rejected() {
        let mut b = FrameBuilder::new();
        let rows = line(1, 5, 20.0, 0.0);
        for r in rows.iter().chain(rows.iter().take(2)) {
            b.push(*r);
        }
        let (f, w) = b.finish().unwrap();
        assert_eq!(f.len(), 5);
        assert!(w.iter().any(|w| w.contains("duplicate")));

        let mut b = FrameBuilder::new();
        for r in &rows {
            b.push(*r);
        }
        let mut bad = rows[2];
        bad.x += 1.0;
        b.push(bad);
        match b.finish() {
            Err(FrameError::ConflictingDuplicate {
                actor_id: 1,
                column,
                ..
            }) => assert_eq!(column, "x"),
            other => panic!("expected a conflicting duplicate, got {other:?}"),
        }
    }

    #[test]
    fn non_finite_values_are_rejected() {
        let mut b = FrameBuilder::new();
        let mut rows = line(1, 5, 20.0, 0.0);
        rows[3].y = f64::NAN;
        for r in rows {
            b.push(r);
        }
        assert!(matches!(b.finish(), Err(FrameError::NonFinite { .. })));
        let mut b = FrameBuilder::new();
        let mut rows = line(1, 5, 20.0, 0.0);
        rows[1].t = f64::INFINITY;
        for r in rows {
            b.push(r);
        }
        assert!(matches!(b.finish(), Err(FrameError::NonFinite { .. })));
    }

    #[test]
    fn speeds_in_kmh_are_caught() {
        let mut b = FrameBuilder::new();
        for mut r in line(1, 30, 25.0, 0.0) {
            r.vx *= 3.6;
            b.push(r);
        }
        match b.finish() {
            Err(FrameError::Implausible { what, .. }) => assert!(what.contains("km/h"), "{what}"),
            other => panic!("expected implausible units, got {other:?}"),
        }
        // The same data in m/s passes.
        let mut b = FrameBuilder::new();
        for r in line(1, 30, 25.0, 0.0) {
            b.push(r);
        }
        assert!(b.finish().is_ok());
    }

    #[test]
    fn two_egos_and_bad_sizes_are_rejected() {
        let mut b = FrameBuilder::new();
        for mut r in line(1, 3, 20.0, 0.0)
            .into_iter()
            .chain(line(0, 3, 20.0, 0.0))
        {
            r.role = Role::Ego;
            b.push(r);
        }
        assert!(matches!(b.finish(), Err(FrameError::SeveralEgos { .. })));
        let mut b = FrameBuilder::new();
        for mut r in line(1, 3, 20.0, 0.0) {
            r.width = 0.0;
            b.push(r);
        }
        assert!(matches!(b.finish(), Err(FrameError::NonPositive { .. })));
        assert!(matches!(
            FrameBuilder::new().finish(),
            Err(FrameError::Empty)
        ));
    }

    #[test]
    fn rebase_shifts_time_to_zero() {
        let mut b = FrameBuilder::new().rebase_time();
        for mut r in line(1, 5, 20.0, 0.0) {
            r.t += 100.0;
            b.push(r);
        }
        let (f, w) = b.finish().unwrap();
        assert_eq!(f.time_range().0, 0.0);
        assert!(w.iter().any(|w| w.contains("shifted")));
    }

    #[test]
    fn cut_and_with_ego() {
        let mut b = FrameBuilder::new();
        for r in line(0, 20, 20.0, 0.0)
            .into_iter()
            .chain(line(5, 20, 22.0, 0.0))
        {
            b.push(r);
        }
        let (f, _) = b.finish().unwrap();
        let c = f.cut(Some(0.5), Some(1.0), Some(&[5])).unwrap();
        assert_eq!(c.actor_ids(), vec![5]);
        assert_eq!(c.len(), 6);
        assert!(f.cut(Some(50.0), None, None).is_err());
        let e = f.with_ego(5).unwrap();
        assert_eq!(e.ego_id(), Some(5));
        assert!(f.with_ego(9).is_err());
    }
}
