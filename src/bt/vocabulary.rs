//! The node vocabulary: every built-in node a mission may use, its arguments, their types and
//! defaults. This table is the one place node names meet their meaning: `check` validates against
//! it, `tree --format btcpp` declares its ports from it, and the technician's reference is printed
//! from it (`errand nodes`). Robot actions declare themselves the same way ([`super::ActionSpec`]).

use rhai::{AST, Dynamic};

use super::tree::{Arg, LogPiece, NodeKind};
use crate::diag::Loc;

/// `[x, y, theta]` from a pose value at run time (a place argument given
/// as a pose rather than a location name).
pub fn pose_value(d: &Dynamic) -> Option<[f64; 3]> {
    let a = d.clone().try_cast::<rhai::Array>()?;
    let n: Vec<f64> = a.iter().filter_map(|x| x.as_float().ok()).collect();
    n.try_into().ok()
}

/// The type of a value a technician writes: a parameter, a blackboard variable or an argument.
/// `bt` knows the generic types; the layer that knows a ward registers its own
/// ([`ValueType::Domain`]: `world::types`' location, item, pose and place).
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
    /// A type a layer above defines.
    Domain(&'static DomainType),
    /// Whatever an action produces (e.g. the `target` of `identify`).
    Any,
}

/// A value type defined above `bt`: its name, how the blackboard holds its values and which
/// types may be given where it is expected.
#[derive(Debug, PartialEq, Eq, Hash)]
pub struct DomainType {
    /// The name used in mission files (`type: location`).
    pub name: &'static str,
    /// How it reads in messages (`location or pose`).
    pub shown: &'static str,
    /// What a value is and how it is written, for the reference.
    pub doc: &'static str,
    /// How the blackboard holds a value.
    pub held: Held,
    /// The BehaviorTree.CPP port type.
    pub cpp: &'static str,
    /// The names of the other types whose values may be given where this one is expected.
    pub accepts: &'static [&'static str],
}

/// How the blackboard holds a domain type's values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Held {
    /// As text; such a value also fits where text is expected.
    Text,
    /// As a list of numbers.
    Numbers,
    /// As either.
    TextOrNumbers,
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
            ValueType::Domain(d) => d.name,
            ValueType::Any => "any",
        }
    }

    /// The generic types, in the reference's order; the domain's go before `any`.
    pub const GENERIC: [ValueType; 6] = [
        ValueType::Bool,
        ValueType::Int,
        ValueType::Float,
        ValueType::Text,
        ValueType::Duration,
        ValueType::Any,
    ];

    /// Every type a parameter may be declared with: the generic ones and `domain`'s.
    pub fn all(domain: &[ValueType]) -> Vec<ValueType> {
        let mut out = ValueType::GENERIC.to_vec();
        // `any` is last: the domain's types go before it.
        let any = out.pop();
        out.extend_from_slice(domain);
        out.extend(any);
        out
    }

    /// Other names a mission file may use for a type (`type: text` is `type: string`).
    pub const ALIASES: &'static [(&'static str, ValueType)] = &[
        ("text", ValueType::Text),
        ("str", ValueType::Text),
        ("integer", ValueType::Int),
        ("number", ValueType::Float),
        ("boolean", ValueType::Bool),
    ];

    /// The type called `name` in a mission file, among the generic ones and `domain`'s.
    pub fn from_name(name: &str, domain: &[ValueType]) -> Option<ValueType> {
        ValueType::all(domain)
            .into_iter()
            .find(|t| t.name() == name)
            .or_else(|| {
                ValueType::ALIASES
                    .iter()
                    .find(|(a, _)| *a == name)
                    .map(|(_, t)| *t)
            })
    }

    /// What a value of the type is and how it is written, for the reference.
    pub const fn doc(self) -> &'static str {
        match self {
            ValueType::Bool => "`true` or `false`",
            ValueType::Int => "a whole number: `3`, `-1`",
            ValueType::Float => "a number: `0.5`, `2` (a whole number fits)",
            ValueType::Text => "text: `hello`, `\"a: quoted text\"`",
            ValueType::Duration => {
                "a duration: `2s`, `250ms`, `1.5min`, `1h`, or a number of seconds; held as seconds"
            }
            ValueType::Domain(d) => d.doc,
            ValueType::Any => {
                "whatever is given (an action's output, such as `identify`'s `target`)"
            }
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
                (Int, Float | Duration) | (Float, Duration) | (Duration, Float)
            )
            || matches!((self, want), (Domain(d), Text) if d.held == Held::Text)
            || matches!(want, Domain(w) if w.accepts.contains(&self.name()))
    }

    /// Whether a runtime value has this type (as the blackboard holds it).
    pub fn holds(self, v: &Dynamic) -> bool {
        match self {
            ValueType::Bool => v.is_bool(),
            ValueType::Int => v.is_int(),
            ValueType::Float | ValueType::Duration => v.is_float() || v.is_int(),
            ValueType::Text => v.is_string(),
            ValueType::Domain(d) => match d.held {
                Held::Text => v.is_string(),
                Held::Numbers => v.is_array(),
                Held::TextOrNumbers => v.is_string() || v.is_array(),
            },
            ValueType::Any => true,
        }
    }

    /// The BehaviorTree.CPP port type, for `tree --format btcpp`.
    pub const fn cpp_type(self) -> &'static str {
        match self {
            ValueType::Bool => "bool",
            ValueType::Int => "int",
            ValueType::Float | ValueType::Duration => "double",
            ValueType::Text => "std::string",
            ValueType::Domain(d) => d.cpp,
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
            ArgType::Value(ValueType::Domain(d)) => d.shown.into(),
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

/// A problem with an argument, already reported at its place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reported;

/// What a node's builder is given by the mission loader: its arguments, checked against their
/// types, and a way to say what is wrong with them at their place. `mission` implements it; each
/// node's builder, in the node's own file, uses it (as BehaviorTree.CPP's nodes read their ports).
pub trait NodeArgs {
    /// Whether the mission gives the argument `name`.
    fn given(&self, name: &str) -> bool;
    /// The argument `name` as the executor takes it (a literal or a `$reference`); `None` when
    /// it is not given or is wrong (then reported).
    fn arg(&mut self, name: &str) -> Option<Arg>;
    /// The argument `name` as a literal known at load time (it shapes the tree, like
    /// `parallel`'s counts): `Ok(None)` when not given, `Err` when wrong (reported).
    fn literal(&mut self, name: &str) -> Result<Option<Dynamic>, Reported>;
    /// The argument `name` compiled as a Rhai expression (`condition`) or statements: its
    /// source, the compiled script, and where it is written.
    fn script(&mut self, name: &str, condition: bool) -> Option<(String, Box<AST>, Option<Loc>)>;
    /// The argument `name` as text with `{name}` placeholders.
    fn template(&mut self, name: &str) -> Option<Vec<LogPiece>>;
    /// How many children the node has.
    fn children(&self) -> usize;
    /// Reports a problem at the argument `at`'s value (the node's key when `None`).
    fn problem(
        &mut self,
        at: Option<&str>,
        code: &'static str,
        message: String,
        label: &'static str,
        help: String,
    );
    /// The `subtree` node: the mission file it names, loaded and checked in place.
    fn subtree(&mut self) -> Option<NodeKind>;
}

/// How a node is written in BehaviorTree.CPP 4 XML (`tree --format btcpp`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BtCpp {
    /// As this tag, with the attributes the node added.
    Tag(&'static str),
    /// As `inner` inside `outer` (a node BT.CPP spells as two).
    Wrapped {
        /// The outer tag.
        outer: &'static str,
        /// The inner tag, carrying the attributes.
        inner: &'static str,
    },
    /// Its children in its place (a subtree, inlined into the one `<BehaviorTree>`).
    Inline,
}

/// A built-in node type: the one place its name meets its arguments, its builder and its
/// BehaviorTree.CPP form. Each node's entry lives in the node's own file; [`BUILTINS`] lists
/// them.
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
    /// Makes the node from its checked arguments.
    pub build: fn(&mut dyn NodeArgs) -> Option<NodeKind>,
    /// Its BehaviorTree.CPP tag, adding its attributes.
    pub btcpp: fn(&NodeKind, &mut Vec<(String, String)>) -> BtCpp,
    /// Its declaration in `<TreeNodesModel>`, for nodes BT.CPP does not have (`Log`, `Fail`).
    pub btcpp_model: Option<&'static str>,
}

impl NodeType {
    /// A node without arguments (sequence, invert, ...).
    pub const fn plain(
        name: &'static str,
        category: Category,
        children: Children,
        doc: &'static str,
        build: fn(&mut dyn NodeArgs) -> Option<NodeKind>,
        btcpp: fn(&NodeKind, &mut Vec<(String, String)>) -> BtCpp,
    ) -> NodeType {
        NodeType {
            name,
            category,
            args: &[],
            shorthand: None,
            children,
            doc,
            build,
            btcpp,
            btcpp_model: None,
        }
    }
}

/// Every built-in node: the one list of them. A node owns its entry in its own file.
pub const BUILTINS: &[NodeType] = &[
    super::controls::sequence::NODE,
    super::controls::fallback::NODE,
    super::controls::reactive_sequence::NODE,
    super::controls::reactive_fallback::NODE,
    super::controls::parallel::NODE,
    super::controls::parallel_all::NODE,
    super::controls::sequence_with_memory::NODE,
    super::controls::if_then_else::NODE,
    super::controls::while_do_else::NODE,
    super::controls::recovery::NODE,
    super::decorators::retry::NODE,
    super::decorators::repeat::NODE,
    super::decorators::timeout::NODE,
    super::decorators::invert::NODE,
    super::decorators::force::SUCCESS_NODE,
    super::decorators::force::FAILURE_NODE,
    super::decorators::delay::NODE,
    super::decorators::run_once::NODE,
    super::leaves::condition::NODE,
    super::leaves::script::NODE,
    super::leaves::wait::NODE,
    super::leaves::log::NODE,
    super::leaves::fail::NODE,
    super::leaves::subtree::NODE,
];

/// The built-in node called `name`.
pub fn builtin(name: &str) -> Option<&'static NodeType> {
    BUILTINS.iter().find(|n| n.name == name)
}

/// Attributes any node may carry beside its kind.
pub const NODE_ATTRIBUTES: &[&str] = &["name", "when"];
