//! Test actions in the spirit of BehaviorTree.CPP's TestNode: a configurable result after a
//! configurable time, recording what happened to it (started, halted, finished) in the world.

#![allow(dead_code)]

use std::time::Duration;

use errand::bt::{
    Action, ActionContext, ActionSpec, ArgSpec, ArgType, Registry, Status, ValueType,
};

/// What happened to test actions, in order: `start:LABEL`, `halt:LABEL`, `success:LABEL`, ...
#[derive(Debug, Default, Clone)]
pub struct TestWorld {
    pub events: Vec<String>,
}

impl TestWorld {
    pub fn count(&self, prefix: &str) -> usize {
        self.events.iter().filter(|e| e.starts_with(prefix)).count()
    }
}

pub const TEST_ACTION: ActionSpec = ActionSpec {
    name: "test_action",
    doc: "Returns `result` after running for `for`.",
    args: &[
        ArgSpec::optional(
            "result",
            ArgType::Choice(&["success", "failure"]),
            "success",
            "what to return",
        ),
        ArgSpec::optional(
            "for",
            ArgType::Value(ValueType::Duration),
            "0",
            "how long to run first",
        ),
        ArgSpec::optional(
            "label",
            ArgType::Value(ValueType::Text),
            "t",
            "name in the world's log",
        ),
    ],
    outputs: &[],
    shorthand: Some("result"),
};

struct TestAction {
    label: String,
}

impl TestAction {
    fn check(&mut self, cx: &mut ActionContext<'_, TestWorld>) -> Status {
        let d = cx.duration("for").unwrap_or(Duration::ZERO);
        if cx.now.saturating_sub(cx.started) < d {
            return Status::Running;
        }
        let ok = cx.text("result").as_deref() != Some("failure");
        cx.world.events.push(format!(
            "{}:{}",
            if ok { "success" } else { "failure" },
            self.label
        ));
        if ok {
            Status::Success
        } else {
            cx.fail(format!("{} was told to fail", self.label))
        }
    }
}

impl Action<TestWorld> for TestAction {
    fn start(&mut self, cx: &mut ActionContext<'_, TestWorld>) -> Status {
        self.label = cx.text("label").unwrap_or_default();
        cx.world.events.push(format!("start:{}", self.label));
        self.check(cx)
    }
    fn running(&mut self, cx: &mut ActionContext<'_, TestWorld>) -> Status {
        self.check(cx)
    }
    fn halt(&mut self, cx: &mut ActionContext<'_, TestWorld>) {
        cx.world.events.push(format!("halt:{}", self.label));
    }
}

/// The robot actions (declared only) plus the runnable test action.
pub fn registry() -> Registry<TestWorld> {
    let mut r = errand::actions::declared();
    r.register(
        TEST_ACTION,
        Box::new(|| {
            Box::new(TestAction {
                label: String::new(),
            })
        }),
    );
    r
}

/// `../shared/data/SUB` beside the checkout, where CI and every developer machine have the
/// shared data. A test that needs it fails, saying where it looked, rather than pass on nothing.
pub fn shared_data(sub: &str) -> std::path::PathBuf {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(sub);
    assert!(
        p.exists(),
        "{} is missing: the tests read the shared data from ../shared/data beside the checkout (as CI lays it out)",
        p.display()
    );
    p
}

/// The checkout.
pub fn root() -> &'static std::path::Path {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The errand binary built for these tests.
pub const BIN: &str = env!("CARGO_BIN_EXE_errand");

/// `errand ARGS` in the checkout, its output kept.
pub fn errand(args: &[&str]) -> std::process::Output {
    errand_in(root(), args)
}

/// `errand ARGS` in `dir`, its output kept (uncoloured, stdin closed).
pub fn errand_in(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    std::process::Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .stdin(std::process::Stdio::null())
        .output()
        .expect("errand runs")
}
