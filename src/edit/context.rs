//! Where in a mission the cursor is, read from the text around it with no parser: the text is
//! being typed and is rarely valid YAML. A key's parent is the nearest line above with a key to
//! its left; flow mappings (`navigate: { to: or_3 }`) are read on the cursor's line.

/// What may be written at the cursor.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Context {
    /// A top-level key of the mission file.
    MissionKey,
    /// A node's kind (or `name:` / `when:`).
    Node,
    /// An argument of this node kind (or a child node, for a decorator without arguments).
    ArgOf(String),
    /// A key of a parameter's declaration (`type`, `default`, `doc`).
    Declaration,
    /// A `$reference`.
    Reference,
    /// A value type's name (`type: ...`).
    TypeName,
    /// `on_halt`'s words.
    OnHalt,
    /// The value of argument `arg` of node `kind`; `arg: None` for the node's plain form
    /// (`navigate: or_3`).
    ValueOf {
        /// The node kind.
        kind: String,
        /// The argument, when it is not the plain form.
        arg: Option<String>,
    },
    /// Nothing to offer.
    Nothing,
}

fn is_word(c: char) -> bool {
    c.is_alphanumeric() || c == '_' || c == '-'
}

/// The text of the cursor's line before the cursor, and where the line starts.
fn prefix_of(text: &str, off: usize) -> (&str, usize) {
    let mut off = off.min(text.len());
    while !text.is_char_boundary(off) {
        off -= 1;
    }
    let start = text
        .get(..off)
        .and_then(|t| t.rfind('\n'))
        .map_or(0, |i| i + 1);
    (text.get(start..off).unwrap_or(""), start)
}

/// The key a line holds and its column (a list item's key is after its `- `).
fn key_of(line: &str) -> Option<(usize, &str)> {
    let indent = line.len() - line.trim_start().len();
    let mut rest = line.get(indent..)?;
    let mut col = indent;
    while let Some(r) = rest.strip_prefix("- ") {
        col += 2 + (r.len() - r.trim_start().len());
        rest = r.trim_start();
    }
    let end = rest.find(|c: char| !is_word(c))?;
    let key = rest.get(..end)?;
    (!key.is_empty() && rest.get(end..)?.starts_with(':')).then_some((col, key))
}

/// The keys above `line_start` that contain a key at column `col`: the parent first.
fn ancestors(text: &str, line_start: usize, col: usize) -> Vec<String> {
    let mut out = Vec::new();
    let mut limit = col;
    for line in text.get(..line_start).unwrap_or("").lines().rev() {
        let t = line.trim_start();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        if let Some((c, key)) = key_of(line)
            && c < limit
        {
            out.push(key.to_string());
            limit = c;
            if c == 0 {
                break;
            }
        }
    }
    out
}

/// The node kind of an unclosed flow mapping on the line (`navigate: { to: ` → `navigate`),
/// and the key the cursor's value belongs to in it.
fn flow_kind(before: &str) -> Option<String> {
    let mut depth = 0i32;
    for (i, c) in before.char_indices().rev() {
        match c {
            '}' => depth += 1,
            '{' if depth > 0 => depth -= 1,
            '{' => {
                let head = before.get(..i)?.trim_end().strip_suffix(':')?;
                let start = head
                    .char_indices()
                    .rev()
                    .find(|(_, c)| !is_word(*c))
                    .map_or(0, |(j, c)| j + c.len_utf8());
                return head.get(start..).map(str::to_string);
            }
            _ => {}
        }
    }
    None
}

/// What may be written at byte `off` of a YAML mission. `is_kind` tells node and action names.
pub fn context_at(text: &str, off: usize, is_kind: &dyn Fn(&str) -> bool) -> Context {
    let (prefix, line_start) = prefix_of(text, off);
    if prefix.trim_start().starts_with('#') {
        return Context::Nothing;
    }
    let partial_start = prefix
        .char_indices()
        .rev()
        .find(|(_, c)| !(is_word(*c) || *c == '$'))
        .map_or(0, |(i, c)| i + c.len_utf8());
    let partial = prefix.get(partial_start..).unwrap_or("");
    let before = prefix.get(..partial_start).unwrap_or("");
    if partial.starts_with('$') {
        return Context::Reference;
    }
    let bt = before.trim_end();
    let flow = flow_kind(before);
    if let Some(head) = bt.strip_suffix(':') {
        // A value.
        let key_start = head
            .char_indices()
            .rev()
            .find(|(_, c)| !is_word(*c))
            .map_or(0, |(j, c)| j + c.len_utf8());
        let key = head.get(key_start..).unwrap_or("");
        return match key {
            "type" => Context::TypeName,
            "on_halt" => Context::OnHalt,
            _ => match flow {
                Some(kind) if kind != key => Context::ValueOf {
                    kind,
                    arg: Some(key.to_string()),
                },
                _ if is_kind(key) => Context::ValueOf {
                    kind: key.to_string(),
                    arg: None,
                },
                _ => match ancestors(text, line_start, key_start).first() {
                    Some(parent) if is_kind(parent) => Context::ValueOf {
                        kind: parent.clone(),
                        arg: Some(key.to_string()),
                    },
                    _ => Context::Nothing,
                },
            },
        };
    }
    if let Some(kind) = flow
        && (bt.ends_with('{') || bt.ends_with(','))
    {
        return Context::ArgOf(kind);
    }
    let lead = bt.trim_start();
    if !(lead.is_empty() || lead.chars().all(|c| c == '-' || c == ' ')) {
        return Context::Nothing;
    }
    let col = before.chars().count();
    if col == 0 {
        return Context::MissionKey;
    }
    let up = ancestors(text, line_start, col);
    let list_item = lead.contains('-');
    match (
        up.first().map(String::as_str),
        up.get(1).map(String::as_str),
    ) {
        (Some("params" | "blackboard"), _) => Context::Nothing,
        (_, Some("params" | "blackboard")) => Context::Declaration,
        _ if list_item => Context::Node,
        (Some("tree" | "do"), _) => Context::Node,
        (Some(parent), _) if is_kind(parent) => Context::ArgOf(parent.to_string()),
        _ => Context::Nothing,
    }
}

/// The word at byte `off` (letters, digits, `_`, `-`, a leading `$`) and where it starts.
pub fn word_at(text: &str, off: usize) -> Option<(&str, usize)> {
    span_at(text, off, &|c| is_word(c) || c == '$')
}

/// The file name at byte `off` (anything but spaces, quotes and YAML punctuation).
pub fn file_word_at(text: &str, off: usize) -> Option<(&str, usize)> {
    span_at(text, off, &|c| {
        !c.is_whitespace() && !matches!(c, '{' | '}' | ',' | '"' | '\'' | '[' | ']') && c != ':'
    })
}

fn span_at<'t>(text: &'t str, off: usize, keep: &dyn Fn(char) -> bool) -> Option<(&'t str, usize)> {
    let mut off = off.min(text.len());
    while !text.is_char_boundary(off) {
        off -= 1;
    }
    let start = text
        .get(..off)?
        .char_indices()
        .rev()
        .find(|(_, c)| !keep(*c))
        .map_or(0, |(i, c)| i + c.len_utf8());
    let end = text
        .get(off..)?
        .char_indices()
        .find(|(_, c)| !keep(*c))
        .map_or(text.len(), |(i, _)| off + i);
    let w = text.get(start..end)?;
    (!w.is_empty()).then_some((w, start))
}

/// The byte offset where `name` is declared under `params:` or `blackboard:`.
pub fn declaration_of(text: &str, name: &str) -> Option<usize> {
    let mut in_decls = false;
    let mut pos = 0;
    for line in text.split_inclusive('\n') {
        let indent = line.len() - line.trim_start().len();
        let t = line.trim();
        if indent == 0 && !t.is_empty() && !t.starts_with('#') {
            in_decls = t.starts_with("params:") || t.starts_with("blackboard:");
        } else if in_decls
            && let Some(rest) = t.strip_prefix(name)
            && rest.trim_start().starts_with(':')
        {
            return Some(pos + indent);
        }
        pos += line.len();
    }
    None
}
