//! Scripts, guards and templates: Rhai compiled against the names of the scope it runs in,
//! with errors at their place in the file.

use super::*;

impl<'a> Builder<'a> {
    pub(super) fn guard(&mut self, ctx: Ctx, w: &Value) -> Option<(String, Box<rhai::AST>)> {
        let (src, ast) = self.script(ctx, w, true)?;
        Some((src, Box::new(ast)))
    }

    /// Compiles a condition or a script written in the file, mapping errors to their place.
    pub(super) fn script(
        &mut self,
        ctx: Ctx,
        v: &Value,
        condition: bool,
    ) -> Option<(String, rhai::AST)> {
        let src = match &v.kind {
            Kind::Str(s) => s.clone(),
            Kind::Bool(b) if condition => b.to_string(),
            _ => {
                let what = if condition { "a condition" } else { "a script" };
                let msg = format!("expected {what} (Rhai text), found {}", v.describe());
                self.err(ctx, "mission::script_type", v.span, msg, "not text");
                self.help("quote it if YAML reads it as something else: `\"battery > 0.2\"`");
                return None;
            }
        };
        let scope = &self.compile_scopes[ctx.scope];
        let r = if condition {
            self.engine.compile_condition(&src, scope)
        } else {
            let read_only: Vec<String> = self.scopes[ctx.scope]
                .vars
                .iter()
                .filter(|x| x.constant)
                .map(|x| x.name.clone())
                .collect();
            self.engine.compile_script_with(&src, scope, &read_only)
        };
        match r {
            Ok(ast) => Some((src, ast)),
            Err(e) => {
                let span = self.script_span(ctx, v, &e);
                let what = if condition { "condition" } else { "script" };
                let mut msg = format!("Rhai {what}: {}", e.message);
                let help = if e.message.contains("Variable not found")
                    || e.message.contains("Undefined variable")
                {
                    let names: Vec<String> = self.scopes[ctx.scope]
                        .vars
                        .iter()
                        .map(|x| x.name.clone())
                        .collect();
                    let bad = e
                        .message
                        .split(':')
                        .next_back()
                        .unwrap_or("")
                        .trim()
                        .to_string();
                    msg = format!("Rhai {what}: unknown variable `{bad}`");
                    match did_you_mean(&bad, names.iter().map(String::as_str)) {
                        Some(s) => format!("did you mean `{s}`?"),
                        None => format!(
                            "scripts see the mission's parameters and blackboard: {}",
                            if names.is_empty() {
                                "(none declared)".into()
                            } else {
                                names.join(", ")
                            }
                        ),
                    }
                } else if condition && (e.message.contains("assignment") || e.message.contains("="))
                {
                    "a condition only tests; change the blackboard in a `script:` node".into()
                } else if e.message.contains("is a parameter") {
                    "declare a variable under `blackboard:` (e.g. `count: 0`) and assign that"
                        .into()
                } else if e.message.starts_with("unknown function") || e.message.contains(" takes ")
                {
                    format!(
                        "scripts call Rhai's functions (rhai.rs/book) and errand's: {}",
                        crate::script::FUNCTIONS
                            .iter()
                            .map(|(n, a, _)| format!("`{n}{a}`"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                } else {
                    "see the Rhai book (rhai.rs/book) for the syntax".into()
                };
                self.err(ctx, "mission::rhai_syntax", span, msg, "here");
                self.help(help);
                None
            }
        }
    }

    /// The place in the file of a position inside a script held in a YAML scalar.
    pub(super) fn script_span(&self, ctx: Ctx, v: &Value, e: &ScriptError) -> Span {
        match (self.script_origin(ctx, v), e.line, e.col) {
            (Some(o), Some(line), Some(col)) => {
                crate::diag::script_place(o.file.text(), o.span, line, col)
            }
            _ => v.span,
        }
    }

    /// Where a script scalar is, when positions inside it can be mapped to the file (YAML).
    pub(super) fn script_origin(&self, ctx: Ctx, v: &Value) -> Option<Loc> {
        let doc = &self.docs.docs[ctx.doc];
        (doc.front == Front::Yaml && v.span.len > 0).then(|| Loc {
            file: doc.file.clone(),
            span: v.span,
        })
    }

    /// `log`/`fail` text with `{name}` placeholders, each checked against the scope.
    pub(super) fn template(&mut self, ctx: Ctx, v: &Value) -> Option<Vec<LogPiece>> {
        let text = match &v.kind {
            Kind::Str(s) => s.clone(),
            Kind::Int(_) | Kind::Float(_) | Kind::Bool(_) => v.to_string(),
            _ => {
                let msg = format!("expected text, found {}", v.describe());
                self.err(ctx, "mission::arg_type", v.span, msg, "not text");
                return None;
            }
        };
        let mut pieces = Vec::new();
        let mut lit = String::new();
        let mut chars = text.char_indices().peekable();
        let mut ok = true;
        while let Some((i, c)) = chars.next() {
            match c {
                '{' if chars.peek().is_some_and(|(_, n)| *n == '{') => {
                    chars.next();
                    lit.push('{');
                }
                '}' if chars.peek().is_some_and(|(_, n)| *n == '}') => {
                    chars.next();
                    lit.push('}');
                }
                '{' => {
                    let rest = &text[i + 1..];
                    let Some(end) = rest.find('}') else {
                        let msg = "unclosed `{` in the message".to_string();
                        self.err(ctx, "mission::template", v.span, msg, "here");
                        self.help("write `{name}` to insert a value, `{{` for a brace");
                        return None;
                    };
                    let name = rest[..end].trim();
                    for _ in 0..rest[..end].chars().count() + 1 {
                        chars.next();
                    }
                    let vars = &self.scopes[ctx.scope].vars;
                    let piece = if vars.iter().any(|x| x.name == name) {
                        Some(LogPiece::Var(name.to_string()))
                    } else if name == "reason" {
                        Some(LogPiece::Reason)
                    } else if name == "mission_time" {
                        Some(LogPiece::MissionTime)
                    } else {
                        None
                    };
                    if let Some(piece) = piece {
                        if !lit.is_empty() {
                            pieces.push(LogPiece::Text(std::mem::take(&mut lit)));
                        }
                        pieces.push(piece);
                    } else {
                        let names: Vec<String> = vars
                            .iter()
                            .map(|x| x.name.clone())
                            .chain(["reason".to_string(), "mission_time".to_string()])
                            .collect();
                        let msg = format!(
                            "the message names `{{{name}}}`, which is not a parameter or variable"
                        );
                        self.err(ctx, "mission::template", v.span, msg, "unknown name");
                        match did_you_mean(name, names.iter().map(String::as_str)) {
                            Some(s) => self.help(format!("did you mean `{{{s}}}`?")),
                            None => self.help("`{name}` inserts a parameter or blackboard variable, `{reason}` why the latest node failed, `{mission_time}` the mission time; `{{` writes a brace"),
                        }
                        ok = false;
                    }
                }
                c => lit.push(c),
            }
        }
        if !lit.is_empty() {
            pieces.push(LogPiece::Text(lit));
        }
        ok.then_some(pieces)
    }
}
