//! ros2msg schema text: parsing rosbag2's concatenated definitions, printing them back, and
//! compiling them into a flat, resolved [`Layout`] that the CDR code walks without name lookups.
//!
//! The text is the top-level definition followed, for every dependency, by a line of `=` (80 in
//! rosbag2) and a line `MSG: pkg/Type`. A line is a field (`type name [default]`), a constant
//! (`type NAME=value`), a comment (`# ...`) or blank. Types are the built-ins, `string<=N`,
//! `wstring<=N`, or a message by full (`pkg/Type`, `pkg/msg/Type`) or relative (same package)
//! name, with `[N]`, `[<=N]` or `[]` suffixes; `Header` means `std_msgs/Header`.

use std::fmt::Write as _;
use thiserror::Error;

/// Deepest nesting of message types a schema may have (ROS 2 messages rarely exceed 6).
pub const MAX_DEPTH: usize = 32;
/// Largest fixed array size accepted in a schema.
pub const MAX_FIXED_ARRAY: u32 = 1 << 24;

/// Why a schema could not be parsed or compiled.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SchemaError {
    #[error("{msg}, line {line}: {what}")]
    Syntax {
        msg: String,
        line: usize,
        what: String,
    },
    #[error("{msg}: unknown type `{ty}` (not a built-in and not defined in the schema text)")]
    UnknownType { msg: String, ty: String },
    #[error("message type {0} refers to itself (directly or through its fields)")]
    Recursive(String),
    #[error("message types nest deeper than {MAX_DEPTH} levels (at {0})")]
    TooDeep(String),
    #[error("{0}")]
    Other(String),
}

/// A built-in primitive type with a fixed wire size.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Prim {
    Bool,
    Byte,
    Char,
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl Prim {
    /// All primitives (for tests and generators).
    pub const ALL: [Prim; 13] = [
        Prim::Bool,
        Prim::Byte,
        Prim::Char,
        Prim::I8,
        Prim::U8,
        Prim::I16,
        Prim::U16,
        Prim::I32,
        Prim::U32,
        Prim::I64,
        Prim::U64,
        Prim::F32,
        Prim::F64,
    ];

    /// Size on the wire and alignment, bytes.
    pub fn size(self) -> usize {
        match self {
            Prim::Bool | Prim::Byte | Prim::Char | Prim::I8 | Prim::U8 => 1,
            Prim::I16 | Prim::U16 => 2,
            Prim::I32 | Prim::U32 | Prim::F32 => 4,
            Prim::I64 | Prim::U64 | Prim::F64 => 8,
        }
    }

    /// The ros2msg spelling.
    pub fn name(self) -> &'static str {
        match self {
            Prim::Bool => "bool",
            Prim::Byte => "byte",
            Prim::Char => "char",
            Prim::I8 => "int8",
            Prim::U8 => "uint8",
            Prim::I16 => "int16",
            Prim::U16 => "uint16",
            Prim::I32 => "int32",
            Prim::U32 => "uint32",
            Prim::I64 => "int64",
            Prim::U64 => "uint64",
            Prim::F32 => "float32",
            Prim::F64 => "float64",
        }
    }

    fn parse(s: &str) -> Option<Prim> {
        Prim::ALL.into_iter().find(|p| p.name() == s)
    }
}

/// The element type of a field as written in the text (not yet resolved).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TypeRef {
    Prim(Prim),
    /// `string` or `wstring`, with an optional `<=N` bound.
    Str {
        wide: bool,
        bound: Option<u32>,
    },
    /// A message type: package (when given) and name.
    Msg {
        pkg: Option<String>,
        name: String,
    },
}

/// Array-ness of a field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArrayKind {
    Single,
    Fixed(u32),
    Bounded(u32),
    Unbounded,
}

/// One field line.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldDef {
    pub ty: TypeRef,
    pub array: ArrayKind,
    pub name: String,
    /// The default value's text, as written.
    pub default: Option<String>,
}

/// One constant line (`type NAME=value`).
#[derive(Clone, Debug, PartialEq)]
pub struct ConstDef {
    pub ty: TypeRef,
    pub name: String,
    pub value: String,
}

/// One message definition.
#[derive(Clone, Debug, PartialEq)]
pub struct MsgDef {
    /// Package, e.g. `nav_msgs`.
    pub pkg: String,
    /// Type name, e.g. `Odometry`.
    pub name: String,
    pub fields: Vec<FieldDef>,
    pub constants: Vec<ConstDef>,
}

impl MsgDef {
    /// `pkg/Type`.
    pub fn full_name(&self) -> String {
        format!("{}/{}", self.pkg, self.name)
    }
}

/// A parsed schema record: the top-level definition and its dependencies.
#[derive(Clone, Debug, PartialEq)]
pub struct Schema {
    pub root: MsgDef,
    pub deps: Vec<MsgDef>,
}

/// Splits `pkg/msg/Type` or `pkg/Type` into (`pkg`, `Type`).
pub fn split_type_name(full: &str) -> Option<(&str, &str)> {
    let parts: Vec<&str> = full.trim().split('/').collect();
    match parts.as_slice() {
        [p, n] if is_ident(p) && is_ident(n) => Some((p, n)),
        [p, "msg", n] if is_ident(p) && is_ident(n) => Some((p, n)),
        _ => None,
    }
}

fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(ch) if ch.is_ascii_alphabetic())
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_')
}

/// Parses a rosbag2 schema record. `type_name` is the schema record's name
/// (`nav_msgs/msg/Odometry`), which names the top-level definition.
pub fn parse_schema(type_name: &str, text: &str) -> Result<Schema, SchemaError> {
    let (pkg, name) = split_type_name(type_name).ok_or_else(|| {
        SchemaError::Other(format!(
            "schema name `{type_name}` is not of the form pkg/msg/Type"
        ))
    })?;
    let mut sections: Vec<(String, String, usize, Vec<&str>)> =
        vec![(pkg.to_string(), name.to_string(), 1, Vec::new())];
    let mut lines = text.lines().enumerate().peekable();
    while let Some((i, line)) = lines.next() {
        let trimmed = line.trim();
        if trimmed.len() >= 3 && trimmed.bytes().all(|b| b == b'=') {
            let (j, header) = lines.next().ok_or_else(|| SchemaError::Syntax {
                msg: type_name.into(),
                line: i + 1,
                what: "separator line without a following `MSG: pkg/Type` line".into(),
            })?;
            let header = header.trim();
            if let Some(rest) = header.strip_prefix("IDL:") {
                return Err(SchemaError::Other(format!(
                    "dependency {} is given as IDL; only ros2msg text is supported",
                    rest.trim()
                )));
            }
            let dep = header
                .strip_prefix("MSG:")
                .ok_or_else(|| SchemaError::Syntax {
                    msg: type_name.into(),
                    line: j + 1,
                    what: format!("expected `MSG: pkg/Type` after the separator, found `{header}`"),
                })?;
            let (p, n) = split_type_name(dep).ok_or_else(|| SchemaError::Syntax {
                msg: type_name.into(),
                line: j + 1,
                what: format!("`{}` is not a message type name", dep.trim()),
            })?;
            sections.push((p.to_string(), n.to_string(), j + 2, Vec::new()));
        } else if let Some(s) = sections.last_mut() {
            s.3.push(line);
        }
    }
    let mut defs = Vec::with_capacity(sections.len());
    for (pkg, name, first_line, body) in sections {
        defs.push(parse_msg(&pkg, &name, first_line, &body)?);
    }
    let root = defs.remove(0);
    Ok(Schema { root, deps: defs })
}

/// Parses the body of one definition (`first_line` is the 1-based line number of `body[0]`).
pub fn parse_msg(
    pkg: &str,
    name: &str,
    first_line: usize,
    body: &[&str],
) -> Result<MsgDef, SchemaError> {
    let mut def = MsgDef {
        pkg: pkg.into(),
        name: name.into(),
        fields: Vec::new(),
        constants: Vec::new(),
    };
    for (k, raw) in body.iter().enumerate() {
        let err = |what: String| SchemaError::Syntax {
            msg: format!("{pkg}/{name}"),
            line: first_line + k,
            what,
        };
        let line = strip_comment(raw).trim();
        if line.is_empty() {
            continue;
        }
        let (ty_text, rest) = line
            .split_once(|c: char| c.is_ascii_whitespace())
            .ok_or_else(|| err(format!("`{line}` has a type but no name")))?;
        let rest = rest.trim();
        let (ty, array) = parse_type(ty_text).map_err(&err)?;
        let const_at = rest.find('=');
        let name_end = rest
            .find(|c: char| c.is_ascii_whitespace() || c == '=')
            .unwrap_or(rest.len());
        if const_at == Some(name_end) || rest[name_end..].trim_start().starts_with('=') {
            let (cname, value) = rest.split_once('=').unwrap_or((rest, ""));
            let cname = cname.trim();
            if !is_ident(cname) {
                return Err(err(format!("`{cname}` is not a valid constant name")));
            }
            if array != ArrayKind::Single || matches!(ty, TypeRef::Msg { .. }) {
                return Err(err(format!(
                    "constant {cname} must have a primitive or string type"
                )));
            }
            let value = value.trim().to_string();
            check_literal(&ty, &value).map_err(|w| err(format!("constant {cname}: {w}")))?;
            def.constants.push(ConstDef {
                ty,
                name: cname.into(),
                value,
            });
        } else {
            let fname = &rest[..name_end];
            if !is_ident(fname) {
                return Err(err(format!("`{fname}` is not a valid field name")));
            }
            let default = rest[name_end..].trim();
            let default = (!default.is_empty()).then(|| default.to_string());
            if let (Some(d), ArrayKind::Single) = (&default, array) {
                check_literal(&ty, d).map_err(|w| err(format!("default of {fname}: {w}")))?;
            }
            def.fields.push(FieldDef {
                ty,
                array,
                name: fname.into(),
                default,
            });
        }
    }
    let mut seen = std::collections::HashSet::new();
    for n in def.fields.iter().map(|f| &f.name) {
        if !seen.insert(n) {
            return Err(SchemaError::Other(format!(
                "{pkg}/{name}: field `{n}` is defined twice"
            )));
        }
    }
    Ok(def)
}

/// Cuts a trailing comment: the first `#` outside a quoted string.
fn strip_comment(line: &str) -> &str {
    let mut quote: Option<char> = None;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '#') => return &line[..i],
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            _ => {}
        }
    }
    line
}

fn parse_type(text: &str) -> Result<(TypeRef, ArrayKind), String> {
    let (base, array) = match text.find('[') {
        Some(i) => {
            let inner = text[i + 1..]
                .strip_suffix(']')
                .ok_or_else(|| format!("`{text}`: unterminated array brackets"))?;
            let array = if inner.is_empty() {
                ArrayKind::Unbounded
            } else if let Some(n) = inner.strip_prefix("<=") {
                ArrayKind::Bounded(parse_count(n, text)?)
            } else {
                let n = parse_count(inner, text)?;
                if n == 0 {
                    return Err(format!(
                        "`{text}`: a fixed array needs at least one element"
                    ));
                }
                if n > MAX_FIXED_ARRAY {
                    return Err(format!(
                        "`{text}`: fixed array larger than {MAX_FIXED_ARRAY}"
                    ));
                }
                ArrayKind::Fixed(n)
            };
            (&text[..i], array)
        }
        None => (text, ArrayKind::Single),
    };
    let ty = if let Some(p) = Prim::parse(base) {
        TypeRef::Prim(p)
    } else if let Some(b) = base.strip_prefix("wstring") {
        TypeRef::Str {
            wide: true,
            bound: parse_str_bound(b, text)?,
        }
    } else if let Some(b) = base.strip_prefix("string") {
        TypeRef::Str {
            wide: false,
            bound: parse_str_bound(b, text)?,
        }
    } else if is_ident(base) {
        TypeRef::Msg {
            pkg: None,
            name: base.into(),
        }
    } else if let Some((p, n)) = split_type_name(base) {
        TypeRef::Msg {
            pkg: Some(p.into()),
            name: n.into(),
        }
    } else {
        return Err(format!("`{text}` is not a type"));
    };
    Ok((ty, array))
}

fn parse_count(s: &str, text: &str) -> Result<u32, String> {
    s.trim()
        .parse::<u32>()
        .map_err(|_| format!("`{text}`: array size `{s}` is not a number"))
}

fn parse_str_bound(b: &str, text: &str) -> Result<Option<u32>, String> {
    if b.is_empty() {
        return Ok(None);
    }
    let n = b
        .strip_prefix("<=")
        .ok_or_else(|| format!("`{text}` is not a type"))?;
    parse_count(n, text).map(Some)
}

/// Checks that a constant or default literal fits its type.
fn check_literal(ty: &TypeRef, v: &str) -> Result<(), String> {
    let bad = || format!("`{v}` is not a valid {}", type_text(ty, ArrayKind::Single));
    match ty {
        TypeRef::Prim(p) => {
            let ok = match p {
                Prim::Bool => matches!(v, "true" | "false" | "True" | "False" | "0" | "1"),
                Prim::F32 | Prim::F64 => v.parse::<f64>().is_ok(),
                Prim::Byte | Prim::Char | Prim::U8 => {
                    parse_int(v).is_some_and(|x| (0..=255).contains(&x))
                }
                Prim::I8 => parse_int(v).is_some_and(|x| (-128..=127).contains(&x)),
                Prim::I16 => parse_int(v).is_some_and(|x| i16::try_from(x).is_ok()),
                Prim::U16 => parse_int(v).is_some_and(|x| u16::try_from(x).is_ok()),
                Prim::I32 => parse_int(v).is_some_and(|x| i32::try_from(x).is_ok()),
                Prim::U32 => parse_int(v).is_some_and(|x| u32::try_from(x).is_ok()),
                Prim::I64 => parse_int(v).is_some_and(|x| i64::try_from(x).is_ok()),
                Prim::U64 => parse_int(v).is_some_and(|x| u64::try_from(x).is_ok()),
            };
            ok.then_some(()).ok_or_else(bad)
        }
        TypeRef::Str { bound, .. } => {
            let s = v.trim_matches(|c| c == '"' || c == '\'');
            match bound {
                Some(b) if s.chars().count() > *b as usize => {
                    Err(format!("`{v}` is longer than the bound {b}"))
                }
                _ => Ok(()),
            }
        }
        TypeRef::Msg { .. } => Err(bad()),
    }
}

fn parse_int(v: &str) -> Option<i128> {
    v.parse::<i128>().ok()
}

/// The ros2msg spelling of a field type.
pub fn type_text(ty: &TypeRef, array: ArrayKind) -> String {
    let mut s = match ty {
        TypeRef::Prim(p) => p.name().to_string(),
        TypeRef::Str { wide, bound } => {
            let base = if *wide { "wstring" } else { "string" };
            match bound {
                Some(b) => format!("{base}<={b}"),
                None => base.to_string(),
            }
        }
        TypeRef::Msg { pkg: Some(p), name } => format!("{p}/{name}"),
        TypeRef::Msg { pkg: None, name } => name.clone(),
    };
    match array {
        ArrayKind::Single => {}
        ArrayKind::Fixed(n) => write!(s, "[{n}]").unwrap_or(()),
        ArrayKind::Bounded(n) => write!(s, "[<={n}]").unwrap_or(()),
        ArrayKind::Unbounded => s.push_str("[]"),
    }
    s
}

impl MsgDef {
    /// The definition as ros2msg text (without comments).
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        for c in &self.constants {
            let _ = writeln!(
                out,
                "{} {}={}",
                type_text(&c.ty, ArrayKind::Single),
                c.name,
                c.value
            );
        }
        for f in &self.fields {
            let _ = write!(out, "{} {}", type_text(&f.ty, f.array), f.name);
            if let Some(d) = &f.default {
                let _ = write!(out, " {d}");
            }
            out.push('\n');
        }
        out
    }
}

impl Schema {
    /// The schema as rosbag2 stores it: root text, then `=`x80, `MSG: pkg/Type`, text, ...
    pub fn to_text(&self) -> String {
        let mut out = self.root.to_text();
        for d in &self.deps {
            out.push_str(&"=".repeat(80));
            let _ = write!(out, "\nMSG: {}\n", d.full_name());
            out.push_str(&d.to_text());
        }
        out
    }
}

pub use super::layout::{compile, compile_text, Elem, FieldLayout, Layout, StructLayout};

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "# top comment\nint32 X=1\nstring S=\"a # not a comment\"\nHeader header\nfloat64[3] v # three\nuint8[<=5] b\nstring<=10 name \"hi\"\nPoint[] pts\nint32 k 7\n================================================================================\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n================================================================================\nMSG: pkg/Point\nfloat64 x\nfloat64 y\n";

    #[test]
    fn parses_fields_constants_defaults_and_arrays() {
        let s = parse_schema("pkg/msg/Top", TEXT).unwrap();
        assert_eq!(s.root.constants.len(), 2);
        assert_eq!(s.root.constants[1].value, "\"a # not a comment\"");
        let f = &s.root.fields;
        assert_eq!(f.len(), 6);
        assert_eq!(f[1].array, ArrayKind::Fixed(3));
        assert_eq!(f[2].array, ArrayKind::Bounded(5));
        assert_eq!(
            f[3].ty,
            TypeRef::Str {
                wide: false,
                bound: Some(10)
            }
        );
        assert_eq!(f[3].default.as_deref(), Some("\"hi\""));
        assert_eq!(f[5].default.as_deref(), Some("7"));
        assert_eq!(s.deps.len(), 2);
        assert_eq!(s.deps[1].full_name(), "pkg/Point");
    }

    #[test]
    fn compiles_relative_header_and_builtin_time() {
        let l = compile_text("pkg/msg/Top", TEXT).unwrap();
        let root = l.root();
        assert_eq!(root.name, "pkg/Top");
        let Elem::Struct(h) = root.fields[0].elem else {
            panic!("header is a struct")
        };
        assert_eq!(l.get(h).name, "std_msgs/Header");
        let Elem::Struct(t) = l.get(h).fields[0].elem else {
            panic!("stamp is a struct")
        };
        assert_eq!(l.get(t).name, "builtin_interfaces/Time");
        assert_eq!(l.get(t).min_size, 8);
        let Elem::Struct(p) = root.fields[4].elem else {
            panic!("pts is a struct")
        };
        assert_eq!(l.get(p).name, "pkg/Point");
    }

    #[test]
    fn text_round_trip() {
        let s = parse_schema("pkg/msg/Top", TEXT).unwrap();
        let again = parse_schema("pkg/msg/Top", &s.to_text()).unwrap();
        assert_eq!(s, again);
    }

    #[test]
    fn rejects_unknown_recursive_and_bad_lines() {
        assert!(matches!(
            compile_text("a/msg/A", "b/Missing m\n"),
            Err(SchemaError::UnknownType { .. })
        ));
        assert!(matches!(
            compile_text("a/msg/A", "A self\n"),
            Err(SchemaError::Recursive(_))
        ));
        let cycle = format!("B b\n{}\nMSG: a/B\nA a\n", "=".repeat(80));
        assert!(matches!(
            compile_text("a/msg/A", &cycle),
            Err(SchemaError::Recursive(_))
        ));
        for bad in [
            "int32\n",
            "int32[x] a\n",
            "int32[3 a\n",
            "uint8 X=300\n",
            "foo bar baz qux\n",
            "int32 a\nint32 a\n",
            "int32 1bad\n",
            "int32[0] none\n",
        ] {
            let r = compile_text("a/msg/A", bad);
            assert!(r.is_err(), "{bad:?} should be rejected, got {r:?}");
        }
    }

    #[test]
    fn rejects_deep_nesting() {
        let mut text = "T0 f\n".to_string();
        for i in 0..40 {
            text.push_str(&format!("{}\nMSG: a/T{i}\nT{} f\n", "=".repeat(80), i + 1));
        }
        text.push_str(&format!("{}\nMSG: a/T40\nint32 x\n", "=".repeat(80)));
        assert!(matches!(
            compile_text("a/msg/A", &text),
            Err(SchemaError::TooDeep(_))
        ));
    }
}
