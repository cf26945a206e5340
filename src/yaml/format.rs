//! The shape of a YAML file format, declared once: each mapping's keys, whether each is required,
//! what its value is and one line of what it means. The loaders check keys against these
//! declarations (`unknown_keys` with [`Section::keys`]), `errand schema` turns them into JSON
//! Schemas for editors ([`schema`]), and `docs/files.md` must describe every key (a test reads
//! them).

use serde_json::{Value as Json, json};

/// What a key's value is.
#[derive(Debug, Clone, Copy)]
pub enum Shape {
    /// Any text.
    Text,
    /// A number.
    Number,
    /// A number above 0.
    Positive,
    /// A number from 0 to 1.
    Fraction,
    /// A whole number.
    Int,
    /// `0` or `1`.
    ZeroOrOne,
    /// Exactly this many numbers: `[x, y]`, `[x, y, r]`.
    Numbers(usize),
    /// A number, or `[low, high]`: a range a value is drawn from.
    Range,
    /// `[x, y, theta]`: metres and radians.
    Pose,
    /// A location's name or a pose.
    PoseOrName,
    /// Exactly this many `[x, y]` points.
    Points(usize),
    /// One of these words.
    Choice(&'static [&'static str]),
    /// A list of words.
    Words,
    /// A mapping with the keys of this section.
    Map(&'static Section),
    /// A list of mappings with the keys of this section.
    ListOf(&'static Section),
    /// Names, each mapped to a mapping with the keys of this section.
    NamedMaps(&'static Section),
    /// Names, each mapped to a list of mappings with the keys of this section.
    NamedLists(&'static Section),
}

/// One key of a mapping.
#[derive(Debug, Clone, Copy)]
pub struct Field {
    /// The key.
    pub key: &'static str,
    /// Whether the mapping must have it.
    pub required: bool,
    /// What its value is.
    pub shape: Shape,
    /// What it means, in one line.
    pub doc: &'static str,
}

impl Field {
    /// A key the mapping must have.
    pub const fn required(key: &'static str, shape: Shape, doc: &'static str) -> Field {
        Field {
            key,
            required: true,
            shape,
            doc,
        }
    }

    /// A key the mapping may have.
    pub const fn optional(key: &'static str, shape: Shape, doc: &'static str) -> Field {
        Field {
            key,
            required: false,
            shape,
            doc,
        }
    }
}

/// A kind of mapping in a file: the file itself, `robot:`, a location, a side.
#[derive(Debug)]
pub struct Section {
    /// Its name in schemas and messages (`location`, `the robot`).
    pub name: &'static str,
    /// What it is, in one line.
    pub doc: &'static str,
    /// Its keys.
    pub fields: &'static [Field],
    /// Keys of which exactly one must be given (an obstacle's `circle` or `rect`).
    pub exactly_one_of: &'static [&'static str],
}

impl Section {
    /// Its keys, in declaration order: what `unknown_keys` accepts.
    pub fn keys(&self) -> Vec<&'static str> {
        self.fields.iter().map(|f| f.key).collect()
    }

    /// This section and every section nested in it, each once, outermost first.
    pub fn all(&'static self) -> Vec<&'static Section> {
        let mut out: Vec<&'static Section> = vec![self];
        let mut i = 0;
        while let Some(s) = out.get(i).copied() {
            for f in s.fields {
                if let Some(inner) = f.shape.section()
                    && !out.iter().any(|o| std::ptr::eq(*o, inner))
                {
                    out.push(inner);
                }
            }
            i += 1;
        }
        out
    }
}

impl Shape {
    /// The section of mappings this shape holds, if it holds mappings.
    pub fn section(self) -> Option<&'static Section> {
        match self {
            Shape::Map(s) | Shape::ListOf(s) | Shape::NamedMaps(s) | Shape::NamedLists(s) => {
                Some(s)
            }
            _ => None,
        }
    }
}

/// The `$defs` name of a section.
fn def_name(s: &Section) -> String {
    s.name
        .trim_start_matches("the ")
        .replace(|c: char| !c.is_ascii_alphanumeric(), "_")
}

fn numbers(n: usize) -> Json {
    json!({"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n})
}

/// The JSON Schema of a value of this shape.
fn shape_schema(shape: Shape) -> Json {
    let def = |s: &Section| json!({"$ref": format!("#/$defs/{}", def_name(s))});
    match shape {
        Shape::Text => json!({"type": "string"}),
        Shape::Number => json!({"type": "number"}),
        Shape::Positive => json!({"type": "number", "exclusiveMinimum": 0}),
        Shape::Fraction => json!({"type": "number", "minimum": 0, "maximum": 1}),
        Shape::Int => json!({"type": "integer"}),
        Shape::ZeroOrOne => json!({"enum": [0, 1]}),
        Shape::Numbers(n) => numbers(n),
        Shape::Range => json!({"anyOf": [{"type": "number"}, numbers(2)]}),
        Shape::Pose => numbers(3),
        Shape::PoseOrName => json!({"anyOf": [{"type": "string"}, numbers(3)]}),
        Shape::Points(n) => json!({
            "type": "array", "items": numbers(2), "minItems": n, "maxItems": n,
        }),
        Shape::Choice(words) => json!({"enum": words}),
        Shape::Words => json!({"type": "array", "items": {"type": "string"}}),
        Shape::Map(s) => def(s),
        Shape::ListOf(s) => json!({"type": "array", "items": def(s)}),
        Shape::NamedMaps(s) => json!({"type": "object", "additionalProperties": def(s)}),
        Shape::NamedLists(s) => json!({
            "type": "object",
            "additionalProperties": {"type": "array", "items": def(s)},
        }),
    }
}

/// The JSON Schema of one section's mappings.
fn section_schema(s: &Section) -> Json {
    let mut props = serde_json::Map::new();
    for f in s.fields {
        let mut p = shape_schema(f.shape);
        if let Some(m) = p.as_object_mut() {
            m.insert("description".into(), f.doc.into());
        }
        props.insert(f.key.into(), p);
    }
    let required: Vec<&str> = s
        .fields
        .iter()
        .filter(|f| f.required)
        .map(|f| f.key)
        .collect();
    let mut out = json!({
        "type": "object",
        "description": s.doc,
        "properties": props,
        "required": required,
        "additionalProperties": false,
    });
    if !s.exactly_one_of.is_empty()
        && let Some(m) = out.as_object_mut()
    {
        let one: Vec<Json> = s
            .exactly_one_of
            .iter()
            .map(|k| json!({"required": [k]}))
            .collect();
        m.insert("oneOf".into(), one.into());
    }
    out
}

/// The JSON Schema (draft 2020-12) of a file whose top-level mapping is `root`.
pub fn schema(root: &'static Section, id: &str, title: &str) -> Json {
    let mut defs = serde_json::Map::new();
    for s in root.all().into_iter().skip(1) {
        defs.insert(def_name(s), section_schema(s));
    }
    let mut doc = json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": id,
        "title": title,
    });
    if let (Some(m), Json::Object(body)) = (doc.as_object_mut(), section_schema(root)) {
        m.extend(body);
        m.insert("$defs".into(), defs.into());
    }
    doc
}
