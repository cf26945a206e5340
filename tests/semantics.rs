//! The semantics of every node, halting included, checked by running small missions against
//! test actions (configurable result and duration) and reading what happened to them.

mod support;

use std::time::Duration;

use errand::bt::{Executor, Outcome, Status, Tree};
use errand::script::ScriptEngine;
use errand::trace::Trace;
use support::TestWorld;

fn load(yaml: &str) -> Tree {
    let specs = support::registry().specs();
    match errand::mission::load_text("test.yaml", yaml, &specs) {
        Ok(t) => t,
        Err(d) => panic!(
            "{}",
            d.iter()
                .map(|x| x.one_line())
                .collect::<Vec<_>>()
                .join("\n")
        ),
    }
}

/// Runs a mission to the end (at 20 Hz, up to an hour of mission time).
fn run(yaml: &str) -> (Outcome, TestWorld) {
    let tree = load(yaml);
    let engine = ScriptEngine::default();
    let registry = support::registry();
    let mut ex = Executor::new(&tree, &registry, &engine, TestWorld::default()).unwrap();
    let out = ex.run(Duration::from_secs(3600));
    (out, ex.into_world())
}

fn mission(tree: &str) -> String {
    let body: String = tree.lines().map(|l| format!("  {l}\n")).collect();
    format!("mission: t\nblackboard: {{ n: 0, flag: false }}\ntree:\n{body}")
}

fn ok(label: &str) -> String {
    format!("test_action: {{ label: {label} }}")
}

fn bad(label: &str) -> String {
    format!("test_action: {{ result: failure, label: {label} }}")
}

fn slow(label: &str, secs: f64, result: &str) -> String {
    format!("test_action: {{ result: {result}, for: {secs}, label: {label} }}")
}

#[test]
fn sequence_stops_at_the_first_failure() {
    let (out, w) = run(&mission(&format!(
        "sequence:\n  - {}\n  - {}\n  - {}",
        ok("a"),
        bad("b"),
        ok("c")
    )));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.events, ["start:a", "success:a", "start:b", "failure:b"]);
    let f = out.failure.unwrap();
    assert_eq!(f.path, "sequence/test_action[1]");
    assert_eq!(f.reason, "b was told to fail");
}

#[test]
fn sequence_resumes_at_the_running_child() {
    let (out, w) = run(&mission(&format!(
        "sequence:\n  - {}\n  - {}\n  - {}",
        ok("a"),
        slow("b", 1.0, "success"),
        ok("c")
    )));
    assert_eq!(out.status, Status::Success);
    // `a` ran once even though the sequence was ticked ~20 times.
    assert_eq!(w.count("start:a"), 1);
    assert_eq!(w.events.last().unwrap(), "success:c");
    assert!(out.time >= Duration::from_secs(1));
}

#[test]
fn fallback_stops_at_the_first_success() {
    let (out, w) = run(&mission(&format!(
        "fallback:\n  - {}\n  - {}\n  - {}",
        bad("a"),
        ok("b"),
        ok("c")
    )));
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.count("start:c"), 0);
    let (out, _) = run(&mission(&format!(
        "fallback:\n  - {}\n  - {}",
        bad("a"),
        bad("b")
    )));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(out.failure.unwrap().reason, "b was told to fail");
}

#[test]
fn reactive_sequence_halts_the_running_child_when_a_condition_turns_false() {
    // The condition is re-checked every tick; a parallel branch clears the flag after 1 s.
    let yaml = mission(&format!(
        "parallel:\n  success: 1\n  failure: 2\n  do:\n    - reactive_sequence:\n        - condition: \"!flag\"\n        - {}\n    - sequence:\n        - wait: 1s\n        - script: \"flag = true\"\n        - wait: 10s",
        slow("long", 5.0, "success")
    ));
    let (out, w) = run(&yaml);
    assert_eq!(w.count("start:long"), 1);
    assert_eq!(w.count("halt:long"), 1, "{:?}", w.events);
    assert_eq!(w.count("success:long"), 0);
    // The reactive branch failed; the other branch then ran to its end and succeeded.
    assert_eq!(out.status, Status::Success);
}

#[test]
fn plain_sequence_does_not_recheck_earlier_children() {
    let yaml = mission(&format!(
        "parallel:\n  do:\n    - sequence:\n        - condition: \"!flag\"\n        - {}\n    - sequence:\n        - wait: 1s\n        - script: \"flag = true\"",
        slow("long", 2.0, "success")
    ));
    let (out, w) = run(&yaml);
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.count("halt:long"), 0);
    assert_eq!(w.count("success:long"), 1);
}

#[test]
fn reactive_fallback_halts_a_later_child_when_an_earlier_one_succeeds() {
    let yaml = mission(&format!(
        "parallel:\n  success: 1\n  do:\n    - reactive_fallback:\n        - condition: flag\n        - {}\n    - sequence:\n        - wait: 1s\n        - script: \"flag = true\"\n        - wait: 10s",
        slow("long", 5.0, "success")
    ));
    let (out, w) = run(&yaml);
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.count("halt:long"), 1, "{:?}", w.events);
    assert!(out.time < Duration::from_secs(2));
}

#[test]
fn parallel_thresholds_decide_and_halt_the_rest() {
    // Two of three must succeed: the slow third is halted when the second succeeds.
    let yaml = mission(&format!(
        "parallel:\n  success: 2\n  do:\n    - {}\n    - {}\n    - {}",
        slow("a", 0.5, "success"),
        slow("b", 1.0, "success"),
        slow("c", 5.0, "success")
    ));
    let (out, w) = run(&yaml);
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.count("halt:c"), 1);
    assert!(out.time < Duration::from_secs(2));
    // One failure fails it by default and halts the others.
    let yaml = mission(&format!(
        "parallel:\n  - {}\n  - {}",
        slow("a", 0.5, "failure"),
        slow("b", 5.0, "success")
    ));
    let (out, w) = run(&yaml);
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.count("halt:b"), 1);
    // Success out of reach fails early: needs 2 of 2, one failed.
    let yaml = mission(&format!(
        "parallel:\n  failure: 2\n  do:\n    - {}\n    - {}",
        slow("a", 0.5, "failure"),
        slow("b", 5.0, "success")
    ));
    let (out, w) = run(&yaml);
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.count("halt:b"), 1);
}

#[test]
fn retry_tries_again_up_to_its_count() {
    let (out, w) = run(&mission(&format!(
        "retry:\n  times: 3\n  do:\n    {}",
        bad("a")
    )));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.count("start:a"), 3);
    // Succeeds as soon as the child does: n counts attempts.
    let yaml = mission(
        "retry:\n  times: 5\n  do:\n    sequence:\n      - script: \"n += 1\"\n      - condition: \"n >= 2\"",
    );
    let (out, _) = run(&yaml);
    assert_eq!(out.status, Status::Success);
}

#[test]
fn retry_count_can_be_a_parameter() {
    let yaml = format!(
        "mission: t\nparams: {{ attempts: 4 }}\ntree:\n  retry:\n    times: $attempts\n    do:\n      {}\n",
        bad("a")
    );
    let (_, w) = run(&yaml);
    assert_eq!(w.count("start:a"), 4);
}

#[test]
fn repeat_counts_and_stops_on_failure() {
    let (out, w) = run(&mission(&format!(
        "repeat:\n  times: 3\n  do:\n    {}",
        ok("a")
    )));
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.count("start:a"), 3);
    let (out, w) = run(&mission(&format!(
        "repeat:\n  times: 3\n  do:\n    {}",
        bad("a")
    )));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.count("start:a"), 1);
}

#[test]
fn repeat_until_failure_succeeds_when_the_loop_ends() {
    let yaml = mission(
        "sequence:\n  - repeat:\n      until: failure\n      do:\n        sequence:\n          - condition: \"n < 5\"\n          - script: \"n += 1\"\n  - condition: \"n == 5\"",
    );
    let (out, _) = run(&yaml);
    assert_eq!(out.status, Status::Success);
    // One iteration per tick: an instant child cannot hold the executor.
    assert!(out.ticks >= 5);
}

#[test]
fn repeat_over_an_instant_child_never_hangs() {
    let (out, _) = run(&mission(&format!(
        "repeat:\n  times: 1000000\n  do:\n    {}",
        ok("a")
    )));
    assert_eq!(out.status, Status::Success);
    assert!(out.ticks >= 1000, "re-runs within one tick are bounded");
}

#[test]
fn timeout_halts_its_child_and_fails() {
    let (out, w) = run(&mission(&format!(
        "timeout:\n  after: 1s\n  do:\n    {}",
        slow("a", 5.0, "success")
    )));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.count("halt:a"), 1);
    let f = out.failure.unwrap();
    assert!(f.reason.contains("timed out after 1 s"), "{}", f.reason);
    assert!(out.time >= Duration::from_secs(1) && out.time < Duration::from_millis(1200));
    // A child that finishes in time is not touched.
    let (out, w) = run(&mission(&format!(
        "timeout:\n  after: 2s\n  do:\n    {}",
        slow("a", 0.5, "success")
    )));
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.count("halt:a"), 0);
}

#[test]
fn invert_and_force() {
    let (out, _) = run(&mission(&format!("invert:\n  {}", bad("a"))));
    assert_eq!(out.status, Status::Success);
    let (out, _) = run(&mission(&format!("invert:\n  {}", ok("a"))));
    assert_eq!(out.status, Status::Failure);
    let (out, _) = run(&mission(&format!("force_success:\n  {}", bad("a"))));
    assert_eq!(out.status, Status::Success);
    let (out, _) = run(&mission(&format!("force_failure:\n  {}", ok("a"))));
    assert_eq!(out.status, Status::Failure);
}

#[test]
fn delay_and_wait_take_mission_time() {
    let (out, w) = run(&mission(&format!(
        "sequence:\n  - delay:\n      for: 2s\n      do: {{ {} }}\n  - wait: 500ms",
        ok("a")
    )));
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.count("start:a"), 1);
    let t = out.time.as_secs_f64();
    assert!((2.5..2.7).contains(&t), "{t}");
}

#[test]
fn when_guard_skips_and_parents_pass_over_skipped_children() {
    let (out, w) = run(&mission(&format!(
        "sequence:\n  - {}\n    when: \"n > 0\"\n  - {}",
        ok("a"),
        ok("b")
    )));
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.events, ["start:b", "success:b"]);
    // In a fallback, a skipped child is not a success: the next one runs.
    let (out, w) = run(&mission(&format!(
        "fallback:\n  - {}\n    when: \"flag\"\n  - {}",
        ok("a"),
        ok("b")
    )));
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.count("start:a"), 0);
    assert_eq!(w.count("start:b"), 1);
}

#[test]
fn guards_are_checked_when_a_node_starts_not_while_it_runs() {
    let yaml = mission(&format!(
        "parallel:\n  - sequence:\n      - {}\n        when: \"!flag\"\n  - sequence:\n      - wait: 0.5s\n      - script: \"flag = true\"",
        slow("a", 2.0, "success")
    ));
    let (out, w) = run(&yaml);
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.count("success:a"), 1);
}

#[test]
fn condition_script_log_fail() {
    let yaml = mission(
        "sequence:\n  - script: \"n = 41; n += 1;\"\n  - condition: \"n == 42\"\n  - log: \"n is {n}\"\n  - fail: \"stopped at {n}\"",
    );
    let tree = load(&yaml);
    let engine = ScriptEngine::default();
    let registry = support::registry();
    let mut ex = Executor::new(&tree, &registry, &engine, TestWorld::default())
        .unwrap()
        .with_trace(Trace::memory());
    let out = ex.run(Duration::from_secs(10));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(out.failure.unwrap().reason, "stopped at 42");
    let trace = ex.take_trace().unwrap();
    assert!(
        trace
            .events()
            .iter()
            .any(|e| e.event == "log" && e.text.as_deref() == Some("n is 42"))
    );
    // A false condition fails with the expression as the reason.
    let (out, _) = run(&mission("condition: \"n > 3\""));
    assert_eq!(out.failure.unwrap().reason, "condition `n > 3` is false");
}

#[test]
fn a_runaway_script_ends_the_run_at_once() {
    // A script that never ends is a mistake in the mission, not a branch's answer: the
    // fallback does not go on to its next child (#36).
    let yaml = mission(&format!(
        "fallback:\n  - script: \"loop {{ n += 1; }}\"\n  - {}",
        ok("after")
    ));
    let started = std::time::Instant::now();
    let (out, w) = run(&yaml);
    assert_eq!(out.status, Status::Failure);
    assert!(out.failure.unwrap().reason.contains("too long"));
    assert_eq!(w.count("start:after"), 0);
    assert!(started.elapsed() < Duration::from_secs(5));
}

#[test]
fn subtrees_run_with_their_own_parameters() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("inner.yaml"),
        "mission: inner\nparams: { label: x, times: 1 }\ntree:\n  repeat:\n    times: $times\n    do: { test_action: { label: $label } }\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("outer.yaml"),
        "mission: outer\nparams: { who: outer_param }\ntree:\n  sequence:\n    - subtree: { file: inner.yaml, params: { label: $who, times: 2 } }\n    - subtree: inner.yaml\n",
    )
    .unwrap();
    let registry = support::registry();
    let tree = errand::mission::load(&dir.join("outer.yaml"), &registry.specs()).unwrap();
    let engine = ScriptEngine::default();
    let mut ex = Executor::new(&tree, &registry, &engine, TestWorld::default()).unwrap();
    let out = ex.run(Duration::from_secs(10));
    assert_eq!(out.status, Status::Success);
    let w = ex.into_world();
    assert_eq!(w.count("start:outer_param"), 2);
    assert_eq!(w.count("start:x"), 1);
    // Paths continue through the subtree node.
    assert!(
        tree.find("sequence/subtree[0]/repeat/test_action")
            .is_some()
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn params_override_defaults() {
    let yaml =
        "mission: t\nparams: { who: a }\ntree:\n  test_action: { label: $who }\n".to_string();
    let mut tree = load(&yaml);
    errand::mission::apply_params(&mut tree, &[("who".into(), "b".into())]).unwrap();
    let engine = ScriptEngine::default();
    let registry = support::registry();
    let mut ex = Executor::new(&tree, &registry, &engine, TestWorld::default()).unwrap();
    ex.run(Duration::from_secs(1));
    assert_eq!(ex.into_world().events, ["start:b", "success:b"]);
    let err = errand::mission::apply_params(&mut tree, &[("woh".into(), "b".into())]).unwrap_err();
    assert_eq!(err[0].help.as_deref(), Some("did you mean `who`?"));
}

#[test]
fn halting_the_tree_halts_every_running_action() {
    let yaml = mission(&format!(
        "parallel:\n  - {}\n  - sequence:\n      - {}",
        slow("a", 10.0, "success"),
        slow("b", 10.0, "success")
    ));
    let tree = load(&yaml);
    let engine = ScriptEngine::default();
    let registry = support::registry();
    let mut ex = Executor::new(&tree, &registry, &engine, TestWorld::default()).unwrap();
    assert_eq!(ex.tick(), Status::Running);
    ex.halt_tree();
    let w = ex.into_world();
    assert_eq!(w.count("halt:a"), 1);
    assert_eq!(w.count("halt:b"), 1);
}

#[test]
fn a_run_that_does_not_finish_is_stopped_and_halted() {
    let tree = load(&mission(&slow("a", 100.0, "success")));
    let engine = ScriptEngine::default();
    let registry = support::registry();
    let mut ex = Executor::new(&tree, &registry, &engine, TestWorld::default()).unwrap();
    let out = ex.run(Duration::from_secs(5));
    assert_eq!(out.status, Status::Running);
    assert!(out.failure.unwrap().reason.contains("did not finish"));
    assert_eq!(ex.into_world().count("halt:a"), 1);
}

#[test]
fn the_trace_is_the_same_every_run() {
    let yaml = mission(&format!(
        "sequence:\n  - retry:\n      times: 2\n      do: {{ {} }}\n  - {}\n  - log: done",
        bad("a"),
        slow("b", 0.3, "success")
    ));
    let tree = load(&yaml);
    let registry = support::registry();
    let lines = || {
        let engine = ScriptEngine::default();
        let mut ex = Executor::new(&tree, &registry, &engine, TestWorld::default())
            .unwrap()
            .with_trace(Trace::memory());
        ex.run(Duration::from_secs(10));
        ex.take_trace()
            .unwrap()
            .events()
            .iter()
            .map(|e| serde_json::to_string(e).unwrap())
            .collect::<Vec<_>>()
    };
    let first = lines();
    assert_eq!(first, lines());
    // Status changes are there, with paths and reasons.
    assert!(
        first
            .iter()
            .any(|l| l.contains("\"to\":\"failure\"") && l.contains("a was told to fail"))
    );
}

#[test]
fn rhai_missions_build_the_same_tree_as_yaml() {
    let specs = support::registry().specs();
    let rhai = r#"
        let steps = [];
        for l in ["a", "b"] { steps.push(test_action(#{ label: l })); }
        steps.push(retry(2, test_action("failure")));
        mission("loop", #{ n: 0 }, fallback([sequence(steps), when(log("never"), "n > 0")]))
    "#;
    let tree = errand::mission::load_text("m.rhai", rhai, &specs).unwrap();
    assert_eq!(tree.name, "loop");
    let text = errand::bt::export::text(&tree);
    assert!(text.contains("retry times=2"), "{text}");
    assert!(text.contains("test_action label=a"), "{text}");
    assert!(text.contains("when `n > 0`"), "{text}");
    let engine = ScriptEngine::default();
    let registry = support::registry();
    let mut ex = Executor::new(&tree, &registry, &engine, TestWorld::default()).unwrap();
    let out = ex.run(Duration::from_secs(10));
    // The sequence fails on the retried failure; the guarded log is skipped: skipped children do
    // not make a fallback succeed, so the fallback fails.
    assert_eq!(out.status, Status::Failure);
    assert_eq!(ex.into_world().count("start:a"), 1);
}

#[test]
fn the_running_path_is_the_deepest_running_node() {
    let tree = load(&mission(&format!(
        "sequence:\n  - {}\n  - {}",
        ok("a"),
        slow("b", 1.0, "success")
    )));
    let engine = ScriptEngine::default();
    let registry = support::registry();
    let mut ex = Executor::new(&tree, &registry, &engine, TestWorld::default()).unwrap();
    assert_eq!(ex.tick(), Status::Running);
    assert_eq!(ex.running_path(), Some("sequence/test_action[1]"));
}

/// #34 (1): a failed run names its first cause and the chain to the end. A failure something
/// recovered from (a fallback's child before one that succeeded) is no cause; a retry's failed
/// attempt is; a condition that is a fallback's alternative is a check, not a cause.
#[test]
fn a_failed_run_names_its_first_cause_and_the_chain_that_led_to_the_end() {
    let tree = format!(
        "sequence:
  - fallback:
      - {}
      - {}
  - retry:
      times: 2
      do:
        sequence:
          - script: \"n += 1\"
          - fallback:
              - condition: \"n >= 2\"
              - {}
          - {}",
        bad("check"),
        ok("warm"),
        bad("place"),
        bad("identify"),
    );
    let (out, w) = run(&mission(&tree));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.count("start:identify"), 1, "{:?}", w.events);
    let chain: Vec<(String, String)> = out
        .causes
        .iter()
        .map(|f| {
            (
                f.path.rsplit('/').next().unwrap().to_string(),
                f.reason.clone(),
            )
        })
        .collect();
    assert_eq!(chain.len(), 2, "{chain:?}");
    assert!(chain[0].1.contains("place was told to fail"), "{chain:?}");
    assert!(
        chain[1].1.contains("identify was told to fail"),
        "{chain:?}"
    );
    let last = out.failure.unwrap();
    assert!(
        last.reason.contains("identify"),
        "the last node stays: {last:?}"
    );

    // A run whose failure is its own cause: one entry, the failure.
    let (out, _) = run(&mission(&bad("only")));
    assert_eq!(out.causes.len(), 1);
    assert_eq!(out.causes[0].reason, out.failure.unwrap().reason);
    // A success has none; what was recovered from is forgotten.
    let (out, _) = run(&mission(&format!(
        "fallback:\n  - {}\n  - {}",
        bad("a"),
        ok("b")
    )));
    assert_eq!(out.status, Status::Success);
    assert!(out.causes.is_empty());
}

/// Runs a mission and returns the outcome with the mission's own blackboard values.
fn run_values(yaml: &str) -> (Outcome, TestWorld, Vec<(String, rhai::Dynamic)>) {
    let tree = load(yaml);
    let engine = ScriptEngine::default();
    let registry = support::registry();
    let mut ex = Executor::new(&tree, &registry, &engine, TestWorld::default()).unwrap();
    let out = ex.run(Duration::from_secs(3600));
    let values = ex.blackboard().root_values();
    (out, ex.into_world(), values)
}

fn value(values: &[(String, rhai::Dynamic)], name: &str) -> rhai::Dynamic {
    values
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, v)| v.clone())
        .unwrap_or_else(|| panic!("no `{name}` in {values:?}"))
}

#[test]
fn a_script_error_ends_the_run_and_never_counts_as_false() {
    // The 0-lap patrol (#36): a condition that cannot be evaluated ended a `repeat until
    // failure` as if it were false, and the run reported success having done nothing.
    let (out, w) = run(&mission(&format!(
        "repeat:\n  until: failure\n  do:\n    sequence:\n      - condition: \"10 / n > 1\"\n      - {}",
        ok("lap")
    )));
    assert_eq!(out.status, Status::Failure, "{out:?}");
    let f = out.failure.unwrap();
    assert!(f.reason.contains("Division by zero"), "{f:?}");
    assert!(f.path.ends_with("condition[0]"), "{f:?}");
    assert_eq!(w.count("start:lap"), 0);
    // Nor does a fallback take it as "try the next child", nor an invert as a success.
    let (out, w) = run(&mission(&format!(
        "fallback:\n  - script: \"n = 1 / n;\"\n  - {}",
        ok("other")
    )));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.count("start:other"), 0, "{:?}", w.events);
    let (out, _) = run(&mission("invert:\n  condition: \"10 / n > 1\""));
    assert_eq!(out.status, Status::Failure);
    // A guard that cannot be evaluated is the same mistake.
    let (out, w) = run(&mission(&format!(
        "fallback:\n  - {{ test_action: {{ label: a }}, when: \"10 / n > 1\" }}\n  - {}",
        ok("b")
    )));
    assert_eq!(out.status, Status::Failure);
    assert!(out.failure.unwrap().reason.contains("guard"));
    assert!(w.events.is_empty(), "{:?}", w.events);
    // A running action is halted when the error ends the run.
    let (out, w) = run(&mission(&format!(
        "parallel:\n  do:\n    - {}\n    - sequence:\n        - wait: 2s\n        - script: \"n = 1 / n;\"",
        slow("long", 60.0, "success")
    )));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.count("halt:long"), 1, "{:?}", w.events);
    assert!(out.time < Duration::from_secs(3), "{:?}", out.time);
}

#[test]
fn a_thrown_error_is_the_missions_own_failure() {
    let (out, w) = run(&mission(&format!(
        "fallback:\n  - script: 'throw \"not this way\";'\n  - {}",
        ok("other")
    )));
    assert_eq!(out.status, Status::Success, "{out:?}");
    assert_eq!(w.count("start:other"), 1);
    let (out, _) = run(&mission("script: 'throw \"not this way\";'"));
    assert!(out.failure.unwrap().reason.contains("not this way"));
}

#[test]
fn the_mission_clock_reads_mission_time_and_the_nodes_time() {
    // "Repeat until 30 s": laps of 10 s while the mission time is under 30 s.
    let (out, _, values) = run_values(&mission(
        "repeat:\n  until: failure\n  do:\n    sequence:\n      - condition: \"mission_time() < 30.0\"\n      - wait: 10s\n      - script: \"n += 1;\"",
    ));
    assert_eq!(out.status, Status::Success);
    assert_eq!(value(&values, "n").as_int().unwrap(), 3);
    // node_time() is the time since its parent started: a reactive sequence that gives up
    // after 5 s, whenever it starts.
    let (out, w) = run(&mission(&format!(
        "sequence:\n  - wait: 7s\n  - reactive_sequence:\n    - condition: \"node_time() < 5.0\"\n    - {}",
        slow("long", 60.0, "success")
    )));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.count("halt:long"), 1);
    let t = out.time.as_secs_f64();
    assert!((11.9..12.2).contains(&t), "ended at {t} s");
    // And `{mission_time}` in a message.
    let (out, _) = run(&mission(
        "sequence:\n  - wait: 2s\n  - fail: \"late at {mission_time}\"",
    ));
    assert_eq!(out.failure.unwrap().reason, "late at 2.0 s");
}

#[test]
fn the_reason_a_child_failed_is_a_value_the_next_node_reads() {
    let (out, _) = run(&mission(&format!(
        "fallback:\n  - {}\n  - fail: \"gave up: {{reason}}\"",
        bad("identify")
    )));
    let f = out.failure.unwrap();
    assert_eq!(f.reason, "gave up: identify was told to fail");
    // In a script: `reason()`.
    let yaml = format!(
        "mission: t\nblackboard: {{ why: \"\" }}\ntree:\n  sequence:\n    - fallback:\n      - {}\n      - script: \"why = reason();\"\n",
        bad("pick")
    );
    let (out, _, values) = run_values(&yaml);
    assert_eq!(out.status, Status::Success);
    assert_eq!(
        value(&values, "why").into_string().unwrap(),
        "pick was told to fail"
    );
    // Nothing has failed yet: empty.
    let yaml = "mission: t\nblackboard: { why: \"x\" }\ntree:\n  script: \"why = reason();\"\n";
    let (_, _, values) = run_values(yaml);
    assert_eq!(value(&values, "why").into_string().unwrap(), "");
}

#[test]
fn a_rhai_mission_writes_a_parameter_as_the_docs_do() {
    // `default` is a Rhai keyword: the documented `#{ type: "…", default: "…" }` was refused
    // with "'default' is a reserved keyword" (#36).
    let specs = support::registry().specs();
    let rhai = r#"mission("p", #{ label: #{ type: "string", default: "x", doc: "a label" } }, test_action(#{ label: "a" }))"#;
    let tree = errand::mission::load_text("m.rhai", rhai, &specs).unwrap();
    assert_eq!(tree.name, "p");
    let rhai =
        r#"mission("p", #{ n: #{ type: "int", "default": 2 } }, test_action(#{ label: "a" }))"#;
    errand::mission::load_text("m.rhai", rhai, &specs).unwrap();
    // And what it reports, as YAML's `report:`.
    let rhai = r#"report(mission("p", #{ n: 2 }, test_action(#{ label: "a" })), ["n"])"#;
    let tree = errand::mission::load_text("m.rhai", rhai, &specs).unwrap();
    assert_eq!(tree.report, ["n"]);
}

#[test]
fn sequence_with_memory_resumes_at_the_child_that_failed() {
    // `b` fails the first time (n is 0) and succeeds the second; the retry re-runs the sequence,
    // which does not redo `a`.
    let yaml = mission(&format!(
        "retry:\n  times: 2\n  do:\n    sequence_with_memory:\n      - {}\n      - sequence:\n          - script: \"n += 1\"\n          - condition: \"n >= 2\"\n      - {}",
        ok("a"),
        ok("c")
    ));
    let (out, w) = run(&yaml);
    assert_eq!(out.status, Status::Success, "{:?}", out.failure);
    assert_eq!(w.count("start:a"), 1, "{:?}", w.events);
    assert_eq!(w.count("start:c"), 1);
    // A plain sequence starts over.
    let (out, w) = run(&yaml.replace("sequence_with_memory", "sequence"));
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.count("start:a"), 2, "{:?}", w.events);
}

#[test]
fn if_then_else_runs_one_branch_and_fails_without_an_else() {
    let (out, w) = run(&mission(&format!(
        "if_then_else:\n  - condition: \"flag\"\n  - {}\n  - {}",
        ok("then"),
        bad("else")
    )));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.events, ["start:else", "failure:else"]);
    let (out, w) = run(&mission(&format!(
        "if_then_else:\n  - condition: \"!flag\"\n  - {}",
        ok("then")
    )));
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.events, ["start:then", "success:then"]);
    let (out, _) = run(&mission(&format!(
        "if_then_else:\n  - condition: \"flag\"\n  - {}",
        ok("then")
    )));
    assert_eq!(out.status, Status::Failure);
    assert!(
        out.failure.unwrap().reason.contains("no else"),
        "the reason says there was no else"
    );
    // Two or three children, said at load time.
    let specs = support::registry().specs();
    let e = errand::mission::load_text(
        "t.yaml",
        &mission("if_then_else:\n  - condition: \"flag\""),
        &specs,
    )
    .expect_err("refused");
    assert!(
        e[0].one_line().contains("two or three children"),
        "{}",
        e[0].one_line()
    );
}

#[test]
fn while_do_else_halts_the_branch_when_its_condition_changes() {
    // The condition turns true after 1 s: the else branch (running 5 s) is halted and the then
    // branch runs to its end.
    let yaml = mission(&format!(
        "parallel:\n  success: 1\n  do:\n    - while_do_else:\n        - condition: \"flag\"\n        - {}\n        - {}\n    - sequence:\n        - wait: 1s\n        - script: \"flag = true\"\n        - wait: 30s",
        slow("then", 0.5, "success"),
        slow("else", 5.0, "success")
    ));
    let (out, w) = run(&yaml);
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.count("halt:else"), 1, "{:?}", w.events);
    assert_eq!(w.count("success:then"), 1, "{:?}", w.events);
    assert!(out.time < Duration::from_secs(3));
}

#[test]
fn run_once_runs_its_child_the_first_time_only() {
    let (out, w) = run(&mission(&format!(
        "repeat:\n  times: 3\n  do:\n    run_once:\n      do:\n        {}",
        ok("once")
    )));
    assert_eq!(out.status, Status::Success);
    assert_eq!(w.count("start:once"), 1);
    // `then_skip: false`: the first result again, here a failure every time.
    let (out, w) = run(&mission(&format!(
        "retry:\n  times: 3\n  do:\n    run_once:\n      then_skip: false\n      do:\n        {}",
        bad("once")
    )));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.count("start:once"), 1, "{:?}", w.events);
}

#[test]
fn parallel_all_lets_every_child_finish() {
    // `a` fails at once; a `parallel` would halt `b`, `parallel_all` lets it finish.
    let (out, w) = run(&mission(&format!(
        "parallel_all:\n  do:\n    - {}\n    - {}",
        bad("a"),
        slow("b", 1.0, "success")
    )));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.count("success:b"), 1, "{:?}", w.events);
    assert_eq!(w.count("halt:b"), 0);
    let (out, _) = run(&mission(&format!(
        "parallel_all:\n  failure: 2\n  do:\n    - {}\n    - {}",
        bad("a"),
        slow("b", 1.0, "success")
    )));
    assert_eq!(out.status, Status::Success);
}

#[test]
fn recovery_runs_the_recovery_between_attempts_and_stops_when_it_fails() {
    // The work fails until the recovery has run twice.
    let yaml = mission(&format!(
        "recovery:\n  retries: 3\n  do:\n    - condition: \"n >= 2\"\n    - sequence:\n        - script: \"n += 1\"\n        - {}",
        ok("recover")
    ));
    let (out, w) = run(&yaml);
    assert_eq!(out.status, Status::Success, "{:?}", out.failure);
    assert_eq!(w.count("start:recover"), 2);
    // Too few retries: fails with the work's reason.
    let (out, w) = run(&yaml.replace("retries: 3", "retries: 1"));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.count("start:recover"), 1);
    // A recovery that fails ends it at once.
    let (out, w) = run(&mission(&format!(
        "recovery:\n  retries: 5\n  do:\n    - {}\n    - {}",
        bad("work"),
        bad("recover")
    )));
    assert_eq!(out.status, Status::Failure);
    assert_eq!(w.count("start:work"), 1);
    assert_eq!(out.failure.unwrap().reason, "recover was told to fail");
}
