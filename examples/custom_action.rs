//! Embedding errand: a custom action, declared with its arguments, checked and run in a mission.
//!
//!     cargo run --example custom_action
//!
//! `beep` counts down `times` beeps, one per tick, and records each in the world.

use std::time::Duration;

use errand::bt::{Action, ActionContext, ActionSpec, ArgSpec, ArgType, Executor, Registry, Status};
use errand::script::ScriptEngine;

/// What the action acts on: here, just a log of beeps.
#[derive(Default)]
struct Buzzer {
    beeps: Vec<Duration>,
}

const BEEP: ActionSpec = ActionSpec {
    name: "beep",
    doc: "Beeps `times` times, once a tick.",
    args: &[ArgSpec::optional(
        "times",
        ArgType::Count,
        "3",
        "how many beeps",
    )],
    outputs: &[],
    shorthand: Some("times"),
};

struct Beep {
    left: i64,
}

impl Action<Buzzer> for Beep {
    fn start(&mut self, cx: &mut ActionContext<'_, Buzzer>) -> Status {
        self.left = cx.int("times").unwrap_or(3);
        self.running(cx)
    }

    fn running(&mut self, cx: &mut ActionContext<'_, Buzzer>) -> Status {
        cx.world.beeps.push(cx.now);
        self.left -= 1;
        if self.left > 0 {
            Status::Running
        } else {
            Status::Success
        }
    }
}

fn main() {
    let mut registry: Registry<Buzzer> = Registry::new();
    registry.register(BEEP, Box::new(|| Box::new(Beep { left: 0 })));
    let mission = "mission: alarm\nparams: { n: 4 }\ntree:\n  sequence:\n    - beep: $n\n    - wait: 1s\n    - beep: { times: 2 }\n";
    let tree = match errand::mission::load_text("alarm.yaml", mission, &registry.specs()) {
        Ok(t) => t,
        Err(diags) => {
            for d in diags {
                eprintln!("{:?}", miette::Report::new(d));
            }
            std::process::exit(1);
        }
    };
    let engine = ScriptEngine::default();
    let mut ex =
        Executor::new(&tree, &registry, &engine, Buzzer::default()).expect("beep is registered");
    let outcome = ex.run(Duration::from_secs(60));
    let beeps = &ex.world().beeps;
    println!(
        "{:?} after {:.2} s: {} beeps at {:?}",
        outcome.status,
        outcome.time.as_secs_f64(),
        beeps.len(),
        beeps
    );
    assert_eq!(outcome.status, Status::Success);
    assert_eq!(beeps.len(), 6);
}
