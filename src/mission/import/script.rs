//! BehaviorTree.CPP 4 scripts (`Script`, `ScriptCondition`, `_skipIf`, `Precondition`'s `if`)
//! as Rhai: `'text'` is a string, `:=` an assignment, `..` joins text; every name is resolved
//! through the subtree remappings it is inlined under; scripting enums become their values.
//!
//! Invariant: every blackboard name in the Rhai is one the importer declares (assigned, read as
//! a parameter, or remapped to one of those).

/// What a name in a script or port stands for once subtrees are inlined.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Resolved {
    /// The blackboard variable of this name.
    Var(String),
    /// A literal a `<SubTree>` gave the port.
    Lit(String),
}

/// A script converted: the Rhai, and the variables it assigns and reads.
#[derive(Debug, Clone, Default)]
pub struct Converted {
    /// The Rhai text.
    pub rhai: String,
    /// Variables assigned (`x := 1`, `x = 2`, `x += 1`).
    pub assigned: Vec<String>,
    /// Variables read.
    pub read: Vec<String>,
}

/// Rhai's keywords and the words it reserves: a BT.CPP name that is one is renamed.
const RESERVED: &[&str] = &[
    "let",
    "const",
    "if",
    "else",
    "switch",
    "do",
    "while",
    "until",
    "loop",
    "for",
    "in",
    "continue",
    "break",
    "return",
    "throw",
    "try",
    "catch",
    "fn",
    "private",
    "import",
    "export",
    "as",
    "this",
    "global",
    "Fn",
    "call",
    "curry",
    "type_of",
    "print",
    "debug",
    "eval",
    "var",
    "static",
    "shared",
    "goto",
    "exit",
    "match",
    "case",
    "public",
    "protected",
    "new",
    "use",
    "with",
    "module",
    "package",
    "super",
    "thread",
    "spawn",
    "go",
    "await",
    "async",
    "sync",
    "yield",
    "default",
    "void",
    "null",
    "nil",
    "is_def_var",
    "is_def_fn",
    "is_shared",
    "sizeof",
];

/// Whether Rhai reserves `name`.
pub fn reserved(name: &str) -> bool {
    RESERVED.contains(&name)
}

/// A literal as Rhai writes it: a number as it is, anything else a string.
pub fn rhai_literal(text: &str) -> String {
    let t = text.trim();
    if t.parse::<f64>().is_ok() || matches!(t, "true" | "false") {
        t.to_string()
    } else {
        serde_json::Value::from(text).to_string()
    }
}

/// `code` (BehaviorTree.CPP scripting) as Rhai, or why it cannot be.
// Every index is below `chars.len()`: the main loop's condition, each scan's own bound, and a
// closing quote found by `position` within the rest.
#[allow(clippy::indexing_slicing)]
pub fn to_rhai(
    code: &str,
    resolve: &mut dyn FnMut(&str) -> Resolved,
    enums: &[(String, String)],
) -> Result<Converted, String> {
    let chars: Vec<char> = code.chars().collect();
    let mut out = Converted::default();
    let mut i = 0;
    let ahead = |i: usize| -> String {
        chars[i..]
            .iter()
            .skip_while(|c| c.is_whitespace())
            .take(2)
            .collect()
    };
    while i < chars.len() {
        let c = chars[i];
        match c {
            '\'' | '"' => {
                let Some(len) = chars[i + 1..].iter().position(|&q| q == c) else {
                    return Err(format!("a string opened with {c} is not closed"));
                };
                let text: String = chars[i + 1..i + 1 + len].iter().collect();
                out.rhai
                    .push_str(&serde_json::Value::from(text).to_string());
                i += len + 2;
            }
            ':' if chars.get(i + 1) == Some(&'=') => {
                out.rhai.push('=');
                i += 2;
            }
            '.' if chars.get(i + 1) == Some(&'.') => {
                out.rhai.push('+');
                i += 2;
            }
            '?' => {
                return Err(
                    "the `? :` choice has no Rhai form errand imports; write it as an `IfThenElse`"
                        .into(),
                );
            }
            c if c.is_ascii_digit() => {
                let start = i;
                while i < chars.len()
                    && (chars[i].is_ascii_alphanumeric()
                        || (chars[i] == '.' && chars.get(i + 1) != Some(&'.')))
                {
                    i += 1;
                }
                out.rhai.extend(&chars[start..i]);
            }
            c if c.is_alphabetic() || c == '_' || c == '@' => {
                let start = i;
                i += 1;
                while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                    i += 1;
                }
                let word: String = chars[start..i].iter().collect();
                let next = ahead(i);
                if next.starts_with('(') || matches!(word.as_str(), "true" | "false") {
                    out.rhai.push_str(&word);
                    continue;
                }
                if let Some((_, v)) = enums.iter().find(|(n, _)| *n == word) {
                    out.rhai.push_str(v);
                    continue;
                }
                let assigns = next.starts_with(":=")
                    || (next.starts_with('=') && !next.starts_with("=="))
                    || ["+=", "-=", "*=", "/="]
                        .iter()
                        .any(|op| next.starts_with(op));
                match resolve(&word) {
                    Resolved::Var(v) => {
                        out.rhai.push_str(&v);
                        let list = if assigns {
                            &mut out.assigned
                        } else {
                            &mut out.read
                        };
                        if !list.contains(&v) {
                            list.push(v);
                        }
                    }
                    Resolved::Lit(t) if assigns => {
                        return Err(format!(
                            "assigns `{word}`, which its `<SubTree>` gives as the value {t:?}, not a blackboard entry"
                        ));
                    }
                    Resolved::Lit(t) => out.rhai.push_str(&rhai_literal(&t)),
                }
            }
            c => {
                out.rhai.push(c);
                i += 1;
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(code: &str) -> Converted {
        to_rhai(code, &mut |n| Resolved::Var(n.to_string()), &[]).unwrap()
    }

    #[test]
    fn strings_assignments_and_joins_become_rhai() {
        let c = plain(" msg:='hello world'; n := n + 1; t = 'a' .. msg ");
        assert_eq!(c.rhai, " msg=\"hello world\"; n = n + 1; t = \"a\" + msg ");
        assert_eq!(c.assigned, ["msg", "n", "t"]);
        assert_eq!(c.read, ["n", "msg"]);
    }

    #[test]
    fn names_follow_the_remapping_and_enums_their_values() {
        let enums = [("RED".to_string(), "1".to_string())];
        let c = to_rhai(
            "x == 42 && name == 'john' && color != RED && v > 3.5",
            &mut |n| match n {
                "x" => Resolved::Var("outer_x".into()),
                "name" => Resolved::Lit("john".into()),
                other => Resolved::Var(other.into()),
            },
            &enums,
        )
        .unwrap();
        assert_eq!(
            c.rhai,
            "outer_x == 42 && \"john\" == \"john\" && color != 1 && v > 3.5"
        );
        assert!(to_rhai("a ? b : c", &mut |n| Resolved::Var(n.into()), &[]).is_err());
        assert!(to_rhai("s := 'open", &mut |n| Resolved::Var(n.into()), &[]).is_err());
    }
}
