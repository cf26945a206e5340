//! The spanned document every errand file is read into: missions (YAML through serde-saphyr,
//! Rhai through the builder functions), the ward's `locations.yaml`, map_server YAML, template
//! libraries and scenarios. Everything after this point (node building, checks) works on
//! [`Value`]s, so every file gets the same kind of checks and diagnostics, each at its place.
//!
//! Architecture invariant: a leaf beside `diag`; it knows no file format's meaning.

use std::fmt;
use std::sync::Arc;

pub mod format;

use serde::de::{self, Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};
use serde_saphyr::Spanned;

use crate::diag::{Diagnostic, SourceFile, Span};

/// A document value with the place it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Value {
    /// What it is.
    pub kind: Kind,
    /// Where it is: the scalar's text, or the start of a collection.
    pub span: Span,
}

/// The shapes a document value takes.
#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    /// `~`, `null` or nothing at all.
    Null,
    /// `true` / `false`.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A float.
    Float(f64),
    /// A string (plain, quoted or block scalar).
    Str(String),
    /// A list.
    Seq(Vec<Value>),
    /// A mapping, in document order.
    Map(Vec<(Key, Value)>),
}

/// A mapping key with its place.
#[derive(Debug, Clone, PartialEq)]
pub struct Key {
    /// The key text.
    pub name: String,
    /// Where it is.
    pub span: Span,
}

impl Value {
    /// What a technician would call this kind of value, for "expected X, found Y" messages.
    pub fn describe(&self) -> &'static str {
        match self.kind {
            Kind::Null => "nothing",
            Kind::Bool(_) => "a boolean",
            Kind::Int(_) => "an integer",
            Kind::Float(_) => "a number",
            Kind::Str(_) => "a string",
            Kind::Seq(_) => "a list",
            Kind::Map(_) => "a mapping",
        }
    }

    /// The string, if this is one.
    pub fn as_str(&self) -> Option<&str> {
        match &self.kind {
            Kind::Str(s) => Some(s),
            _ => None,
        }
    }

    /// The entries, if this is a mapping.
    pub fn as_map(&self) -> Option<&[(Key, Value)]> {
        match &self.kind {
            Kind::Map(m) => Some(m),
            _ => None,
        }
    }

    /// The number, if this is an integer or a finite float.
    pub fn number(&self) -> Option<f64> {
        match self.kind {
            Kind::Int(i) => Some(i as f64),
            Kind::Float(x) if x.is_finite() => Some(x),
            _ => None,
        }
    }

    /// The value of a key, if this is a mapping that has it.
    pub fn get(&self, key: &str) -> Option<&Value> {
        self.as_map()?
            .iter()
            .find(|(k, _)| k.name == key)
            .map(|(_, v)| v)
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.kind {
            Kind::Null => f.write_str("~"),
            Kind::Bool(b) => write!(f, "{b}"),
            Kind::Int(i) => write!(f, "{i}"),
            Kind::Float(x) => write!(f, "{x}"),
            Kind::Str(s) => f.write_str(s),
            Kind::Seq(items) => {
                f.write_str("[")?;
                for (i, v) in items.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{v}")?;
                }
                f.write_str("]")
            }
            Kind::Map(entries) => {
                f.write_str("{")?;
                for (i, (k, v)) in entries.iter().enumerate() {
                    if i > 0 {
                        f.write_str(", ")?;
                    }
                    write!(f, "{}: {v}", k.name)?;
                }
                f.write_str("}")
            }
        }
    }
}

/// The deserialized form before spans are turned into byte ranges.
enum Raw {
    Null,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Seq(Vec<Spanned<Raw>>),
    Map(Vec<(Spanned<String>, Spanned<Raw>)>),
}

impl<'de> Deserialize<'de> for Raw {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(RawVisitor)
    }
}

struct RawVisitor;

impl<'de> Visitor<'de> for RawVisitor {
    type Value = Raw;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a YAML value")
    }
    fn visit_unit<E>(self) -> Result<Raw, E> {
        Ok(Raw::Null)
    }
    fn visit_none<E>(self) -> Result<Raw, E> {
        Ok(Raw::Null)
    }
    fn visit_some<D: Deserializer<'de>>(self, d: D) -> Result<Raw, D::Error> {
        Raw::deserialize(d)
    }
    fn visit_bool<E>(self, v: bool) -> Result<Raw, E> {
        Ok(Raw::Bool(v))
    }
    fn visit_i64<E>(self, v: i64) -> Result<Raw, E> {
        Ok(Raw::Int(v))
    }
    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Raw, E> {
        i64::try_from(v)
            .map(Raw::Int)
            .map_err(|_| E::custom(format!("integer {v} is too large")))
    }
    fn visit_i128<E: de::Error>(self, v: i128) -> Result<Raw, E> {
        i64::try_from(v)
            .map(Raw::Int)
            .map_err(|_| E::custom(format!("integer {v} is too large")))
    }
    fn visit_u128<E: de::Error>(self, v: u128) -> Result<Raw, E> {
        i64::try_from(v)
            .map(Raw::Int)
            .map_err(|_| E::custom(format!("integer {v} is too large")))
    }
    fn visit_f64<E>(self, v: f64) -> Result<Raw, E> {
        Ok(Raw::Float(v))
    }
    fn visit_str<E>(self, v: &str) -> Result<Raw, E> {
        Ok(Raw::Str(v.to_owned()))
    }
    fn visit_string<E>(self, v: String) -> Result<Raw, E> {
        Ok(Raw::Str(v))
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<Raw, A::Error> {
        let mut out = Vec::new();
        while let Some(x) = a.next_element::<Spanned<Raw>>()? {
            out.push(x);
        }
        Ok(Raw::Seq(out))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Raw, A::Error> {
        let mut out = Vec::new();
        while let Some(k) = a.next_key::<Spanned<String>>()? {
            let v = a.next_value::<Spanned<Raw>>()?;
            out.push((k, v));
        }
        Ok(Raw::Map(out))
    }
}

fn span_of(loc: &serde_saphyr::Location, text: &str) -> Span {
    let s = loc.span();
    match (s.byte_offset(), s.byte_len()) {
        (Some(o), Some(l)) => Span::new(o as usize, l as usize),
        (Some(o), None) => Span::new(o as usize, 0),
        _ => {
            let off = crate::diag::offset_of(text, loc.line() as usize, loc.column() as usize);
            Span::new(off, 0)
        }
    }
}

fn convert(raw: Spanned<Raw>, text: &str) -> Value {
    let span = span_of(&raw.referenced, text);
    let kind = match raw.value {
        Raw::Null => Kind::Null,
        Raw::Bool(b) => Kind::Bool(b),
        Raw::Int(i) => Kind::Int(i),
        Raw::Float(x) => Kind::Float(x),
        Raw::Str(s) => Kind::Str(s),
        Raw::Seq(items) => Kind::Seq(items.into_iter().map(|v| convert(v, text)).collect()),
        Raw::Map(entries) => Kind::Map(
            entries
                .into_iter()
                .map(|(k, v)| {
                    let key = Key {
                        span: span_of(&k.referenced, text),
                        name: k.value,
                    };
                    (key, convert(v, text))
                })
                .collect(),
        ),
    };
    Value { kind, span }
}

/// Reports every key of `entries` that is not one of `known` (`code` names the diagnostic;
/// `what` the mapping, as in "unknown key `x` in the robot"), with the likeliest meant key, or
/// the keys it has. Every file format errand reads says it this one way.
pub fn unknown_keys(
    code: &'static str,
    file: &Arc<SourceFile>,
    entries: &[(Key, Value)],
    known: &[&str],
    what: &str,
    d: &mut Vec<Diagnostic>,
) {
    for (k, _) in entries {
        if !known.contains(&k.name.as_str()) {
            let mut diag = Diagnostic::at(
                code,
                file,
                k.span,
                format!("unknown key `{}` in {what}", k.name),
                "unknown key",
            );
            diag = match crate::diag::did_you_mean(&k.name, known.iter().copied()) {
                Some(s) => diag.with_help(format!("did you mean `{s}`?")),
                None => diag.with_help(format!("{what} has: {}", known.join(", "))),
            };
            d.push(diag);
        }
    }
}

/// The deepest nesting a YAML file may have.
const MAX_DEPTH: usize = 200;

/// The most values (scalars, lists, mappings) one YAML file may hold: 250,000, or
/// `ERRAND_MAX_YAML_NODES`.
pub fn max_yaml_nodes() -> usize {
    usize::try_from(crate::diag::env_limit("ERRAND_MAX_YAML_NODES", 250_000)).unwrap_or(usize::MAX)
}

/// serde-saphyr's words for a file beyond a limit or with more than one document, said for a
/// technician: the limit, and what to do.
fn plain_words(message: &str) -> Option<(String, &'static str)> {
    if message.contains("multiple YAML documents") {
        return Some((
            "the file holds more than one YAML document (a `---` line between them)".into(),
            "a file is one document: remove the `---` and what follows, or put it in a file of its own",
        ));
    }
    let breach = message.split("budget breached: ").nth(1)?;
    let kind = breach.split([' ', '{']).next().unwrap_or("");
    Some(match kind {
        "Depth" => (
            format!("the file nests deeper than {MAX_DEPTH} levels"),
            "nest less: move a deep branch into a file of its own (`subtree:`)",
        ),
        "Nodes" | "Events" => (
            format!(
                "the file holds more than {} YAML values, the most errand reads",
                max_yaml_nodes()
            ),
            "is it the right file? set ERRAND_MAX_YAML_NODES to read larger ones",
        ),
        "Aliases" | "Anchors" => (
            "the file uses more YAML anchors or aliases (`&x`, `*x`) than errand allows".into(),
            "write the values out instead of repeating them through aliases",
        ),
        _ => (
            format!("the file is beyond what errand reads ({kind})"),
            "is it the right file?",
        ),
    })
}

/// Parses a YAML document into a spanned [`Value`]; syntax errors (tabs, duplicate keys, unclosed
/// quotes, bad indentation the parser can see) become one diagnostic at their place.
pub fn parse_yaml(file: &Arc<SourceFile>) -> Result<Value, Diagnostic> {
    let text = file.text();
    let nodes = max_yaml_nodes();
    let options = serde_saphyr::options! {
        budget: serde_saphyr::budget! {
            max_depth: MAX_DEPTH,
            max_nodes: nodes,
            max_events: nodes.saturating_mul(4),
        },
    };
    match serde_saphyr::from_str_with_options::<Spanned<Raw>>(text, options) {
        Ok(raw) => Ok(convert(raw, text)),
        Err(e) => Err(yaml_error(file, &e)),
    }
}

fn yaml_error(file: &Arc<SourceFile>, e: &serde_saphyr::Error) -> Diagnostic {
    let inner = e.without_snippet();
    let mut message = inner.to_string();
    // serde-saphyr prefixes "line L column C: " (and sometimes "error: "); the place is in the label.
    if let Some(rest) = message.strip_prefix("error: ") {
        message = rest.to_string();
    }
    if let Some(i) = message.find(": ").filter(|_| message.starts_with("line ")) {
        message = message[i + 2..].to_string();
    }
    let mut message = message
        .lines()
        .next()
        .unwrap_or("invalid YAML")
        .trim()
        .to_string();
    for tail in [", set DuplicateKeyPolicy", " at line "] {
        if let Some(i) = message.find(tail) {
            message.truncate(i);
        }
    }
    let span = inner
        .location()
        .map(|l| span_of(&l, file.text()))
        .unwrap_or_default();
    let span = Span::new(span.start, span.len.max(1));
    if let Some((words, help)) = plain_words(&message) {
        return Diagnostic::at("yaml::limit", file, span, words, "here").with_help(help);
    }
    let help = if message.contains("tab") {
        "YAML indents with spaces only: replace the tab with spaces"
    } else if message.contains("duplicate") {
        "each key may appear once in a mapping: remove or rename one of them"
    } else {
        "check the indentation and quoting around this place"
    };
    Diagnostic::at(
        "yaml::syntax",
        file,
        span,
        format!("invalid YAML: {message}"),
        "here",
    )
    .with_help(help)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_point_at_scalars_and_keys() {
        let f = SourceFile::new("t.yaml", "a:\n  b: [1, two]\n");
        let v = parse_yaml(&f).unwrap();
        let b = v.get("a").unwrap().get("b").unwrap();
        let Kind::Seq(items) = &b.kind else { panic!() };
        assert_eq!(f.line_col(items[1].span.start), (2, 10));
        assert_eq!(items[1].as_str(), Some("two"));
        let (k, _) = &v.get("a").unwrap().as_map().unwrap()[0];
        assert_eq!(f.line_col(k.span.start), (2, 3));
    }

    #[test]
    fn syntax_errors_have_places() {
        let f = SourceFile::new("t.yaml", "a: 1\na: 2\n");
        let d = parse_yaml(&f).unwrap_err();
        assert_eq!(d.line_col(), Some((2, 1)));
        assert!(d.message.contains("duplicate"), "{}", d.message);
    }
}
