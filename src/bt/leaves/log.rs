//! `log`: writes its message (with `{name}` filled from the blackboard) to the trace and the
//! terminal, then succeeds.

use super::super::executor::Executor;
use super::super::{LogPiece, NodeId, Status};
use crate::bt::NodeKind;
use crate::bt::export::pieces;
use crate::bt::vocabulary::{ArgSpec, ArgType, BtCpp, Category, Children, NodeArgs, NodeType};

/// `log` in the node table: its arguments, how it is built from them, and its BehaviorTree.CPP
/// form.
pub const NODE: NodeType = NodeType {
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
    build,
    btcpp,
    btcpp_model: Some(
        "    <Action ID=\"Log\">\n      <input_port name=\"message\" type=\"std::string\">what to write</input_port>\n      <input_port name=\"level\" type=\"std::string\" default=\"info\">info, warn or error</input_port>\n    </Action>\n",
    ),
};

fn build(a: &mut dyn NodeArgs) -> Option<NodeKind> {
    let message = a.template("message")?;
    let level = match a.literal("level") {
        Ok(Some(d)) => d.into_string().unwrap_or_default(),
        Ok(None) => "info".into(),
        Err(_) => return None,
    };
    Some(NodeKind::Log { message, level })
}

fn btcpp(kind: &NodeKind, attrs: &mut Vec<(String, String)>) -> BtCpp {
    if let NodeKind::Log { message, level } = kind {
        attrs.push(("message".into(), pieces(message)));
        attrs.push(("level".into(), level.clone()));
    }
    BtCpp::Tag("Log")
}

pub(in crate::bt) fn tick<W>(
    ex: &mut Executor<'_, W>,
    id: NodeId,
    message: &[LogPiece],
    level: &str,
) -> Status {
    let text = ex.render(id, message);
    let text = if level == "info" {
        text
    } else {
        format!("{level}: {text}")
    };
    ex.note(id, "log", text);
    Status::Success
}
