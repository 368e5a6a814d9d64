//! The decoding fast path: a [`Plan`] is a schema's layout flattened into a list of wire
//! operations (nested messages inlined), where the fields the caller asked for by path
//! (`pose.pose.position.x`, `objects.shape.dimensions[0]`) store their value into numbered `f64`
//! slots and everything else is skipped. One struct sequence may be marked to *emit*: after each
//! of its elements the caller's callback sees the slots. No value tree, no allocation, no name
//! lookup per message.
//!
//! Runs of fixed-size fields (across nested messages) are merged into one *block*: the alignment
//! of everything in a block depends only on the position modulo 8 where it starts, so each block
//! stores, for each of the 8 residues, its length and the offsets of the wanted fields. Decoding a
//! block is one bounds check and a few loads.

use super::cdr::{CdrError, Reader};
use super::schema::{ArrayKind, Elem, Layout, Prim, SchemaError, MAX_DEPTH};

/// Most operations a flattened plan may have (guards against schemas that inline exponentially).
pub const MAX_OPS: usize = 100_000;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Count {
    Fixed(u32),
    Seq(Option<u32>),
}

/// A block laid out for one start residue (position mod 8).
#[derive(Clone, Debug, PartialEq, Default)]
struct BlockVariant {
    len: u32,
    /// (offset from the block start, slot) of the `float64` fields: the common case, read in a
    /// loop without a type dispatch.
    f64s: Vec<(u32, u32)>,
    /// The same for `uint32`, `int32` and the one-byte types (ids, stamps, enums), which are
    /// common too.
    u32s: Vec<(u32, u32)>,
    i32s: Vec<(u32, u32)>,
    u8s: Vec<(u32, u32)>,
    /// (offset from the block start, type, slot) of the other wanted fields.
    taps: Vec<(u32, Prim, u32)>,
}

/// One fixed-size item of a pending block: `n` primitives, with wanted (index, slot)s.
#[derive(Clone, Debug)]
struct Item {
    prim: Prim,
    n: u32,
    taps: Vec<(u32, u32)>,
}

#[derive(Clone, Debug, PartialEq)]
enum Op {
    Block(Box<[BlockVariant; 8]>),
    PrimArray {
        prim: Prim,
        count: Count,
        /// (element index, slot), ascending by index.
        taps: Vec<(u32, u32)>,
    },
    Str {
        wide: bool,
        count: Option<Count>,
    },
    Structs {
        count: Count,
        min_size: usize,
        body_len: u32,
        emit: bool,
        slots: (u32, u32),
    },
}

/// A field the caller wants, by dotted path; `required` ones must exist in the schema.
#[derive(Clone, Copy, Debug)]
pub struct Request<'a> {
    pub path: &'a str,
    pub required: bool,
}

/// A compiled extraction plan (see the module docs).
#[derive(Clone, Debug)]
pub struct Plan {
    ops: Vec<Op>,
    n_slots: usize,
    /// Per request, its slot (None: optional and absent).
    pub slots: Vec<Option<usize>>,
}

struct Builder<'a> {
    layout: &'a Layout,
    requests: &'a [Request<'a>],
    emit: Option<&'a str>,
    ops: Vec<Op>,
    slot_of_request: Vec<Option<usize>>,
    n_slots: u32,
    pending: Vec<Item>,
}

impl Plan {
    /// Flattens `layout` for the requested paths. `emit` names a struct sequence (e.g.
    /// `objects`) whose elements are reported one by one.
    pub fn compile(
        layout: &Layout,
        requests: &[Request<'_>],
        emit: Option<&str>,
    ) -> Result<Plan, SchemaError> {
        let mut b = Builder {
            layout,
            requests,
            emit,
            ops: Vec::new(),
            slot_of_request: vec![None; requests.len()],
            n_slots: 0,
            pending: Vec::new(),
        };
        b.walk(layout.root, "", 0)?;
        b.flush()?;
        let missing: Vec<&str> = requests
            .iter()
            .zip(&b.slot_of_request)
            .filter(|(r, s)| r.required && s.is_none())
            .map(|(r, _)| r.path)
            .collect();
        if !missing.is_empty() {
            return Err(SchemaError::Other(format!(
                "{} has no numeric field {}",
                layout.root().name,
                missing.join(", ")
            )));
        }
        if let Some(e) = emit {
            if !b
                .ops
                .iter()
                .any(|o| matches!(o, Op::Structs { emit: true, .. }))
            {
                return Err(SchemaError::Other(format!(
                    "{} has no message sequence `{e}`",
                    layout.root().name
                )));
            }
        }
        Ok(Plan {
            ops: b.ops,
            n_slots: b.n_slots as usize,
            slots: b.slot_of_request,
        })
    }

    /// Number of slots the caller's buffer needs.
    pub fn n_slots(&self) -> usize {
        self.n_slots
    }

    /// Decodes `msg` (header included) into `slots` (NaN where absent), calling `on_elem` after
    /// each element of the emitting sequence.
    pub fn run<F: FnMut(&[f64])>(
        &self,
        msg: &[u8],
        slots: &mut [f64],
        on_elem: &mut F,
    ) -> Result<(), CdrError> {
        slots.fill(f64::NAN);
        let mut r = Reader::new(msg)?;
        exec(&self.ops, &mut r, slots, on_elem)?;
        r.finish()
    }
}

impl Builder<'_> {
    fn push(&mut self, op: Op) -> Result<(), SchemaError> {
        if self.ops.len() >= MAX_OPS {
            return Err(SchemaError::Other(format!(
                "{} flattens to more than {MAX_OPS} fields",
                self.layout.root().name
            )));
        }
        self.ops.push(op);
        Ok(())
    }

    /// Adds a fixed-size item to the pending block.
    fn item(&mut self, prim: Prim, n: u32, taps: Vec<(u32, u32)>) {
        self.pending.push(Item { prim, n, taps });
    }

    /// Turns the pending fixed-size items into one block op.
    fn flush(&mut self) -> Result<(), SchemaError> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let items = std::mem::take(&mut self.pending);
        let mut variants: [BlockVariant; 8] = Default::default();
        for (r, v) in variants.iter_mut().enumerate() {
            let mut pos = r as u64;
            for it in &items {
                if it.n == 0 {
                    continue;
                }
                let size = it.prim.size() as u64;
                pos = pos.div_ceil(size) * size;
                for &(idx, slot) in &it.taps {
                    if idx < it.n {
                        let off = (pos + u64::from(idx) * size - r as u64) as u32;
                        match it.prim {
                            Prim::F64 => v.f64s.push((off, slot)),
                            Prim::U32 => v.u32s.push((off, slot)),
                            Prim::I32 => v.i32s.push((off, slot)),
                            Prim::U8 | Prim::Bool | Prim::Byte | Prim::Char => {
                                v.u8s.push((off, slot))
                            }
                            p => v.taps.push((off, p, slot)),
                        }
                    }
                }
                pos += size * u64::from(it.n);
            }
            v.len = u32::try_from(pos - r as u64).map_err(|_| {
                SchemaError::Other(format!(
                    "{} has a fixed block larger than 4 GiB",
                    self.layout.root().name
                ))
            })?;
        }
        self.push(Op::Block(Box::new(variants)))
    }

    fn take_slot(&mut self, path: &str) -> Option<u32> {
        let i = self.requests.iter().position(|r| r.path == path)?;
        let s = self.n_slots;
        self.n_slots += 1;
        self.slot_of_request[i] = Some(s as usize);
        Some(s)
    }

    fn walk(&mut self, s: u32, prefix: &str, depth: usize) -> Result<(), SchemaError> {
        if depth > MAX_DEPTH {
            return Err(SchemaError::TooDeep(self.layout.get(s).name.clone()));
        }
        let layout = self.layout;
        let st = layout.get(s);
        if st.fields.is_empty() {
            self.item(Prim::U8, 1, Vec::new());
            return Ok(());
        }
        for f in &st.fields {
            let path = if prefix.is_empty() {
                f.name.clone()
            } else {
                format!("{prefix}.{}", f.name)
            };
            let count = match f.array {
                ArrayKind::Single => None,
                ArrayKind::Fixed(n) => Some(Count::Fixed(n)),
                ArrayKind::Bounded(b) => Some(Count::Seq(Some(b))),
                ArrayKind::Unbounded => Some(Count::Seq(None)),
            };
            match (f.elem, count) {
                (Elem::Prim(prim), None) => {
                    let taps = self.take_slot(&path).map(|s| (0, s)).into_iter().collect();
                    self.item(prim, 1, taps);
                }
                (Elem::Prim(prim), Some(count)) => {
                    let mut taps = Vec::new();
                    for idx in 0..16u32 {
                        if let Some(slot) = self.take_slot(&format!("{path}[{idx}]")) {
                            taps.push((idx, slot));
                        }
                    }
                    match count {
                        Count::Fixed(n) => self.item(prim, n, taps),
                        Count::Seq(_) => {
                            self.flush()?;
                            self.push(Op::PrimArray { prim, count, taps })?;
                        }
                    }
                }
                (Elem::Str { wide, .. }, count) => {
                    self.flush()?;
                    self.push(Op::Str { wide, count })?;
                }
                (Elem::Struct(i), None) => self.walk(i, &path, depth + 1)?,
                (Elem::Struct(i), Some(count)) => {
                    self.flush()?;
                    let at = self.ops.len();
                    let emit = self.emit == Some(path.as_str());
                    self.push(Op::Structs {
                        count,
                        min_size: layout.get(i).min_size,
                        body_len: 0,
                        emit,
                        slots: (0, 0),
                    })?;
                    let lo = self.n_slots;
                    // Only the emitting sequence's elements are addressable by path.
                    let saved = self.requests;
                    if !emit {
                        self.requests = &[];
                    }
                    self.walk(i, &path, depth + 1)?;
                    self.flush()?;
                    self.requests = saved;
                    let body = (self.ops.len() - at - 1) as u32;
                    let hi = self.n_slots;
                    if let Op::Structs {
                        body_len, slots, ..
                    } = &mut self.ops[at]
                    {
                        *body_len = body;
                        *slots = (lo, hi);
                    }
                }
            }
        }
        Ok(())
    }
}

/// Reads a primitive at `off` of a block whose length was checked (0 if it were not).
#[inline(always)]
fn prim_at(b: &[u8], off: usize, p: Prim, le: bool) -> f64 {
    macro_rules! rd {
        ($t:ty, $n:expr) => {{
            let a: [u8; $n] = b
                .get(off..off + $n)
                .and_then(|s| s.try_into().ok())
                .unwrap_or([0; $n]);
            if le {
                <$t>::from_le_bytes(a)
            } else {
                <$t>::from_be_bytes(a)
            }
        }};
    }
    match p {
        Prim::F64 => rd!(f64, 8),
        Prim::Bool | Prim::Byte | Prim::Char | Prim::U8 => f64::from(rd!(u8, 1)),
        Prim::I8 => f64::from(rd!(i8, 1)),
        Prim::I16 => f64::from(rd!(i16, 2)),
        Prim::U16 => f64::from(rd!(u16, 2)),
        Prim::I32 => f64::from(rd!(i32, 4)),
        Prim::U32 => f64::from(rd!(u32, 4)),
        Prim::I64 => rd!(i64, 8) as f64,
        Prim::U64 => rd!(u64, 8) as f64,
        Prim::F32 => f64::from(rd!(f32, 4)),
    }
}

fn read_count(r: &mut Reader<'_>, count: Count, min: usize) -> Result<usize, CdrError> {
    match count {
        Count::Fixed(n) => {
            r.check_count(n as usize, min, r.offset(), "a fixed array")?;
            Ok(n as usize)
        }
        Count::Seq(bound) => {
            let at = r.offset();
            let n = r.seq_len(min, "a sequence")?;
            match bound {
                Some(b) if n > b as usize => Err(CdrError::Invalid {
                    offset: at,
                    what: format!("sequence has {n} elements, its bound is {b}"),
                }),
                _ => Ok(n),
            }
        }
    }
}

/// [`read_count`] without the error: `None` when it would fail.
#[inline(always)]
fn try_count(r: &mut Reader<'_>, count: Count, min: usize) -> Option<usize> {
    let n = match count {
        Count::Fixed(n) => n as usize,
        Count::Seq(bound) => {
            let n = r.try_u32()? as usize;
            if bound.is_some_and(|b| n > b as usize) {
                return None;
            }
            n
        }
    };
    (n.checked_mul(min.max(1))? <= r.left()).then_some(n)
}

/// Runs `ops`. Each op is first tried on a fast path that only says whether it worked; when it
/// did not, the reader is rewound to the op's start and the op runs again on the checked path,
/// which finds the same problem and describes it. Valid messages never take the checked path
/// (except for the rare ops the fast path leaves to it: wide strings and arrays of strings).
fn exec<F: FnMut(&[f64])>(
    ops: &[Op],
    r: &mut Reader<'_>,
    slots: &mut [f64],
    on_elem: &mut F,
) -> Result<(), CdrError> {
    let mut i = 0;
    while let Some(op) = ops.get(i) {
        let at = r.position();
        let fast = match op {
            Op::Structs {
                count,
                min_size,
                body_len,
                emit,
                slots: (lo, hi),
            } => {
                let body = &ops[i + 1..i + 1 + *body_len as usize];
                let n = match try_count(r, *count, *min_size) {
                    Some(n) => n,
                    None => {
                        r.rewind(at);
                        read_count(r, *count, *min_size)?
                    }
                };
                for _ in 0..n {
                    if *emit {
                        slots[*lo as usize..*hi as usize].fill(f64::NAN);
                    }
                    exec(body, r, slots, on_elem)?;
                    if *emit {
                        on_elem(slots);
                    }
                }
                i += 1 + *body_len as usize;
                continue;
            }
            Op::Block(variants) => {
                let v = &variants[r.residue()];
                let le = r.little_endian();
                r.try_take(v.len as usize)
                    .map(|block| store_block(v, block, le, slots))
            }
            op => fast_op(op, r, slots),
        };
        if fast.is_none() {
            r.rewind(at);
            checked_op(op, r, slots)?;
        }
        i += 1;
    }
    Ok(())
}

/// One op other than `Structs` on the fast path: `None` (reader position then undefined) when
/// the bytes do not fit or the op is one it leaves to [`checked_op`].
#[inline(always)]
fn fast_op(op: &Op, r: &mut Reader<'_>, slots: &mut [f64]) -> Option<()> {
    match op {
        Op::Str {
            wide: false,
            count: None,
        } => {
            let n = r.try_u32()? as usize;
            if n > 0 && r.try_take(n)?.last() != Some(&0) {
                return None;
            }
        }
        Op::PrimArray {
            prim,
            count: count @ Count::Seq(_),
            taps,
        } => {
            let size = prim.size();
            let n = try_count(r, *count, size)?;
            if n > 0 {
                r.try_align(size)?;
                let body = r.try_take(n * size)?;
                let le = r.little_endian();
                for &(idx, s) in taps {
                    let idx = idx as usize;
                    if idx >= n {
                        break;
                    }
                    slots[s as usize] = prim_at(body, idx * size, *prim, le);
                }
            }
        }
        _ => return None,
    }
    Some(())
}

/// The wanted fields of a block whose bytes were taken.
#[inline(always)]
fn store_block(v: &BlockVariant, block: &[u8], le: bool, slots: &mut [f64]) {
    let word = |off: u32| {
        let o = off as usize;
        block
            .get(o..o + 8)
            .and_then(|s| <[u8; 8]>::try_from(s).ok())
            .unwrap_or([0; 8])
    };
    let half = |off: u32| {
        let o = off as usize;
        block
            .get(o..o + 4)
            .and_then(|s| <[u8; 4]>::try_from(s).ok())
            .unwrap_or([0; 4])
    };
    if le {
        for &(off, slot) in &v.f64s {
            slots[slot as usize] = f64::from_le_bytes(word(off));
        }
        for &(off, slot) in &v.u32s {
            slots[slot as usize] = f64::from(u32::from_le_bytes(half(off)));
        }
        for &(off, slot) in &v.i32s {
            slots[slot as usize] = f64::from(i32::from_le_bytes(half(off)));
        }
    } else {
        for &(off, slot) in &v.f64s {
            slots[slot as usize] = f64::from_be_bytes(word(off));
        }
        for &(off, slot) in &v.u32s {
            slots[slot as usize] = f64::from(u32::from_be_bytes(half(off)));
        }
        for &(off, slot) in &v.i32s {
            slots[slot as usize] = f64::from(i32::from_be_bytes(half(off)));
        }
    }
    for &(off, slot) in &v.u8s {
        slots[slot as usize] = f64::from(block.get(off as usize).copied().unwrap_or(0));
    }
    for &(off, prim, slot) in &v.taps {
        slots[slot as usize] = prim_at(block, off as usize, prim, le);
    }
}

/// One op other than `Structs`, every length and alignment checked and described on failure.
#[cold]
fn checked_op(op: &Op, r: &mut Reader<'_>, slots: &mut [f64]) -> Result<(), CdrError> {
    match op {
        Op::Block(variants) => {
            let v = &variants[r.residue()];
            let le = r.little_endian();
            let block = r.take_block(v.len as usize)?;
            store_block(v, block, le, slots);
        }
        Op::PrimArray { prim, count, taps } => {
            let n = read_count(r, *count, prim.size())?;
            let mut done = 0usize;
            for &(idx, s) in taps {
                let idx = idx as usize;
                if idx >= n {
                    break;
                }
                r.skip_prims(*prim, idx - done)?;
                slots[s as usize] = r.prim_f64(*prim)?;
                done = idx + 1;
            }
            r.skip_prims(*prim, n - done)?;
        }
        Op::Str { wide, count } => {
            let n = match count {
                None => 1,
                Some(c) => read_count(r, *c, 4)?,
            };
            for _ in 0..n {
                r.skip_str(*wide)?;
            }
        }
        Op::Structs { .. } => {
            return Err(CdrError::Invalid {
                offset: r.offset(),
                what: "internal: a message sequence outside the plan's loop".into(),
            })
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::cdr::{encode_value, Value};
    use super::super::schema::compile_text;
    use super::*;

    fn req(path: &str) -> Request<'_> {
        Request {
            path,
            required: true,
        }
    }

    #[test]
    fn extracts_paths_and_emits_elements() {
        let text = format!(
            "Hdr h\nstring name\nItem[] items\n{}\nMSG: a/Hdr\nint32 sec\n{}\nMSG: a/Item\nuint32 id\nfloat64[<=3] d\nstring s\n",
            "=".repeat(80),
            "=".repeat(80)
        );
        let l = compile_text("a/msg/A", &text).unwrap();
        let item = |id: u32, d: &[f64]| {
            Value::Struct(vec![
                Value::U32(id),
                Value::Array(d.iter().map(|&x| Value::F64(x)).collect()),
                Value::Str("x".into()),
            ])
        };
        let v = Value::Struct(vec![
            Value::Struct(vec![Value::I32(-5)]),
            Value::Str("n".into()),
            Value::Array(vec![item(1, &[1.0, 2.0, 3.0]), item(2, &[4.0])]),
        ]);
        let reqs = [
            req("h.sec"),
            req("items.id"),
            req("items.d[1]"),
            req("items.d[0]"),
        ];
        let p = Plan::compile(&l, &reqs, Some("items")).unwrap();
        for le in [true, false] {
            let msg = encode_value(&l, &v, le).unwrap();
            let mut slots = vec![0.0; p.n_slots()];
            let mut seen = Vec::new();
            let s = p.slots.clone();
            p.run(&msg, &mut slots, &mut |sl: &[f64]| {
                let g = |k: usize| sl[s[k].unwrap()];
                seen.push((g(0), g(1), g(2), g(3)));
            })
            .unwrap();
            assert_eq!(seen[0], (-5.0, 1.0, 2.0, 1.0));
            assert_eq!(seen[1].1, 2.0);
            assert!(seen[1].2.is_nan());
            assert_eq!(seen[1].3, 4.0);
        }
    }

    #[test]
    fn missing_required_path_is_an_error() {
        let l = compile_text("a/msg/A", "float64 x\n").unwrap();
        assert!(Plan::compile(&l, &[req("y")], None).is_err());
        let opt = Request {
            path: "y",
            required: false,
        };
        assert_eq!(Plan::compile(&l, &[opt], None).unwrap().slots, vec![None]);
        assert!(Plan::compile(&l, &[], Some("objects")).is_err());
    }
}
