//! Property tests of the ros2msg parser, the CDR codec and the MCAP reader: random schemas and
//! messages survive encode → decode in both byte orders, schema text survives print → parse, and
//! random or mutated bytes give errors, never panics.

use mlcp_ingest::mcap::{self, Compression, WriteOptions};
use mlcp_ingest::ros2::cdr::{decode_value, encode_value, Value};
use mlcp_ingest::ros2::map::{ObjectsDecoder, OdomDecoder};
use mlcp_ingest::ros2::msgdefs;
use mlcp_ingest::ros2::plan::{Plan, Request};
use mlcp_ingest::ros2::schema::{
    compile, compile_text, parse_schema, ArrayKind, ConstDef, Elem, FieldDef, Layout, MsgDef, Prim,
    Schema, TypeRef,
};
use mlcp_ingest::ros2::synth::synthetic_frame;
use mlcp_ingest::ReadOptions;
use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::path::Path;

/// (kind, array, default?, reference form) of one field; kind 0..13 = Prim::ALL, 13 string,
/// 14 wstring, 15 bounded string, 16+ a message defined later.
type FieldSpec = (u8, u8, u8, bool, u8);

fn array_kind(a: u8, n: u8) -> ArrayKind {
    match a % 4 {
        0 => ArrayKind::Single,
        1 => ArrayKind::Fixed(u32::from(n % 4) + 1),
        2 => ArrayKind::Bounded(u32::from(n % 4) + 1),
        _ => ArrayKind::Unbounded,
    }
}

fn build_schema(specs: &[Vec<FieldSpec>], consts: &[(i32, String)]) -> Schema {
    let n = specs.len();
    let mut defs: Vec<MsgDef> = Vec::new();
    for (i, fields) in specs.iter().enumerate() {
        let mut out = Vec::new();
        for (k, &(kind, a, len, with_default, form)) in fields.iter().enumerate() {
            let array = array_kind(a, len);
            let ty = match kind % 17 {
                p @ 0..=12 => TypeRef::Prim(Prim::ALL[p as usize]),
                13 => TypeRef::Str {
                    wide: false,
                    bound: None,
                },
                14 => TypeRef::Str {
                    wide: true,
                    bound: None,
                },
                15 => TypeRef::Str {
                    wide: false,
                    bound: Some(u32::from(len % 8) + 1),
                },
                _ if i + 1 < n => {
                    let j = i + 1 + (len as usize % (n - i - 1));
                    let pkg = (form % 2 == 1).then(|| "p".to_string());
                    TypeRef::Msg {
                        pkg,
                        name: format!("T{j}"),
                    }
                }
                _ => TypeRef::Prim(Prim::F64),
            };
            let default = match (&ty, array, with_default) {
                (TypeRef::Prim(Prim::Bool), ArrayKind::Single, true) => Some("true".to_string()),
                (TypeRef::Prim(Prim::F32 | Prim::F64), ArrayKind::Single, true) => {
                    Some("1.5".into())
                }
                (TypeRef::Prim(_), ArrayKind::Single, true) => Some("7".into()),
                (TypeRef::Str { .. }, ArrayKind::Single, true) => Some("\"#\"".into()),
                _ => None,
            };
            out.push(FieldDef {
                ty,
                array,
                name: format!("f{k}"),
                default,
            });
        }
        let constants = if i == 0 {
            consts
                .iter()
                .enumerate()
                .map(|(k, (v, s))| {
                    if k % 2 == 0 {
                        ConstDef {
                            ty: TypeRef::Prim(Prim::I32),
                            name: format!("C{k}"),
                            value: v.to_string(),
                        }
                    } else {
                        ConstDef {
                            ty: TypeRef::Str {
                                wide: false,
                                bound: None,
                            },
                            name: format!("S{k}"),
                            value: format!("\"{s}\""),
                        }
                    }
                })
                .collect()
        } else {
            Vec::new()
        };
        defs.push(MsgDef {
            pkg: "p".into(),
            name: format!("T{i}"),
            fields: out,
            constants,
        });
    }
    let root = defs.remove(0);
    Schema { root, deps: defs }
}

fn random_value(layout: &Layout, s: u32, rng: &mut StdRng) -> Value {
    let st = layout.get(s);
    Value::Struct(
        st.fields
            .iter()
            .map(|f| {
                let n = match f.array {
                    ArrayKind::Single => return random_elem(layout, f.elem, rng),
                    ArrayKind::Fixed(n) => n as usize,
                    ArrayKind::Bounded(b) => rng.gen_range(0..=b as usize),
                    ArrayKind::Unbounded => rng.gen_range(0..4),
                };
                Value::Array((0..n).map(|_| random_elem(layout, f.elem, rng)).collect())
            })
            .collect(),
    )
}

fn random_elem(layout: &Layout, e: Elem, rng: &mut StdRng) -> Value {
    match e {
        Elem::Prim(p) => match p {
            Prim::Bool => Value::Bool(rng.gen()),
            Prim::Byte | Prim::Char | Prim::U8 => Value::U8(rng.gen()),
            Prim::I8 => Value::I8(rng.gen()),
            Prim::I16 => Value::I16(rng.gen()),
            Prim::U16 => Value::U16(rng.gen()),
            Prim::I32 => Value::I32(rng.gen()),
            Prim::U32 => Value::U32(rng.gen()),
            Prim::I64 => Value::I64(rng.gen()),
            Prim::U64 => Value::U64(rng.gen()),
            Prim::F32 => Value::F32(rng.gen_range(-1e6f32..1e6)),
            Prim::F64 => Value::F64(rng.gen_range(-1e12..1e12)),
        },
        Elem::Str { wide, bound } => {
            let max = bound.map_or(6, |b| b as usize);
            let len = rng.gen_range(0..=max);
            let s: String = (0..len)
                .map(|_| {
                    if wide {
                        char::from_u32(rng.gen_range(1..0xD000)).unwrap_or('x')
                    } else {
                        ['a', 'Z', ' ', 'é', '漢', '#', '"'][rng.gen_range(0..7)]
                    }
                })
                .collect();
            Value::Str(s)
        }
        Elem::Struct(i) => random_value(layout, i, rng),
    }
}

fn field_spec() -> impl Strategy<Value = FieldSpec> {
    (
        any::<u8>(),
        any::<u8>(),
        any::<u8>(),
        any::<bool>(),
        any::<u8>(),
    )
}

fn schema_specs() -> impl Strategy<Value = (Vec<Vec<FieldSpec>>, Vec<(i32, String)>)> {
    (
        prop::collection::vec(prop::collection::vec(field_spec(), 0..6), 1..5),
        prop::collection::vec((any::<i32>(), "[a-z =#]{0,8}"), 0..4),
    )
}

/// Paths and values of every numeric non-array field reachable without crossing an array.
fn numeric_paths(layout: &Layout, s: u32, v: &Value, prefix: &str, out: &mut Vec<(String, f64)>) {
    let Value::Struct(vals) = v else { return };
    for (f, v) in layout.get(s).fields.iter().zip(vals) {
        let path = if prefix.is_empty() {
            f.name.clone()
        } else {
            format!("{prefix}.{}", f.name)
        };
        match (f.elem, f.array, v) {
            (Elem::Struct(i), ArrayKind::Single, v) => numeric_paths(layout, i, v, &path, out),
            (Elem::Prim(_), ArrayKind::Single, v) => {
                let x = match *v {
                    Value::Bool(b) => f64::from(u8::from(b)),
                    Value::U8(x) => f64::from(x),
                    Value::I8(x) => f64::from(x),
                    Value::I16(x) => f64::from(x),
                    Value::U16(x) => f64::from(x),
                    Value::I32(x) => f64::from(x),
                    Value::U32(x) => f64::from(x),
                    Value::I64(x) => x as f64,
                    Value::U64(x) => x as f64,
                    Value::F32(x) => f64::from(x),
                    Value::F64(x) => x,
                    _ => continue,
                };
                out.push((path, x));
            }
            (
                Elem::Prim(_),
                ArrayKind::Fixed(_) | ArrayKind::Bounded(_) | ArrayKind::Unbounded,
                Value::Array(items),
            ) => {
                if let Some(Value::F64(x)) = items.first() {
                    out.push((format!("{path}[0]"), *x));
                }
            }
            _ => {}
        }
    }
}

/// Every numeric field of `v` (path, value) and a plan that extracts them all.
fn plan_for_numbers(layout: &Layout, v: &Value) -> (Vec<(String, f64)>, Plan) {
    let mut want = Vec::new();
    numeric_paths(layout, layout.root, v, "", &mut want);
    let reqs: Vec<Request<'_>> = want
        .iter()
        .map(|(p, _)| Request {
            path: p,
            required: true,
        })
        .collect();
    let plan = Plan::compile(layout, &reqs, None).unwrap();
    (want, plan)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn plan_extracts_what_the_generic_decoder_sees((specs, consts) in schema_specs(), seed in any::<u64>()) {
        let layout = compile(&build_schema(&specs, &consts)).unwrap();
        let mut rng = StdRng::seed_from_u64(seed);
        let v = random_value(&layout, layout.root, &mut rng);
        let (want, plan) = plan_for_numbers(&layout, &v);
        for le in [true, false] {
            let bytes = encode_value(&layout, &v, le).unwrap();
            let mut slots = vec![0.0; plan.n_slots()];
            plan.run(&bytes, &mut slots, &mut |_| {}).unwrap();
            for (k, (p, x)) in want.iter().enumerate() {
                prop_assert_eq!(slots[plan.slots[k].unwrap()], *x, "{}", p);
            }
        }
    }

    #[test]
    fn schema_text_round_trips((specs, consts) in schema_specs()) {
        let schema = build_schema(&specs, &consts);
        let text = schema.to_text();
        let parsed = parse_schema("p/msg/T0", &text).unwrap();
        prop_assert_eq!(&parsed, &schema);
        prop_assert_eq!(compile(&parsed).unwrap(), compile(&schema).unwrap());
    }

    #[test]
    fn random_messages_survive_encode_decode((specs, consts) in schema_specs(), seed in any::<u64>()) {
        let layout = compile(&build_schema(&specs, &consts)).unwrap();
        let mut rng = StdRng::seed_from_u64(seed);
        for _ in 0..4 {
            let v = random_value(&layout, layout.root, &mut rng);
            for le in [true, false] {
                let bytes = encode_value(&layout, &v, le).unwrap();
                prop_assert_eq!(decode_value(&layout, &bytes).unwrap(), v.clone());
            }
        }
    }

    #[test]
    fn damaged_messages_error_not_panic((specs, consts) in schema_specs(), seed in any::<u64>(),
                                        cut in any::<prop::sample::Index>(),
                                        flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..4)) {
        let layout = compile(&build_schema(&specs, &consts)).unwrap();
        let mut rng = StdRng::seed_from_u64(seed);
        let v = random_value(&layout, layout.root, &mut rng);
        let mut bytes = encode_value(&layout, &v, rng.gen()).unwrap();
        let _ = decode_value(&layout, &bytes[..cut.index(bytes.len() + 1)]);
        for (i, b) in flips {
            let k = i.index(bytes.len());
            bytes[k] ^= b;
        }
        let _ = decode_value(&layout, &bytes);
    }

    #[test]
    fn plan_and_generic_decoder_agree_on_damaged_messages((specs, consts) in schema_specs(), seed in any::<u64>(),
                                                         cut in any::<prop::sample::Index>(),
                                                         flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..3)) {
        // The plan's fast path only says "no" and its checked path says why: a damaged message
        // the generic decoder accepts must decode through the plan too, and one
        // the plan rejects must be rejected by the generic decoder too (which is stricter: it
        // also checks UTF-8).
        let layout = compile(&build_schema(&specs, &consts)).unwrap();
        let mut rng = StdRng::seed_from_u64(seed);
        let v = random_value(&layout, layout.root, &mut rng);
        let (_, plan) = plan_for_numbers(&layout, &v);
        let mut bytes = encode_value(&layout, &v, rng.gen()).unwrap();
        bytes.truncate(cut.index(bytes.len() + 1).max(bytes.len().saturating_sub(64)));
        for (i, b) in flips {
            if !bytes.is_empty() {
                let k = i.index(bytes.len());
                bytes[k] ^= b;
            }
        }
        let generic = decode_value(&layout, &bytes);
        let mut slots = vec![0.0; plan.n_slots()];
        let planned = plan.run(&bytes, &mut slots, &mut |_| {});
        if generic.is_ok() {
            prop_assert!(planned.is_ok(), "plan failed where the generic decoder did not: {:?}", planned);
        }
        if let Err(e) = planned {
            prop_assert!(generic.is_err(), "plan failed ({}) where the generic decoder did not", e);
        }
    }

    #[test]
    fn random_bytes_into_the_decoders(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        let odom = compile_text(msgdefs::ODOMETRY, &msgdefs::odometry_text()).unwrap();
        let objs = compile_text(msgdefs::OBJECT_ARRAY, &msgdefs::object_array_text()).unwrap();
        let _ = decode_value(&odom, &bytes);
        let _ = decode_value(&objs, &bytes);
        let _ = OdomDecoder::new(&odom).unwrap().decode(&bytes);
        let mut n = 0usize;
        let _ = ObjectsDecoder::new(&objs).unwrap().decode(&bytes, &mut |_, _| n += 1);
        // Also with a plausible header, so the body is really walked.
        let mut framed = vec![0u8, 1, 0, 0];
        framed.extend_from_slice(&bytes);
        let _ = decode_value(&objs, &framed);
        let _ = ObjectsDecoder::new(&objs).unwrap().decode(&framed, &mut |_, _| n += 1);
    }

    #[test]
    fn random_text_into_the_parser(text in "[a-zA-Z0-9_/<=\\[\\] #\"\n:]{0,200}") {
        let _ = parse_schema("p/msg/T", &text);
        let _ = compile_text("p/msg/T", &text);
        let _ = compile_text("not a name", &text);
    }

    #[test]
    fn mutated_schema_text_errors_not_panics(cut in any::<prop::sample::Index>(),
                                             flips in prop::collection::vec((any::<prop::sample::Index>(), 32u8..127), 1..6)) {
        let mut text: Vec<u8> = msgdefs::object_array_text().into_bytes();
        for (i, c) in flips {
            let k = i.index(text.len());
            text[k] = c;
        }
        let text = String::from_utf8_lossy(&text[..cut.index(text.len() + 1)]).into_owned();
        let _ = compile_text(msgdefs::OBJECT_ARRAY, &text);
    }
}

fn small_bag(compression: Compression) -> Vec<u8> {
    let frame = synthetic_frame(1.0, 10.0, 2, 5).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    let opts = WriteOptions {
        compression,
        chunk_size: 2048,
        ..Default::default()
    };
    let _ = mcap::write_to(&frame, &mut out, &opts).unwrap();
    out.into_inner()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn damaged_bags_error_not_panic(which in 0u8..3,
                                    flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..5),
                                    cut in any::<Option<prop::sample::Index>>()) {
        let c = [Compression::Zstd, Compression::Lz4, Compression::None][which as usize];
        let mut bytes = small_bag(c);
        for (i, b) in flips {
            let k = i.index(bytes.len());
            bytes[k] ^= b.max(1);
        }
        if let Some(cut) = cut {
            bytes.truncate(cut.index(bytes.len() + 1));
        }
        // Any outcome but a panic; a flip in a float payload can leave a valid bag.
        let _ = mcap::read_bytes(Path::new("p.mcap"), &bytes, &ReadOptions::default());
    }

    #[test]
    fn random_bytes_after_the_magic(tail in prop::collection::vec(any::<u8>(), 0..400)) {
        let mut bytes = b"\x89MCAP0\r\n".to_vec();
        bytes.extend_from_slice(&tail);
        bytes.extend_from_slice(b"\x89MCAP0\r\n");
        prop_assert!(mcap::read_bytes(Path::new("r.mcap"), &bytes, &ReadOptions::default()).is_err());
    }
}
