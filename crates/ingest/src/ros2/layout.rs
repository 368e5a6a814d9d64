//! A parsed ros2msg [`Schema`] compiled into a flat, resolved [`Layout`]: every message type an
//! index, relative names resolved in their package, `Header` as `std_msgs/Header`,
//! `builtin_interfaces` Time/Duration built in; unknown types, recursion and nesting deeper than
//! [`MAX_DEPTH`] rejected. The CDR code walks a layout without any name lookups.

use super::schema::{
    parse_schema, ArrayKind, FieldDef, MsgDef, Prim, Schema, SchemaError, TypeRef, MAX_DEPTH,
};
use std::collections::HashMap;

/// A resolved element type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Elem {
    Prim(Prim),
    Str {
        wide: bool,
        bound: Option<u32>,
    },
    /// Index into [`Layout::structs`].
    Struct(u32),
}

/// A resolved field.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldLayout {
    pub name: String,
    pub elem: Elem,
    pub array: ArrayKind,
}

/// A resolved message type.
#[derive(Clone, Debug, PartialEq)]
pub struct StructLayout {
    /// `pkg/Type`.
    pub name: String,
    pub fields: Vec<FieldLayout>,
    /// Fewest bytes one value can take on the wire (ignoring alignment). At least 1: fixed arrays
    /// have at least one element and an empty message carries one placeholder byte.
    pub min_size: usize,
}

/// A schema compiled for decoding: every type resolved to an index, the root at `root`.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    pub structs: Vec<StructLayout>,
    pub root: u32,
}

impl Layout {
    /// The root message type.
    pub fn root(&self) -> &StructLayout {
        &self.structs[self.root as usize]
    }

    /// A struct by index.
    pub fn get(&self, i: u32) -> &StructLayout {
        &self.structs[i as usize]
    }
}

/// `builtin_interfaces/Time` and `Duration`, used when the text does not define them.
fn builtin_def(pkg: &str, name: &str) -> Option<MsgDef> {
    if pkg != "builtin_interfaces" || !(name == "Time" || name == "Duration") {
        return None;
    }
    let sec = FieldDef {
        ty: TypeRef::Prim(Prim::I32),
        array: ArrayKind::Single,
        name: "sec".into(),
        default: None,
    };
    let nanosec = FieldDef {
        ty: TypeRef::Prim(Prim::U32),
        array: ArrayKind::Single,
        name: "nanosec".into(),
        default: None,
    };
    Some(MsgDef {
        pkg: pkg.into(),
        name: name.into(),
        fields: vec![sec, nanosec],
        constants: Vec::new(),
    })
}

/// Parses and compiles a schema record in one step.
pub fn compile_text(type_name: &str, text: &str) -> Result<Layout, SchemaError> {
    compile(&parse_schema(type_name, text)?)
}

/// Resolves every type of `schema` (relative names in the same package, `Header` as
/// `std_msgs/Header`, `builtin_interfaces` Time/Duration built in), rejecting unknown types,
/// recursion and nesting deeper than [`MAX_DEPTH`].
pub fn compile(schema: &Schema) -> Result<Layout, SchemaError> {
    let mut defs: HashMap<String, &MsgDef> = HashMap::new();
    for d in schema
        .deps
        .iter()
        .rev()
        .chain(std::iter::once(&schema.root))
    {
        defs.insert(d.full_name(), d);
    }
    let mut c = Compiler {
        defs,
        builtins: Vec::new(),
        index: HashMap::new(),
        structs: Vec::new(),
        visiting: Vec::new(),
    };
    let root = c.compile_msg(&schema.root.full_name(), 0)?;
    Ok(Layout {
        structs: c.structs,
        root,
    })
}

struct Compiler<'a> {
    defs: HashMap<String, &'a MsgDef>,
    builtins: Vec<MsgDef>,
    index: HashMap<String, u32>,
    structs: Vec<StructLayout>,
    visiting: Vec<String>,
}

impl Compiler<'_> {
    fn compile_msg(&mut self, full: &str, depth: usize) -> Result<u32, SchemaError> {
        if let Some(&i) = self.index.get(full) {
            return Ok(i);
        }
        if self.visiting.iter().any(|v| v == full) {
            return Err(SchemaError::Recursive(full.into()));
        }
        if depth > MAX_DEPTH {
            return Err(SchemaError::TooDeep(full.into()));
        }
        let def: MsgDef = match self.defs.get(full) {
            Some(d) => (*d).clone(),
            None => {
                let (p, n) = full.split_once('/').unwrap_or(("", full));
                let b = builtin_def(p, n).ok_or_else(|| SchemaError::UnknownType {
                    msg: self.visiting.last().cloned().unwrap_or_default(),
                    ty: full.into(),
                })?;
                self.builtins.push(b.clone());
                b
            }
        };
        self.visiting.push(full.into());
        let mut fields = Vec::with_capacity(def.fields.len());
        let mut min_size: usize = 0;
        for f in &def.fields {
            let elem = match &f.ty {
                TypeRef::Prim(p) => Elem::Prim(*p),
                TypeRef::Str { wide, bound } => Elem::Str {
                    wide: *wide,
                    bound: *bound,
                },
                TypeRef::Msg { pkg, name } => {
                    let target = resolve(&def.pkg, pkg.as_deref(), name);
                    Elem::Struct(self.compile_msg(&target, depth + 1)?)
                }
            };
            let one = match elem {
                Elem::Prim(p) => p.size(),
                Elem::Str { .. } => 4,
                Elem::Struct(i) => self.structs[i as usize].min_size,
            };
            let size = match f.array {
                ArrayKind::Single => one,
                ArrayKind::Fixed(n) => one.saturating_mul(n as usize),
                ArrayKind::Bounded(_) | ArrayKind::Unbounded => 4,
            };
            min_size = min_size.saturating_add(size);
            fields.push(FieldLayout {
                name: f.name.clone(),
                elem,
                array: f.array,
            });
        }
        self.visiting.pop();
        let i = self.structs.len() as u32;
        self.structs.push(StructLayout {
            name: full.into(),
            fields,
            min_size: min_size.max(1),
        });
        self.index.insert(full.into(), i);
        Ok(i)
    }
}

/// The full name a field's message type refers to, seen from package `here`.
fn resolve(here: &str, pkg: Option<&str>, name: &str) -> String {
    match pkg {
        Some(p) => format!("{p}/{name}"),
        None if name == "Header" => "std_msgs/Header".into(),
        None => format!("{here}/{name}"),
    }
}
