//! A generic decoded ROS 2 message ([`Value`]) and its CDR decoding and encoding driven by a
//! compiled [`Layout`]: for tests, inspection and the property tests against the encoder. The
//! reader's hot path uses [`super::plan`] instead.

use super::cdr::{CdrError, Reader, Writer};
use super::schema::{ArrayKind, Elem, Layout, Prim};

/// A decoded value (for tests, inspection and the encoder).
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Bool(bool),
    /// byte, char, uint8
    U8(u8),
    I8(i8),
    I16(i16),
    U16(u16),
    I32(i32),
    U32(u32),
    I64(i64),
    U64(u64),
    F32(f32),
    F64(f64),
    Str(String),
    /// Fixed array or sequence.
    Array(Vec<Value>),
    /// A message: field values in schema order.
    Struct(Vec<Value>),
}

/// Decodes a whole message (header included) into a [`Value`].
pub fn decode_value(layout: &Layout, msg: &[u8]) -> Result<Value, CdrError> {
    let mut r = Reader::new(msg)?;
    let v = decode_struct(layout, layout.root, &mut r)?;
    r.finish()?;
    Ok(v)
}

fn decode_struct(layout: &Layout, s: u32, r: &mut Reader<'_>) -> Result<Value, CdrError> {
    let st = layout.get(s);
    if st.fields.is_empty() {
        // rosidl gives an empty message one `uint8 structure_needs_at_least_one_member`.
        r.u8()?;
        return Ok(Value::Struct(Vec::new()));
    }
    let mut out = Vec::with_capacity(st.fields.len());
    for f in &st.fields {
        let v = match f.array {
            ArrayKind::Single => decode_elem(layout, f.elem, r)?,
            ArrayKind::Fixed(n) => {
                r.check_count(
                    n as usize,
                    min_size(layout, f.elem),
                    r.offset(),
                    "a fixed array",
                )?;
                decode_n(layout, f.elem, n as usize, r)?
            }
            ArrayKind::Bounded(b) => {
                let at = r.offset();
                let n = r.seq_len(min_size(layout, f.elem), "a sequence")?;
                if n > b as usize {
                    return Err(CdrError::Invalid {
                        offset: at,
                        what: format!("sequence `{}` has {n} elements, bound is {b}", f.name),
                    });
                }
                decode_n(layout, f.elem, n, r)?
            }
            ArrayKind::Unbounded => {
                let n = r.seq_len(min_size(layout, f.elem), "a sequence")?;
                decode_n(layout, f.elem, n, r)?
            }
        };
        out.push(v);
    }
    Ok(Value::Struct(out))
}

fn decode_n(layout: &Layout, e: Elem, n: usize, r: &mut Reader<'_>) -> Result<Value, CdrError> {
    let mut v = Vec::with_capacity(n);
    for _ in 0..n {
        v.push(decode_elem(layout, e, r)?);
    }
    Ok(Value::Array(v))
}

/// Fewest bytes one element takes.
pub fn min_size(layout: &Layout, e: Elem) -> usize {
    match e {
        Elem::Prim(p) => p.size(),
        Elem::Str { .. } => 4,
        Elem::Struct(i) => layout.get(i).min_size,
    }
}

fn decode_elem(layout: &Layout, e: Elem, r: &mut Reader<'_>) -> Result<Value, CdrError> {
    Ok(match e {
        Elem::Prim(p) => match p {
            Prim::Bool => Value::Bool(r.u8()? != 0),
            Prim::Byte | Prim::Char | Prim::U8 => Value::U8(r.u8()?),
            Prim::I8 => Value::I8(r.u8()? as i8),
            Prim::I16 => Value::I16(r.u16()? as i16),
            Prim::U16 => Value::U16(r.u16()?),
            Prim::I32 => Value::I32(r.u32()? as i32),
            Prim::U32 => Value::U32(r.u32()?),
            Prim::I64 => Value::I64(r.u64()? as i64),
            Prim::U64 => Value::U64(r.u64()?),
            Prim::F32 => Value::F32(f32::from_bits(r.u32()?)),
            Prim::F64 => Value::F64(f64::from_bits(r.u64()?)),
        },
        Elem::Str { wide, bound } => {
            let at = r.offset();
            let s = if wide { r.wstring()? } else { r.string()? };
            if let Some(b) = bound {
                if s.chars().count() > b as usize {
                    return Err(CdrError::Invalid {
                        offset: at,
                        what: format!("string longer than its bound {b}"),
                    });
                }
            }
            Value::Str(s)
        }
        Elem::Struct(i) => decode_struct(layout, i, r)?,
    })
}

/// Appends a decoded message to `out` as JSON text (as `cat` prints it): an object with the
/// fields by name in schema order (serde_json's own map would sort them). Integers stay exact;
/// floats are JSON numbers (an `f32` widened exactly to `f64`), except NaN and the infinities,
/// which JSON lacks: they become the strings `"nan"`, `"inf"` and `"-inf"`. An empty message is
/// `{}`; a value that does not fit the layout is an error.
pub fn write_json(layout: &Layout, value: &Value, out: &mut String) -> Result<(), CdrError> {
    struct_json(layout, layout.root, value, out)
}

fn struct_json(layout: &Layout, s: u32, v: &Value, out: &mut String) -> Result<(), CdrError> {
    let st = layout.get(s);
    let Value::Struct(vals) = v else {
        return Err(CdrError::Shape(format!("{} needs a struct value", st.name)));
    };
    if vals.len() != st.fields.len() {
        return Err(CdrError::Shape(format!(
            "{} has {} fields",
            st.name,
            st.fields.len()
        )));
    }
    out.push('{');
    for (k, (f, v)) in st.fields.iter().zip(vals).enumerate() {
        if k > 0 {
            out.push(',');
        }
        str_json(&f.name, out);
        out.push(':');
        match (f.array, v) {
            (ArrayKind::Single, v) => elem_json(layout, f.elem, v, out)?,
            (_, Value::Array(items)) => {
                out.push('[');
                for (j, it) in items.iter().enumerate() {
                    if j > 0 {
                        out.push(',');
                    }
                    elem_json(layout, f.elem, it, out)?;
                }
                out.push(']');
            }
            _ => return Err(CdrError::Shape(format!("field {} needs an array", f.name))),
        }
    }
    out.push('}');
    Ok(())
}

fn str_json(s: &str, out: &mut String) {
    // Serialising a &str cannot fail.
    out.push_str(&serde_json::to_string(s).unwrap_or_default());
}

fn float_json(x: f64, out: &mut String) {
    use std::fmt::Write as _;
    if x.is_nan() {
        out.push_str("\"nan\"");
    } else if x.is_infinite() {
        out.push_str(if x > 0.0 { "\"inf\"" } else { "\"-inf\"" });
    } else {
        let _ = write!(
            out,
            "{}",
            serde_json::Number::from_f64(x).map_or(0.into(), |n| n)
        );
    }
}

fn elem_json(layout: &Layout, e: Elem, v: &Value, out: &mut String) -> Result<(), CdrError> {
    use std::fmt::Write as _;
    let _ = match v {
        Value::Bool(b) => write!(out, "{b}"),
        Value::U8(x) => write!(out, "{x}"),
        Value::I8(x) => write!(out, "{x}"),
        Value::I16(x) => write!(out, "{x}"),
        Value::U16(x) => write!(out, "{x}"),
        Value::I32(x) => write!(out, "{x}"),
        Value::U32(x) => write!(out, "{x}"),
        Value::I64(x) => write!(out, "{x}"),
        Value::U64(x) => write!(out, "{x}"),
        Value::F32(x) => {
            float_json(f64::from(*x), out);
            Ok(())
        }
        Value::F64(x) => {
            float_json(*x, out);
            Ok(())
        }
        Value::Str(s) => {
            str_json(s, out);
            Ok(())
        }
        Value::Struct(_) => match e {
            Elem::Struct(i) => return struct_json(layout, i, v, out),
            _ => return Err(CdrError::Shape(format!("{v:?} does not fit {e:?}"))),
        },
        Value::Array(_) => return Err(CdrError::Shape("nested array".into())),
    };
    Ok(())
}

/// Encodes `value` (shaped like the layout's root) as a CDR message.
pub fn encode_value(
    layout: &Layout,
    value: &Value,
    little_endian: bool,
) -> Result<Vec<u8>, CdrError> {
    let mut w = Writer::new(little_endian);
    encode_struct(layout, layout.root, value, &mut w)?;
    Ok(w.into_bytes())
}

fn encode_struct(layout: &Layout, s: u32, v: &Value, w: &mut Writer) -> Result<(), CdrError> {
    let st = layout.get(s);
    let Value::Struct(vals) = v else {
        return Err(CdrError::Shape(format!("{} needs a struct value", st.name)));
    };
    if vals.len() != st.fields.len() {
        return Err(CdrError::Shape(format!(
            "{} has {} fields, value has {}",
            st.name,
            st.fields.len(),
            vals.len()
        )));
    }
    if st.fields.is_empty() {
        w.u8(0);
    }
    for (f, v) in st.fields.iter().zip(vals) {
        match f.array {
            ArrayKind::Single => encode_elem(layout, f.elem, v, w)?,
            kind => {
                let Value::Array(items) = v else {
                    return Err(CdrError::Shape(format!("field {} needs an array", f.name)));
                };
                match kind {
                    ArrayKind::Fixed(n) if items.len() != n as usize => {
                        return Err(CdrError::Shape(format!(
                            "field {} needs {n} elements",
                            f.name
                        )))
                    }
                    ArrayKind::Bounded(b) if items.len() > b as usize => {
                        return Err(CdrError::Shape(format!(
                            "field {} allows at most {b}",
                            f.name
                        )))
                    }
                    ArrayKind::Fixed(_) => {}
                    _ => w.seq_len(items.len()),
                }
                for it in items {
                    encode_elem(layout, f.elem, it, w)?;
                }
            }
        }
    }
    Ok(())
}

fn encode_elem(layout: &Layout, e: Elem, v: &Value, w: &mut Writer) -> Result<(), CdrError> {
    match (e, v) {
        (Elem::Prim(Prim::Bool), Value::Bool(b)) => w.u8(u8::from(*b)),
        (Elem::Prim(Prim::Byte | Prim::Char | Prim::U8), Value::U8(x)) => w.u8(*x),
        (Elem::Prim(Prim::I8), Value::I8(x)) => w.u8(*x as u8),
        (Elem::Prim(Prim::I16), Value::I16(x)) => w.u16(*x as u16),
        (Elem::Prim(Prim::U16), Value::U16(x)) => w.u16(*x),
        (Elem::Prim(Prim::I32), Value::I32(x)) => w.i32(*x),
        (Elem::Prim(Prim::U32), Value::U32(x)) => w.u32(*x),
        (Elem::Prim(Prim::I64), Value::I64(x)) => w.u64(*x as u64),
        (Elem::Prim(Prim::U64), Value::U64(x)) => w.u64(*x),
        (Elem::Prim(Prim::F32), Value::F32(x)) => w.f32(*x),
        (Elem::Prim(Prim::F64), Value::F64(x)) => w.f64(*x),
        (Elem::Str { wide, bound }, Value::Str(s)) => {
            if bound.is_some_and(|b| s.chars().count() > b as usize) {
                return Err(CdrError::Shape(format!("string `{s}` exceeds its bound")));
            }
            if wide {
                w.wstring(s)
            } else {
                w.string(s)
            }
        }
        (Elem::Struct(i), v) => encode_struct(layout, i, v, w)?,
        (e, v) => return Err(CdrError::Shape(format!("{v:?} does not fit {e:?}"))),
    }
    Ok(())
}

#[cfg(test)]
mod json_tests {
    use super::*;
    use crate::ros2::layout::compile_text;

    #[test]
    fn fields_by_name_with_nan_and_nested_arrays() {
        let layout = compile_text(
            "p/M",
            "float32 a\nfloat64[2] b\nstring s\nQ[] q\nbool t\n\
             ================================================================================\n\
             MSG: p/Q\nint8 x\nuint64 y\n",
        )
        .unwrap();
        let v = Value::Struct(vec![
            Value::F32(0.1),
            Value::Array(vec![Value::F64(f64::NAN), Value::F64(f64::NEG_INFINITY)]),
            Value::Str("hi".into()),
            Value::Array(vec![Value::Struct(vec![
                Value::I8(-3),
                Value::U64(u64::MAX),
            ])]),
            Value::Bool(true),
        ]);
        let bytes = encode_value(&layout, &v, true).unwrap();
        let back = decode_value(&layout, &bytes).unwrap();
        let mut j = String::new();
        write_json(&layout, &back, &mut j).unwrap();
        assert_eq!(
            j,
            format!(
                r#"{{"a":{},"b":["nan","-inf"],"s":"hi","q":[{{"x":-3,"y":{}}}],"t":true}}"#,
                f64::from(0.1f32),
                u64::MAX
            )
        );
        let parsed: serde_json::Value = serde_json::from_str(&j).unwrap();
        assert_eq!(parsed["q"][0]["y"], serde_json::json!(u64::MAX));
    }
}
