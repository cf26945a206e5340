//! The shape of a YAML file format, declared once: each mapping's keys, whether each is required,
//! what its value is (with its range and unit) and one line of what it means. The loaders check a
//! document against these declarations in one pass ([`Section::check`]: unknown and missing
//! keys, types, ranges, choices, every problem at its span) and keep only the checks that span
//! several fields; `errand schema` turns the same declarations into JSON Schemas for editors
//! ([`schema`]), and `docs/files.md` must describe every key (a test reads them), so the three
//! cannot disagree.

use std::sync::Arc;

use serde_json::{Value as Json, json};

use super::{Kind, Value, unknown_keys};
use crate::diag::{Diagnostic, SourceFile, did_you_mean};

/// What a key's value is.
#[derive(Debug, Clone, Copy)]
pub enum Shape {
    /// Any text.
    Text,
    /// A code's text: text, or a whole number standing for its digits.
    Code,
    /// A number.
    Number,
    /// A number above 0.
    Positive,
    /// A number from 0 to 1.
    Fraction,
    /// A whole number.
    Int,
    /// `0` or `1` (or `false`, `true`).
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
    /// A list of numbers, however many.
    NumberList,
    /// A mapping with the keys of this section.
    Map(&'static Section),
    /// A list of mappings with the keys of this section.
    ListOf(&'static Section),
    /// Names, each mapped to a mapping with the keys of this section.
    NamedMaps(&'static Section),
    /// Names, each mapped to a list of mappings with the keys of this section.
    NamedLists(&'static Section),
}

/// The numbers a value may take: each end, if it has one, with whether it is allowed itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// The least, and whether it is allowed.
    pub min: Option<(f64, bool)>,
    /// The most, and whether it is allowed.
    pub max: Option<(f64, bool)>,
}

impl Bounds {
    /// Whether `x` lies within.
    pub fn contains(&self, x: f64) -> bool {
        let lo = self
            .min
            .is_none_or(|(m, incl)| if incl { x >= m } else { x > m });
        let hi = self
            .max
            .is_none_or(|(m, incl)| if incl { x <= m } else { x < m });
        x.is_finite() && lo && hi
    }

    /// In words: `from 0 to 1`, `above 0 and at most 4`, `within ±0.05`.
    pub fn words(&self) -> String {
        match (self.min, self.max) {
            (Some((a, true)), Some((b, true))) if a == -b => format!("within ±{b}"),
            (Some((a, true)), Some((b, true))) => format!("from {a} to {b}"),
            (Some((a, ai)), Some((b, bi))) => format!(
                "{} {a} and {} {b}",
                if ai { "at least" } else { "above" },
                if bi { "at most" } else { "below" }
            ),
            (Some((a, true)), None) => format!("at least {a}"),
            (Some((a, false)), None) => format!("above {a}"),
            (None, Some((b, true))) => format!("at most {b}"),
            (None, Some((b, false))) => format!("below {b}"),
            (None, None) => "a number".into(),
        }
    }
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
    /// The numbers it may hold (each of them, for a list of numbers), narrower than its shape's.
    pub bounds: Option<Bounds>,
    /// Its numbers' unit, for messages (`m`, `s`, `°`).
    pub unit: Option<&'static str>,
    /// The help a problem with it gets (default: what it means).
    pub help: Option<&'static str>,
}

impl Field {
    /// A key the mapping must have.
    pub const fn required(key: &'static str, shape: Shape, doc: &'static str) -> Field {
        Field {
            key,
            required: true,
            shape,
            doc,
            bounds: None,
            unit: None,
            help: None,
        }
    }

    /// A key the mapping may have.
    pub const fn optional(key: &'static str, shape: Shape, doc: &'static str) -> Field {
        Field {
            key,
            required: false,
            shape,
            doc,
            bounds: None,
            unit: None,
            help: None,
        }
    }

    /// An optional number from 0 to 1 (a noise level, a share).
    pub const fn share(key: &'static str, doc: &'static str) -> Field {
        Field::optional(key, Shape::Number, doc).within(0.0, 1.0)
    }

    /// An optional value drawn per run from 0 to 1: a number, or `[low, high]`.
    pub const fn drawn_share(key: &'static str, doc: &'static str) -> Field {
        Field::optional(key, Shape::Range, doc).within(0.0, 1.0)
    }

    /// Its numbers lie from `lo` to `hi`, both allowed.
    pub const fn within(mut self, lo: f64, hi: f64) -> Field {
        self.bounds = Some(Bounds {
            min: Some((lo, true)),
            max: Some((hi, true)),
        });
        self
    }

    /// Its numbers lie above `lo` (not allowed) and at most `hi` (allowed, or not).
    pub const fn above(mut self, lo: f64, hi: Option<(f64, bool)>) -> Field {
        self.bounds = Some(Bounds {
            min: Some((lo, false)),
            max: hi,
        });
        self
    }

    /// Its numbers are at least `lo`.
    pub const fn at_least(mut self, lo: f64) -> Field {
        self.bounds = Some(Bounds {
            min: Some((lo, true)),
            max: None,
        });
        self
    }

    /// The help a problem with it gets.
    pub const fn help(mut self, help: &'static str) -> Field {
        self.help = Some(help);
        self
    }

    /// Its numbers' unit.
    pub const fn unit(mut self, unit: &'static str) -> Field {
        self.unit = Some(unit);
        self
    }

    /// The numbers it may hold: its own bounds, else its shape's.
    pub fn effective_bounds(&self) -> Option<Bounds> {
        self.bounds.or(match self.shape {
            Shape::Positive => Some(Bounds {
                min: Some((0.0, false)),
                max: None,
            }),
            Shape::Fraction => Some(Bounds {
                min: Some((0.0, true)),
                max: Some((1.0, true)),
            }),
            _ => None,
        })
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
    /// What a plain string stands for where one of these mappings is expected, if one may be
    /// written instead (a tray instrument's `scissors-mayo:back`).
    pub text_form: Option<&'static str>,
    /// Keys it does not declare are allowed, unless they look like a typo of one it does (a ROS
    /// map file: map_server ignores keys it does not know).
    pub typos_only: bool,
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

/// Where a check is, for its messages: the section's code and file.
struct Checker<'a> {
    code: &'static str,
    file: &'a Arc<SourceFile>,
    out: Vec<Diagnostic>,
}

impl Section {
    /// Checks `doc` against this section and every section nested in it, in one pass: keys
    /// unknown or missing, values of the wrong kind, numbers out of range, words not among the
    /// choices, and `exactly_one_of`. Every problem is reported at its span under `code`;
    /// `what` names the mapping in messages (`the scenario`).
    pub fn check(
        &'static self,
        code: &'static str,
        file: &Arc<SourceFile>,
        doc: &Value,
        what: &str,
    ) -> Vec<Diagnostic> {
        let mut c = Checker {
            code,
            file,
            out: Vec::new(),
        };
        c.mapping(self, doc, what);
        c.out
    }
}

impl Checker<'_> {
    fn at(&mut self, span: crate::diag::Span, msg: String, label: &str) {
        self.out
            .push(Diagnostic::at(self.code, self.file, span, msg, label));
    }

    fn help(&mut self, help: String) {
        if let Some(d) = self.out.pop() {
            self.out.push(d.with_help(help));
        }
    }

    fn mapping(&mut self, s: &'static Section, v: &Value, what: &str) {
        let Some(entries) = v.as_map() else {
            if s.text_form.is_some() && v.as_str().is_some() {
                return;
            }
            let keys: Vec<String> = s
                .fields
                .iter()
                .filter(|f| f.required)
                .map(|f| format!("`{}`", f.key))
                .collect();
            self.at(
                v.span,
                format!("{what} is a mapping, found {}", v.describe()),
                &if keys.is_empty() {
                    "expected a mapping".to_string()
                } else {
                    format!("expected a mapping with {}", keys.join(", "))
                },
            );
            return;
        };
        if s.typos_only {
            for (k, _) in entries {
                if !s.keys().contains(&k.name.as_str())
                    && let Some(near) = did_you_mean(&k.name, s.keys())
                {
                    self.at(
                        k.span,
                        format!("unknown key `{}` in {what}", k.name),
                        "unknown key",
                    );
                    self.help(format!("did you mean `{near}`?"));
                }
            }
        } else {
            unknown_keys(
                self.code,
                self.file,
                entries,
                &s.keys(),
                what,
                &mut self.out,
            );
        }
        for f in s.fields {
            match v.get(f.key) {
                Some(x) => self.value(f, x, what),
                None if f.required => {
                    self.at(
                        v.span,
                        format!("{what} has no `{}`", f.key),
                        "missing a key",
                    );
                    self.help(format!("add `{}:`: {}", f.key, f.doc));
                }
                None => {}
            }
        }
        if !s.exactly_one_of.is_empty() {
            let given = s
                .exactly_one_of
                .iter()
                .filter(|k| v.get(k).is_some())
                .count();
            if given != 1 {
                let keys: Vec<String> = s.exactly_one_of.iter().map(|k| format!("`{k}`")).collect();
                self.at(
                    v.span,
                    format!("{what} needs exactly one of {}", keys.join(" or ")),
                    if given == 0 {
                        "which one?"
                    } else {
                        "more than one"
                    },
                );
            }
        }
    }

    /// A number of `f`'s, in range.
    fn number(&mut self, f: &Field, v: &Value, what: &str, whole: bool) -> bool {
        let ok_kind = if whole {
            matches!(v.kind, Kind::Int(_))
        } else {
            v.number().is_some()
        };
        if !ok_kind {
            self.at(
                v.span,
                format!(
                    "`{}` in {what} is {}, found {v}",
                    f.key,
                    if whole { "a whole number" } else { "a number" }
                ),
                "not a number",
            );
            return false;
        }
        if let (Some(b), Some(x)) = (f.effective_bounds(), v.number())
            && !b.contains(x)
        {
            let unit = f.unit.map(|u| format!(" {u}")).unwrap_or_default();
            self.at(
                v.span,
                format!(
                    "`{}` in {what} must be {}{unit}, found {v}",
                    f.key,
                    b.words()
                ),
                "out of range",
            );
            self.field_help(f);
            return false;
        }
        true
    }

    /// Exactly `n` numbers, each in `f`'s range.
    fn numbers(&mut self, f: &Field, v: &Value, what: &str, n: usize, shown: &str) {
        match &v.kind {
            Kind::Seq(items) if items.len() == n && items.iter().all(|i| i.number().is_some()) => {
                for i in items {
                    if !self.number(f, i, what, false) {
                        break;
                    }
                }
            }
            _ => {
                self.at(
                    v.span,
                    format!("`{}` in {what} is {shown}, found {v}", f.key),
                    &format!("not {shown}"),
                );
                self.field_help(f);
            }
        }
    }

    fn field_help(&mut self, f: &Field) {
        self.help(match f.help {
            Some(h) => h.to_string(),
            None => format!("`{}`: {}", f.key, f.doc),
        });
    }

    fn value(&mut self, f: &Field, v: &Value, what: &str) {
        let kind_is =
            |want: &str| format!("`{}` in {what} is {want}, found {}", f.key, v.describe());
        match f.shape {
            Shape::Text => {
                if v.as_str().is_none() {
                    self.at(v.span, kind_is("text"), "expected text");
                }
            }
            Shape::Code => {
                if !matches!(&v.kind, Kind::Str(s) if !s.is_empty())
                    && !matches!(v.kind, Kind::Int(_))
                {
                    self.at(v.span, kind_is("a code's text"), "expected text");
                }
            }
            Shape::Number | Shape::Positive | Shape::Fraction => {
                self.number(f, v, what, false);
            }
            Shape::Int => {
                self.number(f, v, what, true);
            }
            Shape::ZeroOrOne => {
                if !matches!(v.kind, Kind::Int(0 | 1) | Kind::Bool(_)) {
                    self.at(
                        v.span,
                        format!("`{}` in {what} is 0 or 1, found {v}", f.key),
                        "not 0 or 1",
                    );
                }
            }
            Shape::Numbers(n) => {
                // The doc's own form (`[x, y, radius], metres`) says best what the numbers are.
                let shown = match f.doc.strip_prefix('[').and_then(|d| d.split_once(']')) {
                    Some((inner, _)) => format!("[{inner}]"),
                    None if n == 2 => "[x, y]".to_string(),
                    None => format!("a list of {n} numbers"),
                };
                self.numbers(f, v, what, n, &shown);
            }
            Shape::Pose => self.numbers(f, v, what, 3, "[x, y, theta]"),
            Shape::PoseOrName => {
                if v.as_str().is_none() {
                    self.numbers(f, v, what, 3, "a location's name or [x, y, theta]");
                }
            }
            Shape::Range => match &v.kind {
                Kind::Seq(_) => {
                    if self.numbers_ok(v, 2) {
                        self.numbers(f, v, what, 2, "[low, high]");
                    } else {
                        self.numbers(f, v, what, 2, "a number or [low, high]");
                    }
                }
                _ => {
                    self.number(f, v, what, false);
                }
            },
            Shape::Points(n) => {
                let ok = matches!(&v.kind, Kind::Seq(items) if items.len() == n
                    && items.iter().all(|p| self.numbers_ok(p, 2)));
                if !ok {
                    self.at(
                        v.span,
                        format!(
                            "`{}` in {what} is {} [x, y] points, found {v}",
                            f.key,
                            match n {
                                2 => "two".to_string(),
                                3 => "three".to_string(),
                                4 => "four".to_string(),
                                _ => n.to_string(),
                            }
                        ),
                        "not the points",
                    );
                }
            }
            Shape::Choice(words) => match v.as_str() {
                Some(w) if words.contains(&w) => {}
                _ => {
                    let one_of = match words {
                        [w] => format!("`{w}`"),
                        _ => format!("one of {}", words.join(", ")),
                    };
                    self.at(
                        v.span,
                        format!("`{}` in {what} is {one_of}, not `{v}`", f.key),
                        &format!("not a {}", f.key),
                    );
                    match v
                        .as_str()
                        .and_then(|w| did_you_mean(w, words.iter().copied()))
                    {
                        Some(s) => self.help(format!("did you mean `{s}`?")),
                        None if f.help.is_some() => self.field_help(f),
                        None => self.help(format!("{}: {}", f.key, words.join(", "))),
                    }
                }
            },
            Shape::Words => {
                let ok = matches!(&v.kind, Kind::Seq(items) if items.iter().all(|i| i.as_str().is_some()));
                if !ok {
                    self.at(
                        v.span,
                        kind_is("a list of words"),
                        "expected a list of words",
                    );
                }
            }
            Shape::NumberList => match &v.kind {
                Kind::Seq(items) => {
                    if let Some(bad) = items.iter().find(|i| i.number().is_none()) {
                        self.at(
                            bad.span,
                            format!("`{}` in {what} is a list of numbers, found {bad}", f.key),
                            "not a number",
                        );
                    }
                }
                _ => self.at(v.span, kind_is("a list of numbers"), "expected a list"),
            },
            Shape::Map(s) => self.mapping(s, v, &format!("`{}`", f.key)),
            Shape::ListOf(s) => match &v.kind {
                Kind::Seq(items) => {
                    for (i, item) in items.iter().enumerate() {
                        self.mapping(s, item, &format!("{} {}", s.name, i + 1));
                    }
                }
                _ => {
                    self.at(v.span, kind_is("a list"), "expected a list");
                }
            },
            Shape::NamedMaps(s) => match v.as_map() {
                Some(entries) => {
                    for (k, item) in entries {
                        self.mapping(s, item, &format!("{} `{}`", s.name, k.name));
                    }
                }
                None => {
                    self.at(v.span, kind_is("a mapping of names"), "expected a mapping");
                }
            },
            Shape::NamedLists(s) => match v.as_map() {
                Some(entries) => {
                    for (k, list) in entries {
                        match &list.kind {
                            Kind::Seq(items) => {
                                for (i, item) in items.iter().enumerate() {
                                    self.mapping(
                                        s,
                                        item,
                                        &format!("{} {} of `{}`", s.name, i + 1, k.name),
                                    );
                                }
                            }
                            _ => {
                                self.at(
                                    list.span,
                                    format!(
                                        "`{}` in `{}` is a list, found {}",
                                        k.name,
                                        f.key,
                                        list.describe()
                                    ),
                                    "expected a list",
                                );
                            }
                        }
                    }
                }
                None => {
                    self.at(v.span, kind_is("a mapping of names"), "expected a mapping");
                }
            },
        }
    }

    fn numbers_ok(&self, v: &Value, n: usize) -> bool {
        matches!(&v.kind, Kind::Seq(items) if items.len() == n && items.iter().all(|i| i.number().is_some()))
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
    // A mapping, or the plain string that may stand for one.
    let item = |s: &Section| match s.text_form {
        Some(doc) => json!({"anyOf": [{"type": "string", "description": doc}, def(s)]}),
        None => def(s),
    };
    match shape {
        Shape::Text => json!({"type": "string"}),
        Shape::Code => json!({"anyOf": [{"type": "string", "minLength": 1}, {"type": "integer"}]}),
        Shape::Number => json!({"type": "number"}),
        Shape::Positive => json!({"type": "number", "exclusiveMinimum": 0}),
        Shape::Fraction => json!({"type": "number", "minimum": 0, "maximum": 1}),
        Shape::Int => json!({"type": "integer"}),
        Shape::ZeroOrOne => json!({"enum": [0, 1, false, true]}),
        Shape::Numbers(n) => numbers(n),
        Shape::Range => json!({"anyOf": [{"type": "number"}, numbers(2)]}),
        Shape::Pose => numbers(3),
        Shape::PoseOrName => json!({"anyOf": [{"type": "string"}, numbers(3)]}),
        Shape::Points(n) => json!({
            "type": "array", "items": numbers(2), "minItems": n, "maxItems": n,
        }),
        Shape::Choice(words) => json!({"enum": words}),
        Shape::Words => json!({"type": "array", "items": {"type": "string"}}),
        Shape::NumberList => json!({"type": "array", "items": {"type": "number"}}),
        Shape::Map(s) => def(s),
        Shape::ListOf(s) => json!({"type": "array", "items": item(s)}),
        Shape::NamedMaps(s) => json!({"type": "object", "additionalProperties": item(s)}),
        Shape::NamedLists(s) => json!({
            "type": "object",
            "additionalProperties": {"type": "array", "items": item(s)},
        }),
    }
}

/// The JSON Schema keywords of a range.
fn bounds_schema(b: Bounds) -> serde_json::Map<String, Json> {
    let mut m = serde_json::Map::new();
    if let Some((x, incl)) = b.min {
        m.insert(
            if incl { "minimum" } else { "exclusiveMinimum" }.into(),
            json!(x),
        );
    }
    if let Some((x, incl)) = b.max {
        m.insert(
            if incl { "maximum" } else { "exclusiveMaximum" }.into(),
            json!(x),
        );
    }
    m
}

/// A field's schema: its shape's, with its own range on each of its numbers.
fn field_schema(f: &Field) -> Json {
    let mut p = shape_schema(f.shape);
    if let Some(b) = f.bounds {
        let range = bounds_schema(b);
        match f.shape {
            Shape::Numbers(_) | Shape::Pose => {
                if let Some(items) = p.get_mut("items").and_then(Json::as_object_mut) {
                    items.extend(range);
                }
            }
            Shape::Range => {
                if let Some(alts) = p.get_mut("anyOf").and_then(Json::as_array_mut) {
                    for alt in alts {
                        let target = match alt.get_mut("items") {
                            Some(items) => items,
                            None => alt,
                        };
                        if let Some(m) = target.as_object_mut() {
                            m.extend(range.clone());
                        }
                    }
                }
            }
            Shape::Number | Shape::Positive | Shape::Fraction | Shape::Int => {
                if let Some(m) = p.as_object_mut() {
                    m.remove("exclusiveMinimum");
                    m.remove("minimum");
                    m.remove("maximum");
                    m.extend(range);
                }
            }
            _ => {}
        }
    }
    p
}

/// The JSON Schema of one section's mappings.
fn section_schema(s: &Section) -> Json {
    let mut props = serde_json::Map::new();
    for f in s.fields {
        let mut p = field_schema(f);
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
