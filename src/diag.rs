//! Diagnostics: problems in a file a technician wrote, with the place they are at.
//!
//! Every loader in errand reports problems as [`Diagnostic`] values that carry their source file and
//! byte span. They become miette reports only at the edge (the CLI), so library code never prints.
//! A diagnostic without a file (a bad `--param`, say) is still a diagnostic, just without a snippet.

use std::fmt;
use std::path::Path;
use std::sync::Arc;

use miette::{LabeledSpan, NamedSource, SourceCode};

/// A source file as it was read, shared by every diagnostic and node that points into it.
#[derive(Debug)]
pub struct SourceFile {
    name: String,
    text: String,
    /// What reports show: the text with control characters (a terminal escape, a bell) as `?`,
    /// byte for byte, so a crafted file cannot drive the terminal it is reported on.
    named: NamedSource<String>,
}

impl SourceFile {
    /// A file with its display name (the path as the user gave it) and its text.
    ///
    /// A lone carriage return (an old Mac line end) counts as a line end, as YAML has it: it is
    /// kept as a line feed, byte for byte, so offsets do not move.
    pub fn new(name: impl Into<String>, text: impl Into<String>) -> Arc<Self> {
        let name = name.into();
        let mut text = text.into();
        if text.contains('\r') {
            let bytes: Vec<u8> = text
                .bytes()
                .enumerate()
                .map(|(i, b)| {
                    if b == b'\r' && text.as_bytes().get(i + 1) != Some(&b'\n') {
                        b'\n'
                    } else {
                        b
                    }
                })
                .collect();
            // Only one ASCII byte changed for another: still UTF-8.
            text = String::from_utf8(bytes).unwrap_or(text);
        }
        let shown = if text
            .bytes()
            .any(|b| (b < 0x20 && !matches!(b, b'\t' | b'\n' | b'\r')) || b == 0x7f)
        {
            text.chars()
                .map(|c| {
                    if c.is_control() && !matches!(c, '\t' | '\n' | '\r') && c.len_utf8() == 1 {
                        '?'
                    } else {
                        c
                    }
                })
                .collect()
        } else {
            text.clone()
        };
        Arc::new(SourceFile {
            named: NamedSource::new(printable_name(&name), shown),
            name,
            text,
        })
    }

    /// The display name, as the user gave the path.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The whole text.
    pub fn text(&self) -> &str {
        &self.text
    }

    /// 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        line_col(self.text(), offset)
    }

    /// The byte offset of a 1-based line and column (in characters), clamped to the text.
    pub fn offset_of(&self, line: usize, col: usize) -> usize {
        offset_of(self.text(), line, col)
    }
}

/// Whether paths in data files may lead outside the directory tree they belong to.
static ALLOW_OUTSIDE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Lets paths in data files (`map:`, `templates:`, `image:`, `subtree:`) lead anywhere
/// (`errand --allow-outside`).
pub fn allow_paths_outside(allow: bool) {
    ALLOW_OUTSIDE.store(allow, std::sync::atomic::Ordering::Relaxed);
}

/// Refuses `path`, named in a data file, when it leads outside `root` (the ward's directory, the
/// mission's, the map's): `../../etc/shadow` and a symbolic link out are refused before anything
/// is read, so nothing of another file is ever shown. A path that does not exist is let through
/// (reading it then fails, showing nothing of it).
pub fn inside(path: &Path, root: &Path) -> Result<(), Outside> {
    if ALLOW_OUTSIDE.load(std::sync::atomic::Ordering::Relaxed) {
        return Ok(());
    }
    let root = if root.as_os_str().is_empty() {
        Path::new(".")
    } else {
        root
    };
    let (Ok(p), Ok(r)) = (std::fs::canonicalize(path), std::fs::canonicalize(root)) else {
        return Ok(());
    };
    if p.starts_with(&r) {
        Ok(())
    } else {
        Err(Outside {
            path: path.to_path_buf(),
            root: root.to_path_buf(),
            to: p,
        })
    }
}

/// A path in a data file that leads outside the directory it belongs to ([`inside`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "{} leads outside {} (to {}); errand follows paths in data files only within the directory they belong to",
    path.display(),
    root.display(),
    to.display()
)]
pub struct Outside {
    /// The path as the file names it, joined to its directory.
    pub path: std::path::PathBuf,
    /// The directory it must stay in.
    pub root: std::path::PathBuf,
    /// Where it really leads.
    pub to: std::path::PathBuf,
}

/// The help for a path refused by [`inside`].
pub const OUTSIDE_HELP: &str = "move the file under that directory, or run errand with --allow-outside to follow paths anywhere";

/// The largest text file errand reads (missions, `locations.yaml`, maps, scenarios, template
/// libraries, traces): 64 MB, or `ERRAND_MAX_INPUT_MB` megabytes.
pub fn max_input_bytes() -> u64 {
    env_limit("ERRAND_MAX_INPUT_MB", 64).saturating_mul(1_000_000)
}

/// A limit a user may raise through the environment variable `name` (a positive whole number),
/// else `default`.
pub fn env_limit(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.trim().parse::<u64>().ok())
        .filter(|&n| n > 0)
        .unwrap_or(default)
}

/// Reads a text file a technician wrote, `what` naming it in messages (`the scenario`): a
/// missing or unreadable file, a directory, a pipe or device (which could be endless), a file
/// larger than [`max_input_bytes`], or text that is not UTF-8 (pointed at, with its line) is a
/// diagnostic with code `code`.
pub fn read_text(
    path: &Path,
    name: &str,
    code: &'static str,
    what: &str,
) -> Result<Arc<SourceFile>, Diagnostic> {
    let name = name.to_string();
    let refuse = |msg: String, help: &str| Diagnostic::new(code, msg).with_help(help.to_string());
    let meta = std::fs::metadata(path).map_err(|e| {
        refuse(
            format!("cannot read {what} {name}: {e}"),
            if e.kind() == std::io::ErrorKind::NotFound {
                "check the path; a path in a file is relative to that file, a path on the command line to the directory errand runs in"
            } else {
                "check the file's permissions"
            },
        )
    })?;
    if meta.is_dir() {
        return Err(refuse(
            format!("cannot read {what} {name}: it is a directory"),
            "give the file itself",
        ));
    }
    if !meta.is_file() {
        return Err(refuse(
            format!(
                "cannot read {what} {name}: it is not a regular file (a pipe, socket or device)"
            ),
            "errand reads files; save the input to a file first",
        ));
    }
    let limit = max_input_bytes();
    if meta.len() > limit {
        return Err(refuse(
            format!(
                "{what} {name} is {} MB, more than the {} MB errand reads",
                meta.len().div_ceil(1_000_000),
                limit / 1_000_000
            ),
            "is it the right file? set ERRAND_MAX_INPUT_MB to read larger ones",
        ));
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| {
            std::io::Read::read_to_end(&mut std::io::Read::take(f, limit + 1), &mut bytes)
        })
        .map_err(|e| {
            refuse(
                format!("cannot read {what} {name}: {e}"),
                "check the file's permissions",
            )
        })?;
    if bytes.len() as u64 > limit {
        return Err(refuse(
            format!(
                "{what} {name} grew past the {} MB errand reads",
                limit / 1_000_000
            ),
            "is it still being written?",
        ));
    }
    match String::from_utf8(bytes) {
        Ok(text) => Ok(SourceFile::new(name, text)),
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let byte = e.as_bytes().get(at).copied().unwrap_or(0);
            let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
            let file = SourceFile::new(name.clone(), text);
            Err(Diagnostic::at(
                code,
                &file,
                Span::new(at, 1),
                format!("{what} {name} is not UTF-8 text (byte 0x{byte:02X})"),
                "this byte is not UTF-8",
            )
            .with_help("save the file as UTF-8 (most editors: File > Save with encoding > UTF-8)"))
        }
    }
}

/// Text as reports show it: control characters but the line end as `?` (what a message quotes
/// from a file cannot drive the terminal).
fn shown(text: &str) -> String {
    text.chars()
        .map(|c| if c.is_control() && c != '\n' { '?' } else { c })
        .collect()
}

/// Text a terminal may be shown: every control character (an escape, a bell, the C1 codes) as
/// `?`, but the line end and the tab. Everything errand writes to a terminal from what it was
/// given (a file, a message, a name) goes through this.
pub fn printable(text: &str) -> std::borrow::Cow<'_, str> {
    let bad = |c: char| c.is_control() && c != '\n' && c != '\t';
    if text.chars().any(bad) {
        text.chars()
            .map(|c| if bad(c) { '?' } else { c })
            .collect::<String>()
            .into()
    } else {
        text.into()
    }
}

/// A failure's reason as it reads in a summary of many: up to its first `;` (what follows
/// explains one case), without what it says in parentheses (lists of what was seen), its
/// whitespace collapsed.
pub fn reason_head(reason: &str) -> String {
    let first = reason.split(';').next().unwrap_or(reason);
    let (mut out, mut depth) = (String::with_capacity(first.len()), 0usize);
    for c in first.chars() {
        match c {
            '(' => depth += 1,
            ')' if depth > 0 => depth -= 1,
            _ if depth == 0 => out.push(c),
            _ => {}
        }
    }
    out.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// `text` cut to `n` characters, the last of them `…` when anything was cut.
pub fn cut(text: &str, n: usize) -> String {
    match text.char_indices().nth(n.saturating_sub(1)) {
        Some((i, _)) if text.chars().count() > n => format!("{}…", &text[..i]),
        _ => text.to_string(),
    }
}

/// A file name as reports show it: control characters as `?`.
fn printable_name(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_control() { '?' } else { c })
        .collect()
}

/// 1-based line and column (in characters) of a byte offset into `text`.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = floor_char_boundary(text, offset.min(text.len()));
    let before = &text[..offset];
    let line = before.bytes().filter(|&b| b == b'\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let col = text[line_start..offset].chars().count() + 1;
    (line, col)
}

/// The byte offset of a 1-based line and column (in characters), clamped to the text.
pub fn offset_of(text: &str, line: usize, col: usize) -> usize {
    let mut start = 0;
    for _ in 1..line.max(1) {
        match text[start..].find('\n') {
            Some(i) => start += i + 1,
            None => return text.len(),
        }
    }
    let line_text = &text[start..];
    let line_end = line_text.find('\n').unwrap_or(line_text.len());
    let within = line_text[..line_end]
        .char_indices()
        .nth(col.saturating_sub(1))
        .map_or(line_end, |(i, _)| i);
    start + within
}

/// The place in a file of a 1-based (line, column) position inside a script that is held in a YAML
/// scalar at `scalar` (plain, quoted, or a `|` / `>` block), so script errors point into the file.
pub fn script_place(text: &str, scalar: Span, line: usize, col: usize) -> Span {
    let start = scalar.start.min(text.len());
    let end = scalar.end().min(text.len()).max(start);
    let line = line.max(1);
    let col = col.max(1);
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let before = &text[line_start..start];
    let prev_line = text[..line_start.saturating_sub(1)]
        .rsplit('\n')
        .next()
        .unwrap_or("")
        .trim_end();
    let block = before.trim().is_empty()
        && ["|", "|-", "|+", ">", ">-", ">+"]
            .iter()
            .any(|ind| prev_line.ends_with(ind));
    let raw = text.get(start..end).unwrap_or("");
    let at = if block {
        // Block scalar content: every line carries the indentation of the first.
        let indent = start - line_start;
        let mut off = line_start;
        for _ in 1..line {
            match text[off..].find('\n') {
                Some(i) => off += i + 1,
                None => break,
            }
        }
        let this = &text[off..];
        let this = &this[..this.find('\n').unwrap_or(this.len())];
        let body = this.get(indent.min(this.len())..).unwrap_or("");
        off + indent.min(this.len()) + char_bytes(body, col - 1)
    } else {
        let quoted = raw.starts_with('"') || raw.starts_with('\'');
        let mut off = start + usize::from(quoted);
        let mut rest = &raw[usize::from(quoted)..];
        for _ in 1..line {
            match rest.find('\n') {
                Some(i) => {
                    let after = &rest[i + 1..];
                    let trimmed = after.trim_start_matches([' ', '\t']);
                    off += i + 1 + (after.len() - trimmed.len());
                    rest = trimmed;
                }
                None => break,
            }
        }
        off + char_bytes(rest, col - 1)
    };
    Span::new(at.min(text.len()), 1)
}

fn char_bytes(s: &str, chars: usize) -> usize {
    s.char_indices().nth(chars).map_or(s.len(), |(i, _)| i)
}

fn floor_char_boundary(text: &str, mut i: usize) -> usize {
    while i > 0 && !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// A byte range in a [`SourceFile`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Span {
    /// Byte offset of the first byte.
    pub start: usize,
    /// Length in bytes (0 for a point).
    pub len: usize,
}

impl Span {
    /// A span from a start offset and a length.
    pub const fn new(start: usize, len: usize) -> Self {
        Span { start, len }
    }

    /// The byte just past the end.
    pub const fn end(&self) -> usize {
        self.start + self.len
    }
}

/// A place in a file: what runtime errors and trace events point back at.
#[derive(Debug, Clone)]
pub struct Loc {
    /// The file.
    pub file: Arc<SourceFile>,
    /// Where in it.
    pub span: Span,
}

impl Loc {
    /// `file:line:column`, the form editors and terminals understand.
    pub fn display(&self) -> String {
        let (line, col) = self.file.line_col(self.span.start);
        format!("{}:{line}:{col}", self.file.name())
    }
}

/// `1 node`, `2 nodes`: a count with its noun in the right number.
pub fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

/// One problem, with where it is, what is wrong there, and what to do about it.
#[derive(Debug, Clone)]
pub struct Diagnostic {
    /// A stable code, e.g. `mission::unknown_node`, for scripts and docs.
    pub code: &'static str,
    /// What is wrong, in one sentence.
    pub message: String,
    /// The file the problem is in, if it is in a file.
    pub file: Option<Arc<SourceFile>>,
    /// Labelled places in `file`; the first is the primary one.
    pub labels: Vec<(Span, String)>,
    /// What to do about it.
    pub help: Option<String>,
    /// A warning: said, but not a reason to refuse the file.
    pub warning: bool,
}

impl Diagnostic {
    /// A problem not tied to a file.
    pub fn new(code: &'static str, message: impl Into<String>) -> Self {
        Diagnostic {
            code,
            message: message.into(),
            file: None,
            labels: Vec::new(),
            help: None,
            warning: false,
        }
    }

    /// A problem at a place in a file, with a label on it.
    pub fn at(
        code: &'static str,
        file: &Arc<SourceFile>,
        span: Span,
        message: impl Into<String>,
        label: impl Into<String>,
    ) -> Self {
        Diagnostic {
            code,
            message: message.into(),
            file: Some(file.clone()),
            labels: vec![(span, label.into())],
            help: None,
            warning: false,
        }
    }

    /// Makes it a warning.
    pub fn as_warning(mut self) -> Self {
        self.warning = true;
        self
    }

    /// Adds the help line.
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }

    /// Adds a secondary label (e.g. "first defined here").
    pub fn with_label(mut self, span: Span, label: impl Into<String>) -> Self {
        self.labels.push((span, label.into()));
        self
    }

    /// 1-based line and column of the primary label, if there is one.
    pub fn line_col(&self) -> Option<(usize, usize)> {
        let file = self.file.as_ref()?;
        let (span, _) = self.labels.first()?;
        Some(file.line_col(span.start))
    }

    /// The problem as one JSON object, as `check --json` prints it (one per line, like cargo's
    /// `--message-format=json`): `code`, `severity`, `message`, `file`, the primary place
    /// (`line`, `column`, `end_line`, `end_column`: 1-based, columns in characters), every
    /// label with its place, and `help`.
    pub fn json(&self) -> serde_json::Value {
        let place = |span: &Span| -> serde_json::Value {
            match &self.file {
                Some(f) => {
                    let (line, column) = f.line_col(span.start);
                    let (end_line, end_column) = f.line_col(span.start + span.len);
                    serde_json::json!({
                        "line": line, "column": column,
                        "end_line": end_line, "end_column": end_column,
                    })
                }
                None => serde_json::Value::Null,
            }
        };
        let labels: Vec<serde_json::Value> = self
            .labels
            .iter()
            .map(|(span, label)| {
                let mut l = place(span);
                if let Some(m) = l.as_object_mut() {
                    m.insert("label".into(), label.clone().into());
                }
                l
            })
            .collect();
        let mut doc = serde_json::json!({
            "code": format!("errand::{}", self.code),
            "severity": if self.warning { "warning" } else { "error" },
            "message": self.message,
            "file": self.file.as_ref().map(|f| f.name().to_string()),
            "labels": labels,
            "help": self.help,
        });
        if let (Some(m), Some(serde_json::Value::Object(at))) = (
            doc.as_object_mut(),
            self.labels.first().map(|(span, _)| place(span)),
        ) {
            m.extend(at);
        }
        doc
    }

    /// `file:line:column: message`, one line, for logs and tests.
    pub fn one_line(&self) -> String {
        match (&self.file, self.line_col()) {
            (Some(f), Some((l, c))) => format!("{}:{l}:{c}: {}", f.name(), self.message),
            (Some(f), None) => format!("{}: {}", f.name(), self.message),
            _ => self.message.clone(),
        }
    }
}

/// The widest line a report shows as a snippet; past it (a minified file, a file with no line
/// ends) the report gives the place as `file:line:column` instead (miette's renderer cannot
/// draw columns past 65,535).
const MAX_SNIPPET_LINE: usize = 4096;

impl Diagnostic {
    /// Whether a labelled line is too wide to show.
    fn too_wide(&self) -> bool {
        let Some(file) = &self.file else {
            return false;
        };
        let text = file.text();
        self.labels.iter().any(|(span, _)| {
            let at = floor_char_boundary(text, span.start.min(text.len()));
            let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
            let end = text[at..].find('\n').map_or(text.len(), |i| at + i);
            end - start > MAX_SNIPPET_LINE || span.len > MAX_SNIPPET_LINE
        })
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&shown(&self.message))?;
        if self.too_wide()
            && let (Some(file), Some((line, col))) = (&self.file, self.line_col())
        {
            write!(
                f,
                " (at {}:{line}:{col}; the line is too long to show)",
                file.name()
            )?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostic {}

impl miette::Diagnostic for Diagnostic {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(format!("errand::{}", self.code)))
    }

    fn severity(&self) -> Option<miette::Severity> {
        Some(if self.warning {
            miette::Severity::Warning
        } else {
            miette::Severity::Error
        })
    }

    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        self.help
            .as_ref()
            .map(|h| Box::new(shown(h)) as Box<dyn fmt::Display>)
    }

    fn source_code(&self) -> Option<&dyn SourceCode> {
        if self.too_wide() {
            return None;
        }
        self.file.as_ref().map(|f| &f.named as &dyn SourceCode)
    }

    fn labels(&self) -> Option<Box<dyn Iterator<Item = LabeledSpan> + '_>> {
        self.file.as_ref()?;
        if self.too_wide() {
            return None;
        }
        let text_len = self.file.as_ref().map_or(0, |f| f.text().len());
        Some(Box::new(self.labels.iter().enumerate().map(
            move |(i, (span, label))| {
                let start = span.start.min(text_len);
                let len = span.len.min(text_len - start);
                let label = (!label.is_empty()).then(|| label.clone());
                if i == 0 {
                    LabeledSpan::new_primary_with_span(label, (start, len))
                } else {
                    LabeledSpan::new_with_span(label, (start, len))
                }
            },
        )))
    }
}

/// Several problems found in one pass; loaders report every problem, not only the first.
#[derive(Debug, Clone, Default)]
pub struct Diagnostics(pub Vec<Diagnostic>);

impl Diagnostics {
    /// Records a problem.
    pub fn push(&mut self, d: Diagnostic) {
        self.0.push(d);
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// How many problems were recorded.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// The problems, in the order they were found in the file.
    pub fn sorted(mut self) -> Vec<Diagnostic> {
        self.0.sort_by_key(|d| {
            (
                d.file.as_ref().map(|f| f.name().to_string()),
                d.labels.first().map(|(s, _)| s.start),
            )
        });
        self.0
    }
}

impl From<Diagnostic> for Diagnostics {
    fn from(d: Diagnostic) -> Self {
        Diagnostics(vec![d])
    }
}

/// The closest of `candidates` to `word`, if it is close enough to be a likely typo.
pub fn did_you_mean<'a>(
    word: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let word_l = word.to_lowercase();
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        // Optimal string alignment: a swap of two neighbours is one edit (`pikc` → `pick`).
        let d = strsim::osa_distance(&word_l, &c.to_lowercase());
        let limit = (c.chars().count().max(word.chars().count()) / 3).max(1);
        if d <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_characters_and_round_trips() {
        let t = "ab\ncé d\n";
        assert_eq!(line_col(t, 0), (1, 1));
        assert_eq!(line_col(t, 3), (2, 1));
        let d = t.find('d').unwrap();
        assert_eq!(line_col(t, d), (2, 4));
        assert_eq!(offset_of(t, 2, 4), d);
        assert_eq!(offset_of(t, 9, 1), t.len());
    }

    #[test]
    fn reports_survive_any_line_and_line_end() {
        // A problem past column 65,535: the place in words, no snippet, no panic.
        let text = format!("a: [{}x]", "1, ".repeat(30_000));
        let f = SourceFile::new("wide.yaml", text.clone());
        let d = Diagnostic::at("t", &f, Span::new(text.len() - 2, 1), "bad", "here");
        let shown = format!("{:?}", miette::Report::new(d));
        assert!(shown.contains("bad (at wide.yaml:1:90005"), "{shown}");
        // Bare carriage returns end lines.
        let f = SourceFile::new("cr.yaml", "a: 1\rb: 2\rc: x");
        assert_eq!(f.line_col(10), (3, 1));
        assert_eq!(f.text().len(), 14);
    }

    #[test]
    fn suggestions_find_typos_only() {
        let names = ["navigate", "identify", "pick"];
        assert_eq!(did_you_mean("navgate", names), Some("navigate"));
        assert_eq!(did_you_mean("pikc", names), Some("pick"));
        assert_eq!(did_you_mean("teleport", names), None);
    }
}
