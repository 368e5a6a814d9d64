//! Decoded samples of one run of MCAP messages (one chunk when chunks are decoded in parallel,
//! the whole file when it is streamed), kept per actor with absolute nanosecond times, and the
//! merge of the runs, in file order, straight into the frame builder's columns.
//!
//! A run knows nothing of the others: it records the first stamp it saw, its per-channel message
//! counts and the statistics the warnings need, so runs decoded on different threads merge to
//! exactly what one sequential pass would give.

use super::cdr::CdrError;
use super::map::{self, ObjectSample, ObjectsDecoder, OdomDecoder, OdomSample};
use super::{DEFAULT_EGO_ID, DEFAULT_EGO_LENGTH, DEFAULT_EGO_WIDTH};
use mlcp_frame::{Columns, ObjectClass, Role};
use std::collections::HashMap;

/// One ego sample: absolute time (ns) and the decoded odometry.
#[derive(Clone, Copy, Debug)]
pub struct EgoRow {
    pub ns: i64,
    pub s: OdomSample,
}

/// One object sample: absolute time (ns); x, y, yaw, vx, vy, ax, ay (NaN: absent). Its size is
/// kept per run of samples ([`Sizes`]): objects rarely change it.
#[derive(Clone, Copy, Debug)]
pub struct ObjRow {
    pub ns: i64,
    pub v: [f64; 7],
}

/// An object's (length, width) by run: `(first row, length, width)`, rows ascending.
pub type Sizes = Vec<(usize, f64, f64)>;

/// The samples of one object in one run of messages.
#[derive(Debug, Default)]
pub struct ObjRows {
    pub id: u32,
    pub rows: Vec<ObjRow>,
    pub sizes: Sizes,
    /// Samples per [`ObjectClass`] (by code) that gave a classification.
    pub class_counts: [u64; 7],
}

/// Hashes actor ids (u32) with one multiplication.
#[derive(Default)]
pub struct IdHasher(u64);

impl std::hash::Hasher for IdHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn write_u32(&mut self, i: u32) {
        self.0 = u64::from(i).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

type IdMap = HashMap<u32, usize, std::hash::BuildHasherDefault<IdHasher>>;

/// The decoders of the two mapped channels (channel id, decoder); cloned per thread.
#[derive(Clone, Debug, Default)]
pub struct Decoders {
    pub odom: Option<(u16, OdomDecoder)>,
    pub objs: Option<(u16, ObjectsDecoder)>,
}

/// A message that failed to decode, located within its run (resolved to a file-wide message
/// number by the caller, who knows the earlier runs' counts).
#[derive(Debug)]
pub struct MsgError {
    pub channel: u16,
    /// Index of the message among this run's messages of `channel`.
    pub index: u64,
    pub log_time: u64,
    pub err: CdrError,
}

/// Samples and statistics of one run of messages.
#[derive(Debug)]
pub struct Part {
    pub ego: Vec<EgoRow>,
    pub actors: Vec<ObjRows>,
    index: IdMap,
    /// Actor index of the object at each position of the previous array (arrays usually list
    /// the same objects in the same order, which saves the hash lookup).
    recent: Vec<usize>,
    pub n_rows: usize,
    /// Time of the first sample, ns (the frame's `t = 0` when this is the first run with one).
    pub first_ns: Option<i64>,
    pub min_ns: i64,
    pub max_obj_id: Option<u64>,
    /// An object uses the default ego id (0).
    pub default_id_taken: bool,
    pub bad_shapes: u64,
    pub classes: Box<[u64; 256]>,
    /// Messages per channel id, in order of first appearance.
    pub counts: Vec<(u16, u64)>,
    /// Capacity of each new actor's rows.
    hint: usize,
}

impl Default for Part {
    fn default() -> Self {
        Part {
            ego: Vec::new(),
            actors: Vec::new(),
            index: IdMap::default(),
            recent: Vec::new(),
            n_rows: 0,
            first_ns: None,
            min_ns: i64::MAX,
            max_obj_id: None,
            default_id_taken: false,
            bad_shapes: 0,
            classes: Box::new([0; 256]),
            counts: Vec::new(),
            hint: 0,
        }
    }
}

impl Part {
    /// An empty run whose per-actor (and ego) rows have room for `hint` samples each.
    pub fn with_hint(hint: usize) -> Self {
        Part {
            ego: Vec::with_capacity(hint),
            hint,
            ..Part::default()
        }
    }

    /// Most samples any one actor (or the ego) has in this run, plus some slack: a capacity
    /// hint for the next run of similar length.
    pub fn largest_actor(&self) -> usize {
        let most = self
            .actors
            .iter()
            .map(|a| a.rows.len())
            .chain(std::iter::once(self.ego.len()))
            .max()
            .unwrap_or(0);
        most + most / 8 + 4
    }

    /// Counts a message of `channel`; returns its index among this run's messages of it.
    #[inline]
    fn count(&mut self, channel: u16) -> u64 {
        if let Some(c) = self.counts.iter_mut().find(|c| c.0 == channel) {
            c.1 += 1;
            return c.1 - 1;
        }
        self.counts.push((channel, 1));
        0
    }

    /// This run's message count of `channel`.
    pub fn count_of(&self, channel: u16) -> u64 {
        self.counts
            .iter()
            .find(|c| c.0 == channel)
            .map_or(0, |c| c.1)
    }

    /// Decodes one message of a known channel (skipped unless it is a mapped one).
    pub fn message(
        &mut self,
        dec: &mut Decoders,
        channel: u16,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), MsgError> {
        let index = self.count(channel);
        let err = |err| MsgError {
            channel,
            index,
            log_time,
            err,
        };
        if let Some((_, d)) = dec.odom.as_mut().filter(|(c, _)| *c == channel) {
            let s = d.decode(data).map_err(err)?;
            let ns = self.time(s.stamp_ns, log_time);
            self.ego.push(EgoRow { ns, s });
        } else if let Some((_, d)) = dec.objs.as_mut().filter(|(c, _)| *c == channel) {
            let mut pos = 0usize;
            d.decode(data, &mut |t, o| {
                self.push_object(pos, t, log_time, o);
                pos += 1;
            })
            .map_err(err)?;
        }
        Ok(())
    }

    #[inline]
    fn time(&mut self, stamp: Option<i64>, log_time: u64) -> i64 {
        let ns = stamp.unwrap_or(log_time.min(i64::MAX as u64) as i64);
        self.first_ns.get_or_insert(ns);
        self.min_ns = self.min_ns.min(ns);
        ns
    }

    /// Index of actor `id` in `actors` (added when new), trying the previous array's object at
    /// the same position first.
    #[inline]
    fn actor(&mut self, pos: usize, id: u32) -> usize {
        if let Some(&k) = self.recent.get(pos) {
            if self.actors[k].id == id {
                return k;
            }
        }
        let next = self.actors.len();
        let k = *self.index.entry(id).or_insert(next);
        if k == next {
            self.actors.push(ObjRows {
                id,
                rows: Vec::with_capacity(self.hint),
                sizes: Vec::new(),
                class_counts: [0; 7],
            });
        }
        if pos < self.recent.len() {
            self.recent[pos] = k;
        } else {
            self.recent.push(k);
        }
        k
    }

    fn push_object(&mut self, pos: usize, stamp: Option<i64>, log_time: u64, o: &ObjectSample) {
        let ns = self.time(stamp, log_time);
        let (length, width) = self.object_size(o);
        if let Some(c) = o.classification {
            self.classes[c as usize] += 1;
        }
        let id = u64::from(o.id);
        self.max_obj_id = Some(self.max_obj_id.map_or(id, |m| m.max(id)));
        self.default_id_taken |= id == DEFAULT_EGO_ID;
        let k = self.actor(pos, o.id);
        let nan_if_inf = |v: f64| if v.is_finite() { v } else { f64::NAN };
        let a = &mut self.actors[k];
        if let Some(c) = o.classification {
            a.class_counts[ObjectClass::from_ros(c).code()] += 1;
        }
        if a.sizes.last().is_none_or(|s| (s.1, s.2) != (length, width)) {
            a.sizes.push((a.rows.len(), length, width));
        }
        a.rows.push(ObjRow {
            ns,
            v: [
                o.x,
                o.y,
                o.yaw,
                o.vx,
                o.vy,
                nan_if_inf(o.ax),
                nan_if_inf(o.ay),
            ],
        });
        self.n_rows += 1;
    }

    fn object_size(&mut self, o: &ObjectSample) -> (f64, f64) {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        let [d0, d1, _] = o.dims;
        match o.shape_type {
            map::SHAPE_BOX if ok(d0) && ok(d1) => return (d0, d1),
            map::SHAPE_SPHERE if ok(d0) => return (2.0 * d0, 2.0 * d0),
            map::SHAPE_CYLINDER | map::SHAPE_CONE if ok(d1) => return (2.0 * d1, 2.0 * d1),
            _ => {}
        }
        self.bad_shapes += 1;
        (DEFAULT_EGO_LENGTH, DEFAULT_EGO_WIDTH)
    }
}

/// What the runs add up to (merged in file order).
#[derive(Debug)]
pub struct Totals {
    pub t0: Option<i64>,
    pub min_ns: i64,
    pub max_obj_id: Option<u64>,
    pub default_id_taken: bool,
    pub bad_shapes: u64,
    pub classes: Box<[u64; 256]>,
    pub n_ego: usize,
    pub n_rows: usize,
}

impl Totals {
    pub fn of(parts: &[Part]) -> Totals {
        let mut t = Totals {
            t0: None,
            min_ns: i64::MAX,
            max_obj_id: None,
            default_id_taken: false,
            bad_shapes: 0,
            classes: Box::new([0; 256]),
            n_ego: 0,
            n_rows: 0,
        };
        for p in parts {
            t.t0 = t.t0.or(p.first_ns);
            t.min_ns = t.min_ns.min(p.min_ns);
            t.max_obj_id = t.max_obj_id.max(p.max_obj_id);
            t.default_id_taken |= p.default_id_taken;
            t.bad_shapes += p.bad_shapes;
            for (a, b) in t.classes.iter_mut().zip(p.classes.iter()) {
                *a += b;
            }
            t.n_ego += p.ego.len();
            t.n_rows += p.n_rows + p.ego.len();
        }
        t
    }
}

/// The ego's identity in the frame.
#[derive(Clone, Copy, Debug)]
pub struct EgoIdentity {
    pub id: u64,
    pub length: f64,
    pub width: f64,
}

/// Where one actor's rows go: its id and role, and the runs' rows (in file order).
struct Segment {
    id: u64,
    role: Role,
    ego: Vec<Vec<EgoRow>>,
    objs: Vec<(Vec<ObjRow>, Sizes)>,
    len: usize,
}

/// One actor's share of the output columns.
struct Out<'c> {
    t: &'c mut [f64],
    id: &'c mut [u64],
    role: &'c mut [Role],
    f: [&'c mut [f64]; 9],
}

/// Merges the runs (in file order) into frame columns sorted by (actor id, file order), the
/// ego first among equal ids as the sequential reader had it; `t` counts from `t0` (ns). Actors
/// are copied in parallel, each into its own slice of the columns, and the runs' rows are freed
/// as they are copied. `None` only if the runs' row counts are inconsistent (an internal error).
pub fn merge(parts: &mut [Part], ego: EgoIdentity, t0: i64) -> Option<Columns> {
    use rayon::prelude::*;
    let mut ids: Vec<u32> = parts
        .iter()
        .flat_map(|p| p.actors.iter().map(|a| a.id))
        .collect();
    ids.sort_unstable();
    ids.dedup();
    let class_of = actor_classes(parts);
    let mut order: Vec<(u64, bool)> = ids.iter().map(|&i| (u64::from(i), true)).collect();
    order.push((ego.id, false));
    order.sort_unstable();
    let segments: Vec<Segment> = order
        .into_iter()
        .map(|(id, is_obj)| {
            let mut s = Segment {
                id,
                role: if is_obj { Role::Other } else { Role::Ego },
                ego: Vec::new(),
                objs: Vec::new(),
                len: 0,
            };
            for p in parts.iter_mut() {
                if !is_obj {
                    s.len += p.ego.len();
                    s.ego.push(std::mem::take(&mut p.ego));
                } else if let Some(&k) = p.index.get(&(id as u32)) {
                    let a = std::mem::take(&mut p.actors[k]);
                    s.len += a.rows.len();
                    s.objs.push((a.rows, a.sizes));
                }
            }
            s
        })
        .collect();
    let n: usize = segments.iter().map(|s| s.len).sum();
    // Zeroed allocations come from calloc/mmap: no pass over the memory before it is written.
    let mut t = vec![0.0; n];
    let mut idc = vec![0u64; n];
    let mut role = vec![Role::Other; n];
    let mut f: [Vec<f64>; 9] = std::array::from_fn(|_| vec![0.0; n]);
    {
        let mut rest = Out {
            t: &mut t,
            id: &mut idc,
            role: &mut role,
            f: {
                let [a, b, c, d, e, g, h, i, j] = &mut f;
                [a, b, c, d, e, g, h, i, j].map(|v| v.as_mut_slice())
            },
        };
        let mut outs = Vec::with_capacity(segments.len());
        for s in &segments {
            let (head, tail) = split(rest, s.len)?;
            outs.push(head);
            rest = tail;
        }
        let secs = |ns: i64| ns.wrapping_sub(t0) as f64 / 1e9;
        segments
            .into_par_iter()
            .zip(outs.into_par_iter())
            .for_each(|(s, o)| fill(s, o, ego, &secs));
    }
    let class = row_classes(&idc, &role, &class_of);
    Columns::from_vecs(t, idc, role, f)?.with_classes(class)
}

/// Each object's class: the one most of its classified samples give (ties: the lower code),
/// `unknown` when none is classified.
fn actor_classes(parts: &[Part]) -> std::collections::HashMap<u64, ObjectClass> {
    let mut counts: std::collections::HashMap<u64, [u64; 7]> = std::collections::HashMap::new();
    for a in parts.iter().flat_map(|p| p.actors.iter()) {
        let c = counts.entry(u64::from(a.id)).or_insert([0; 7]);
        for (x, y) in c.iter_mut().zip(a.class_counts) {
            *x += y;
        }
    }
    counts
        .into_iter()
        .map(|(id, c)| {
            let best = (0..6)
                .max_by_key(|&i| (c[i], usize::MAX - i))
                .filter(|&i| c[i] > 0);
            (
                id,
                best.map_or(ObjectClass::Unknown, |i| ObjectClass::ALL[i]),
            )
        })
        .collect()
}

/// The class of every row (rows are grouped by actor): objects' from `class_of`, the ego's car.
fn row_classes(
    ids: &[u64],
    roles: &[Role],
    class_of: &std::collections::HashMap<u64, ObjectClass>,
) -> Vec<ObjectClass> {
    let mut out = Vec::with_capacity(ids.len());
    let mut start = 0;
    while start < ids.len() {
        let end = start
            + ids[start..]
                .iter()
                .position(|&i| i != ids[start])
                .unwrap_or(ids.len() - start);
        let mut k = start;
        while k < end {
            let r = roles[k];
            let run = roles[k..end]
                .iter()
                .position(|&x| x != r)
                .unwrap_or(end - k);
            let c = if r == Role::Ego {
                ObjectClass::Car
            } else {
                class_of.get(&ids[k]).copied().unwrap_or_default()
            };
            out.extend(std::iter::repeat_n(c, run));
            k += run;
        }
        start = end;
    }
    out
}

/// Splits `o` after `k` rows.
fn split(o: Out<'_>, k: usize) -> Option<(Out<'_>, Out<'_>)> {
    if k > o.t.len() {
        return None;
    }
    let (t0, t1) = o.t.split_at_mut(k);
    let (i0, i1) = o.id.split_at_mut(k);
    let (r0, r1) = o.role.split_at_mut(k);
    let mut f0: Vec<&mut [f64]> = Vec::with_capacity(9);
    let mut f1: Vec<&mut [f64]> = Vec::with_capacity(9);
    for c in o.f {
        let (a, b) = c.split_at_mut(k);
        f0.push(a);
        f1.push(b);
    }
    let f0: [&mut [f64]; 9] = f0.try_into().ok()?;
    let f1: [&mut [f64]; 9] = f1.try_into().ok()?;
    Some((
        Out {
            t: t0,
            id: i0,
            role: r0,
            f: f0,
        },
        Out {
            t: t1,
            id: i1,
            role: r1,
            f: f1,
        },
    ))
}

/// Copies one actor's rows, column by column per run (each run's rows stay in cache).
fn fill(s: Segment, o: Out<'_>, ego: EgoIdentity, secs: &dyn Fn(i64) -> f64) {
    o.id.fill(s.id);
    o.role.fill(s.role);
    let mut at = 0;
    for rows in s.ego {
        let end = at + rows.len();
        for (d, r) in o.t[at..end].iter_mut().zip(rows.iter()) {
            *d = secs(r.ns);
        }
        let pick: [fn(&OdomSample) -> f64; 5] = [|s| s.x, |s| s.y, |s| s.yaw, |s| s.vx, |s| s.vy];
        for (c, get) in pick.iter().enumerate() {
            for (d, r) in o.f[c][at..end].iter_mut().zip(rows.iter()) {
                *d = get(&r.s);
            }
        }
        o.f[5][at..end].fill(f64::NAN);
        o.f[6][at..end].fill(f64::NAN);
        o.f[7][at..end].fill(ego.length);
        o.f[8][at..end].fill(ego.width);
        at = end;
    }
    for (rows, sizes) in s.objs {
        let end = at + rows.len();
        for (d, r) in o.t[at..end].iter_mut().zip(rows.iter()) {
            *d = secs(r.ns);
        }
        for c in 0..7 {
            for (d, r) in o.f[c][at..end].iter_mut().zip(rows.iter()) {
                *d = r.v[c];
            }
        }
        for (k, &(from, length, width)) in sizes.iter().enumerate() {
            let to = sizes.get(k + 1).map_or(rows.len(), |s| s.0);
            o.f[7][at + from..at + to].fill(length);
            o.f[8][at + from..at + to].fill(width);
        }
        at = end;
    }
}

#[cfg(test)]
mod class_tests {
    use super::*;

    #[test]
    fn an_object_takes_the_class_most_of_its_samples_give() {
        let mut p = Part::default();
        let mut a = ObjRows {
            id: 5,
            rows: Vec::new(),
            sizes: Vec::new(),
            class_counts: [0; 7],
        };
        // Classified truck 3 times, car once (a flicker), plus unclassified samples.
        a.class_counts[ObjectClass::Truck.code()] = 3;
        a.class_counts[ObjectClass::Car.code()] = 1;
        a.class_counts[ObjectClass::Unknown.code()] = 9;
        p.actors.push(a);
        let classes = actor_classes(&[p]);
        assert_eq!(classes[&5], ObjectClass::Truck);
        let rows = row_classes(
            &[0, 0, 5, 5, 7],
            &[Role::Ego, Role::Ego, Role::Other, Role::Other, Role::Other],
            &classes,
        );
        assert_eq!(
            rows,
            vec![
                ObjectClass::Car,
                ObjectClass::Car,
                ObjectClass::Truck,
                ObjectClass::Truck,
                ObjectClass::Unknown
            ]
        );
        assert_eq!(ObjectClass::from_ros(4), ObjectClass::Pedestrian);
        assert_eq!(ObjectClass::from_ros(8), ObjectClass::Motorcycle);
        assert_eq!(ObjectClass::from_ros(10), ObjectClass::Unknown);
    }
}
