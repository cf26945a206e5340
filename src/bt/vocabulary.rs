//! The node vocabulary: every built-in node a mission may use, its arguments, their types and
//! defaults. This table is the one place node names meet their meaning: `check` validates against
//! it, `tree --format btcpp` declares its ports from it, and the technician's reference is printed
//! from it (`errand nodes`). Robot actions declare themselves the same way ([`super::ActionSpec`]).

use rhai::Dynamic;

/// `[x, y, theta]` from a value of type [`ValueType::Pose`] at run time (a place argument given
/// as a pose rather than a location name).
pub fn pose_value(d: &Dynamic) -> Option<[f64; 3]> {
    let a = d.clone().try_cast::<rhai::Array>()?;
    let n: Vec<f64> = a.iter().filter_map(|x| x.as_float().ok()).collect();
    (n.len() == 3).then(|| [n[0], n[1], n[2]])
}

/// The type of a value a technician writes: a parameter, a blackboard variable or an argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ValueType {
    /// `true` / `false`.
    Bool,
    /// A whole number.
    Int,
    /// A number.
    Float,
    /// Free text.
    Text,
    /// A duration: `2s`, `250ms`, `1.5min`, or a number of seconds. Held as seconds.
    Duration,
    /// The name of a location in the ward's library.
    Location,
    /// The id of an instrument in the template library.
    Item,
    /// `[x, y, theta]` in map metres and radians.
    Pose,
    /// Where to go: a location's name, or a pose `[x, y, theta]`.
    Place,
    /// Whatever an action produces (e.g. the `target` of `identify`).
    Any,
}

impl ValueType {
    /// The name used in mission files (`type: int`).
    pub const fn name(self) -> &'static str {
        match self {
            ValueType::Bool => "bool",
            ValueType::Int => "int",
            ValueType::Float => "float",
            ValueType::Text => "string",
            ValueType::Duration => "duration",
            ValueType::Location => "location",
            ValueType::Item => "item",
            ValueType::Pose => "pose",
            ValueType::Place => "place",
            ValueType::Any => "any",
        }
    }

    /// All types a parameter may be declared with.
    pub const ALL: [ValueType; 10] = [
        ValueType::Bool,
        ValueType::Int,
        ValueType::Float,
        ValueType::Text,
        ValueType::Duration,
        ValueType::Location,
        ValueType::Item,
        ValueType::Pose,
        ValueType::Place,
        ValueType::Any,
    ];

    /// The type called `name` in a mission file.
    pub fn from_name(name: &str) -> Option<ValueType> {
        match name {
            "str" | "text" => Some(ValueType::Text),
            "integer" => Some(ValueType::Int),
            "number" => Some(ValueType::Float),
            "boolean" => Some(ValueType::Bool),
            _ => ValueType::ALL.into_iter().find(|t| t.name() == name),
        }
    }

    /// Whether a value of type `self` may be given where `want` is expected.
    pub fn fits(self, want: ValueType) -> bool {
        use ValueType::*;
        self == want
            || want == Any
            || self == Any
            || matches!(
                (self, want),
                (Int, Float | Duration)
                    | (Float, Duration)
                    | (Duration, Float)
                    | (Text, Location | Item)
                    | (Location | Item, Text)
                    | (Text | Location | Pose, Place)
            )
    }

    /// Whether a runtime value has this type (as the blackboard holds it).
    pub fn holds(self, v: &Dynamic) -> bool {
        match self {
            ValueType::Bool => v.is_bool(),
            ValueType::Int => v.is_int(),
            ValueType::Float | ValueType::Duration => v.is_float() || v.is_int(),
            ValueType::Text | ValueType::Location | ValueType::Item => v.is_string(),
            ValueType::Pose => v.is_array(),
            ValueType::Place => v.is_string() || v.is_array(),
            ValueType::Any => true,
        }
    }

    /// The BehaviorTree.CPP port type, for `tree --format btcpp`.
    pub const fn cpp_type(self) -> &'static str {
        match self {
            ValueType::Bool => "bool",
            ValueType::Int => "int",
            ValueType::Float | ValueType::Duration => "double",
            ValueType::Text | ValueType::Location | ValueType::Item => "std::string",
            ValueType::Pose => "std::vector<double>",
            ValueType::Place => "std::string",
            ValueType::Any => "BT::Any",
        }
    }
}

/// The type of a node argument.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArgType {
    /// A value, literal or `$reference`.
    Value(ValueType),
    /// A whole number ≥ 1, literal or `$reference`.
    Count,
    /// A Rhai expression giving true or false, compiled at load time.
    Expr,
    /// Rhai statements run on the blackboard, compiled at load time.
    Script,
    /// Text with `{name}` placeholders filled from the blackboard.
    Template,
    /// One of a fixed set of words.
    Choice(&'static [&'static str]),
    /// A path to another mission file, relative to this one.
    File,
    /// A mapping of a subtree's parameter names to values.
    Params,
}

impl ArgType {
    /// How the type reads in messages and the reference.
    pub fn describe(self) -> String {
        match self {
            ArgType::Value(ValueType::Place) => "location or pose".into(),
            ArgType::Value(t) => t.name().to_string(),
            ArgType::Count => "positive integer".into(),
            ArgType::Expr => "condition (Rhai expression)".into(),
            ArgType::Script => "script (Rhai statements)".into(),
            ArgType::Template => "text with {name} placeholders".into(),
            ArgType::Choice(words) => format!("one of {}", words.join(", ")),
            ArgType::File => "mission file".into(),
            ArgType::Params => "parameter mapping".into(),
        }
    }

    /// The value type the executor hands over, if this argument becomes a value.
    pub const fn value_type(self) -> Option<ValueType> {
        match self {
            ArgType::Value(t) => Some(t),
            ArgType::Count => Some(ValueType::Int),
            _ => None,
        }
    }
}

/// One argument of a node or action.
#[derive(Debug, Clone, Copy)]
pub struct ArgSpec {
    /// Its key in the mission file.
    pub name: &'static str,
    /// Its type.
    pub ty: ArgType,
    /// Whether the mission must give it.
    pub required: bool,
    /// The default, written as a technician would write it; `None` when required or when absent
    /// simply means "not given".
    pub default: Option<&'static str>,
    /// One line for the reference.
    pub doc: &'static str,
}

impl ArgSpec {
    /// A required argument.
    pub const fn required(name: &'static str, ty: ArgType, doc: &'static str) -> Self {
        ArgSpec {
            name,
            ty,
            required: true,
            default: None,
            doc,
        }
    }

    /// An optional argument with a default.
    pub const fn optional(
        name: &'static str,
        ty: ArgType,
        default: &'static str,
        doc: &'static str,
    ) -> Self {
        ArgSpec {
            name,
            ty,
            required: false,
            default: Some(default),
            doc,
        }
    }

    /// An optional argument without a default.
    pub const fn maybe(name: &'static str, ty: ArgType, doc: &'static str) -> Self {
        ArgSpec {
            name,
            ty,
            required: false,
            default: None,
            doc,
        }
    }
}

/// The families of nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    /// Ticks several children in an order.
    Control,
    /// Changes what one child's result means, or when it runs.
    Decorator,
    /// Does one thing on the blackboard or the clock.
    Leaf,
    /// Acts on the world through a registered action.
    Action,
}

/// How many children a node takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Children {
    /// A leaf.
    None,
    /// A decorator: exactly one, under `do:` (or directly, when it has no arguments).
    One,
    /// A control node: a non-empty list, directly or under `do:`.
    Many,
}

/// A built-in node type.
#[derive(Debug, Clone, Copy)]
pub struct NodeType {
    /// Its key in the mission file.
    pub name: &'static str,
    /// Its family.
    pub category: Category,
    /// Its arguments.
    pub args: &'static [ArgSpec],
    /// The argument a plain scalar stands for (`wait: 2s` is `wait: { for: 2s }`).
    pub shorthand: Option<&'static str>,
    /// How many children.
    pub children: Children,
    /// What it does and what it returns, for the reference.
    pub doc: &'static str,
}

const NO_ARGS: &[ArgSpec] = &[];
const UNTIL: &[&str] = &["failure"];

/// Every built-in node.
pub const BUILTINS: &[NodeType] = &[
    NodeType {
        name: "sequence",
        category: Category::Control,
        args: NO_ARGS,
        shorthand: None,
        children: Children::Many,
        doc: "Ticks children in order; fails as soon as one fails, succeeds when all have succeeded.",
    },
    NodeType {
        name: "fallback",
        category: Category::Control,
        args: NO_ARGS,
        shorthand: None,
        children: Children::Many,
        doc: "Ticks children in order; succeeds as soon as one succeeds, fails when all have failed.",
    },
    NodeType {
        name: "reactive_sequence",
        category: Category::Control,
        args: NO_ARGS,
        shorthand: None,
        children: Children::Many,
        doc: "Like sequence, but re-checks earlier children every tick and halts a running one when an earlier child fails.",
    },
    NodeType {
        name: "reactive_fallback",
        category: Category::Control,
        args: NO_ARGS,
        shorthand: None,
        children: Children::Many,
        doc: "Like fallback, but re-tries earlier children every tick and halts a running one when an earlier child succeeds.",
    },
    NodeType {
        name: "parallel",
        category: Category::Control,
        args: &[
            ArgSpec::maybe(
                "success",
                ArgType::Count,
                "children that must succeed (default: all)",
            ),
            ArgSpec::optional(
                "failure",
                ArgType::Count,
                "1",
                "children whose failure fails the parallel",
            ),
        ],
        shorthand: None,
        children: Children::Many,
        doc: "Ticks all children every tick; succeeds when `success` of them have, fails when `failure` of them have (or success is out of reach), halting the rest.",
    },
    NodeType {
        name: "retry",
        category: Category::Decorator,
        args: &[ArgSpec::required(
            "times",
            ArgType::Count,
            "attempts in all, the first included",
        )],
        shorthand: None,
        children: Children::One,
        doc: "Runs the child again after a failure, up to `times` attempts; succeeds on the first success.",
    },
    NodeType {
        name: "repeat",
        category: Category::Decorator,
        args: &[
            ArgSpec::maybe("times", ArgType::Count, "successful runs to make"),
            ArgSpec::maybe(
                "until",
                ArgType::Choice(UNTIL),
                "`failure`: repeat until the child fails, then succeed",
            ),
        ],
        shorthand: None,
        children: Children::One,
        doc: "Runs the child `times` times (fails if it fails), or until it fails (`until: failure`, then succeeds).",
    },
    NodeType {
        name: "timeout",
        category: Category::Decorator,
        args: &[ArgSpec::required(
            "after",
            ArgType::Value(ValueType::Duration),
            "how long the child may run",
        )],
        shorthand: None,
        children: Children::One,
        doc: "Halts the child and fails when it has run longer than `after`.",
    },
    NodeType {
        name: "invert",
        category: Category::Decorator,
        args: NO_ARGS,
        shorthand: None,
        children: Children::One,
        doc: "Success becomes failure and failure success.",
    },
    NodeType {
        name: "force_success",
        category: Category::Decorator,
        args: NO_ARGS,
        shorthand: None,
        children: Children::One,
        doc: "Succeeds when the child finishes, whatever its result.",
    },
    NodeType {
        name: "force_failure",
        category: Category::Decorator,
        args: NO_ARGS,
        shorthand: None,
        children: Children::One,
        doc: "Fails when the child finishes, whatever its result.",
    },
    NodeType {
        name: "delay",
        category: Category::Decorator,
        args: &[ArgSpec::required(
            "for",
            ArgType::Value(ValueType::Duration),
            "how long to wait before starting the child",
        )],
        shorthand: None,
        children: Children::One,
        doc: "Waits, then runs the child and returns its result.",
    },
    NodeType {
        name: "condition",
        category: Category::Leaf,
        args: &[ArgSpec::required(
            "if",
            ArgType::Expr,
            "a Rhai expression over the blackboard",
        )],
        shorthand: Some("if"),
        children: Children::None,
        doc: "Succeeds when the expression is true, fails when it is false.",
    },
    NodeType {
        name: "script",
        category: Category::Leaf,
        args: &[ArgSpec::required(
            "do",
            ArgType::Script,
            "Rhai statements; they may change blackboard variables",
        )],
        shorthand: Some("do"),
        children: Children::None,
        doc: "Runs the statements and succeeds; fails if they raise an error or run away.",
    },
    NodeType {
        name: "wait",
        category: Category::Leaf,
        args: &[ArgSpec::required(
            "for",
            ArgType::Value(ValueType::Duration),
            "how long",
        )],
        shorthand: Some("for"),
        children: Children::None,
        doc: "Runs for the given time, then succeeds.",
    },
    NodeType {
        name: "log",
        category: Category::Leaf,
        args: &[
            ArgSpec::required(
                "message",
                ArgType::Template,
                "what to write; {name} inserts a value",
            ),
            ArgSpec::optional(
                "level",
                ArgType::Choice(&["info", "warn", "error"]),
                "info",
                "how loud",
            ),
        ],
        shorthand: Some("message"),
        children: Children::None,
        doc: "Writes a line to the trace and the terminal, then succeeds.",
    },
    NodeType {
        name: "fail",
        category: Category::Leaf,
        args: &[ArgSpec::optional(
            "reason",
            ArgType::Template,
            "failed on purpose",
            "why; becomes the mission's failure reason",
        )],
        shorthand: Some("reason"),
        children: Children::None,
        doc: "Fails with the reason.",
    },
    NodeType {
        name: "subtree",
        category: Category::Leaf,
        args: &[
            ArgSpec::required(
                "file",
                ArgType::File,
                "the mission file to run, relative to this one",
            ),
            ArgSpec::maybe(
                "params",
                ArgType::Params,
                "its parameters: literal values or $references",
            ),
        ],
        shorthand: Some("file"),
        children: Children::None,
        doc: "Runs another mission's tree with its own blackboard; returns its result.",
    },
];

/// The built-in node called `name`.
pub fn builtin(name: &str) -> Option<&'static NodeType> {
    BUILTINS.iter().find(|n| n.name == name)
}

/// Attributes any node may carry beside its kind.
pub const NODE_ATTRIBUTES: &[&str] = &["name", "when"];
