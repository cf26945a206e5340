//! `errand import btcpp`: BehaviorTree.CPP 4 trees as errand missions. Every tree of
//! `../shared/data/bt_xml` (BT.CPP's examples and tests, Nav2's trees) imports or is refused
//! with its reason at its line; the shipped missions go export → import → export unchanged.

mod support;
use support::{errand, root};

use std::path::{Path, PathBuf};

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn xml_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.filter_map(Result::ok) {
        let p = e.path();
        if p.is_dir() {
            xml_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "xml") {
            out.push(p);
        }
    }
}

/// The shared trees errand refuses, each with (a part of) its reason: trees that are not a
/// tree errand could run (a C++ fragment, BT.CPP's fuzzing corpus, an interactive selector),
/// a node errand has no equivalent for, or an include that leaves the directory imported.
const REFUSED: &[(&str, &str)] = &[
    (
        "ex03_ncurses_manual_selector__L13.xml",
        "`ManualSelector` (line 4: a selector a person drives",
    ),
    ("plugin_executor__L4.xml", "not XML"),
    (
        "t18_waypoints__L108.xml",
        "`LoopDouble` (line 4: BT.CPP 4's loop over a queue",
    ),
    ("corpus2.xml", "`Timeout` needs `msec`"),
    (
        "corpus3.xml",
        "`SetBlackboard` needs `output_key` and `value`",
    ),
    (
        "corpus4.xml",
        "`ForceSuccess` needs exactly one child, it has 0",
    ),
    ("child_include_parent.xml", "leads outside"),
    (
        "navigate_through_poses_w_replanning_and_recovery.xml",
        "`ComputePathThroughPoses` (line 28: errand's navigate drives to one goal",
    ),
    (
        "navigate_w_routing_global_planning_and_control_w_recovery.xml",
        "`ComputePathThroughPoses` (line 56: errand's navigate drives to one goal",
    ),
];

/// The files a tree needs beside it, as its program loads them (`--include`).
const INCLUDES: &[(&str, &[&str])] = &[
    (
        "t07_load_multiple_xml__L15.xml",
        &[
            "t07_load_multiple_xml__L26.xml",
            "t07_load_multiple_xml__L33.xml",
        ],
    ),
    (
        "t14_subtree_model__L53.xml",
        &["t14_subtree_model__L27.xml"],
    ),
];

#[test]
fn every_behaviortree_cpp_and_nav2_tree_imports_or_is_refused_with_its_reason() {
    let data = root().join("../shared/data/bt_xml");
    assert!(
        data.is_dir(),
        "the BehaviorTree.CPP and Nav2 trees are expected at {} (../shared/data/bt_xml beside the checkout)",
        data.display()
    );
    let mut files = Vec::new();
    xml_files(&data, &mut files);
    files.sort();
    assert!(files.len() >= 60, "only {} trees found", files.len());
    let (mut imported, mut refused) = (0, 0);
    for f in &files {
        let shown = f.display().to_string();
        let name = f.file_name().and_then(|n| n.to_str()).unwrap_or("");
        // BT.CPP's trees with the tutorials' map, Nav2's with Nav2's: both ship with errand.
        let map = if shown.contains("/nav2/") {
            "nav2"
        } else {
            "btcpp-tutorials"
        };
        let mut args = vec!["import", "btcpp", "--map", map, &shown];
        let extra: Vec<String> = INCLUDES
            .iter()
            .filter(|(n, _)| *n == name)
            .flat_map(|(_, inc)| inc.iter())
            .map(|i| f.with_file_name(i).display().to_string())
            .collect();
        for e in &extra {
            args.extend(["--include", e.as_str()]);
        }
        let o = errand(&args);
        let err = text(&o.stderr);
        assert!(!err.contains("panicked"), "{shown}: {err}");
        let one_line = err.split_whitespace().collect::<Vec<_>>().join(" ");
        let one_line = one_line.replace(" │ ", " ").replace("│", "");
        match (o.status.code(), REFUSED.iter().find(|(n, _)| *n == name)) {
            (Some(0), None) => {
                imported += 1;
                let yaml = text(&o.stdout);
                assert!(
                    yaml.contains("\nmission: ") || yaml.starts_with("mission: "),
                    "{shown}:\n{yaml}"
                );
            }
            (Some(1), Some((_, why))) => {
                refused += 1;
                assert!(one_line.contains(name), "{shown}: no file in {err}");
                assert!(
                    one_line.contains(why),
                    "{shown}: expected {why:?} in {one_line}"
                );
            }
            (code, expected) => panic!(
                "{shown}: exit {code:?}, expected {}: {err}",
                expected.map_or("an import".to_string(), |(_, w)| format!("a refusal ({w})"))
            ),
        }
    }
    println!(
        "of {} trees, {imported} import and {refused} are refused, each with its reason",
        files.len()
    );
    assert_eq!(refused, REFUSED.len());
}

/// Imports `xml` (written into `dir`) with `args`, and runs the mission in the simulator.
fn import_and_run(
    dir: &Path,
    xml: &str,
    import_args: &[&str],
    run_args: &[&str],
) -> (String, String) {
    let src = dir.join("tree.xml");
    std::fs::write(&src, xml).expect("write");
    let out = dir.join("tree.yaml");
    let _ = std::fs::remove_file(&out);
    let mut args = vec!["import", "btcpp", src.to_str().expect("UTF-8")];
    args.extend(import_args);
    args.extend(["--out", out.to_str().expect("UTF-8")]);
    let o = errand(&args);
    assert!(o.status.success(), "import: {}", text(&o.stderr));
    let yaml = std::fs::read_to_string(&out).expect("the mission");
    let ward = root().join("locations.yaml");
    let mut args = vec![
        "--locations",
        ward.to_str().expect("UTF-8"),
        "run",
        out.to_str().expect("UTF-8"),
    ];
    args.extend(run_args);
    let o = errand(&args);
    let said = format!("{}{}", text(&o.stdout), text(&o.stderr));
    assert!(o.status.success(), "run:\n{yaml}\n{said}");
    (yaml, said)
}

#[test]
fn nav2s_navigator_tree_imports_with_the_shipped_map_and_drives_in_the_simulator() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let tree = root().join(
        "../shared/data/bt_xml/nav2/nav2_bt_navigator/behavior_trees/navigate_to_pose_w_replanning_and_recovery.xml",
    );
    let xml = std::fs::read_to_string(&tree).expect("Nav2's tree in ../shared/data/bt_xml");
    let (yaml, said) = import_and_run(
        dir.path(),
        &xml,
        &["--map", "nav2"],
        &["--param", "goal=central_supply"],
    );
    // What the map approximated is said at the top; the goal is the mission's parameter.
    assert!(yaml.starts_with("# Imported with the map nav2"), "{yaml}");
    assert!(
        yaml.contains("`Spin` succeeds: errand has no spin in place"),
        "{yaml}"
    );
    assert!(yaml.contains("  goal: { type: place"), "{yaml}");
    assert!(yaml.contains("- navigate: { to: $goal }"), "{yaml}");
    assert!(yaml.contains("recovery:\n      retries: 6"), "{yaml}");
    assert!(said.contains("success"), "{said}");
    assert!(said.contains(" m driven"), "{said}");
}

#[test]
fn subtree_ports_remap_models_give_defaults_and_scripts_read_as_bt_cpp_writes_them() {
    let dir = tempfile::tempdir().expect("a temp dir");
    // BT.CPP's tutorial 14: a remapped port, one given by the model's default, scripts with
    // `&&` unescaped and 'quoted' strings; the last condition only holds if all of that worked.
    let data = root().join("../shared/data/bt_xml/btcpp/examples_embedded");
    let main = std::fs::read_to_string(data.join("t14_subtree_model__L53.xml")).expect("t14");
    let sub = data.join("t14_subtree_model__L27.xml");
    let (yaml, said) = import_and_run(
        dir.path(),
        &main,
        &["--include", sub.to_str().expect("UTF-8")],
        &[],
    );
    assert!(yaml.contains("42==42 && in_name==\\\"john\\\""), "{yaml}");
    assert!(said.contains("success"), "{said}");
    // Private names of a subtree do not meet the parent's; `_autoremap` shares them all;
    // `{@x}` is the root's.
    let xml = r#"<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence>
      <Script code="x := 1; shared := 0; g := 5"/>
      <SubTree ID="Own" out="{result}"/>
      <SubTree ID="Auto" _autoremap="true"/>
      <ScriptCondition code="x == 1 && result == 7 && shared == 3 && g == 6"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Own">
    <Sequence>
      <Script code="x := 2; out := 7; @g := @g + 1"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Auto">
    <Script code="shared := 3"/>
  </BehaviorTree>
</root>"#;
    let (yaml, said) = import_and_run(dir.path(), xml, &[], &[]);
    assert!(yaml.contains("Own_x = 2"), "{yaml}");
    assert!(
        yaml.contains("shared_ = 3"),
        "a name Rhai reserves is renamed: {yaml}"
    );
    assert!(said.contains("success"), "{yaml}\n{said}");
}

#[test]
fn bt_cpp_4_built_ins_and_pre_post_conditions_run_as_they_do_in_bt_cpp() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let xml = r#"<root BTCPP_format="4">
  <BehaviorTree ID="Main">
    <Sequence>
      <SetBlackboard output_key="mode" value="clean"/>
      <Script code="hits := 0; post := 0; n := 0"/>
      <Switch3 variable="{mode}" case_1="idle" case_2="clean" case_3="park">
        <AlwaysFailure/>
        <Script code="hits := hits + 1"/>
        <AlwaysFailure/>
        <AlwaysFailure/>
      </Switch3>
      <Precondition if="hits == 1" else="FAILURE">
        <Script code="hits := hits + 10"/>
      </Precondition>
      <Precondition if="hits == 0" else="SUCCESS">
        <AlwaysFailure/>
      </Precondition>
      <IfThenElse>
        <ScriptCondition code="hits == 11"/>
        <Script code="n := n + 1"/>
        <AlwaysFailure/>
      </IfThenElse>
      <Repeat num_cycles="3">
        <RunOnce><Script code="n := n + 100"/></RunOnce>
      </Repeat>
      <AlwaysSuccess _onSuccess="post := post + 1" _successIf="false"/>
      <Fallback>
        <AlwaysFailure _onFailure="post := post + 10"/>
        <AlwaysSuccess/>
      </Fallback>
      <AlwaysSuccess _skipIf="n == 101" _post="post := 1000"/>
      <ParallelAll max_failures="2">
        <AlwaysFailure/>
        <Sleep msec="200"/>
      </ParallelAll>
      <ScriptCondition code="hits == 11 && n == 101 && post == 11"/>
    </Sequence>
  </BehaviorTree>
</root>"#;
    let (yaml, said) = import_and_run(dir.path(), xml, &[], &[]);
    assert!(yaml.contains("while_do_else"), "{yaml}");
    assert!(yaml.contains("run_once"), "{yaml}");
    assert!(yaml.contains("parallel_all"), "{yaml}");
    assert!(said.contains("success"), "{yaml}\n{said}");
}

#[test]
fn a_map_says_what_is_wrong_with_it_at_its_place_and_an_unmapped_port_is_named() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let map = dir.path().join("robot.yaml");
    std::fs::write(
        &map,
        "nodes:\n  MoveTo: { as: navigat }\n  Say: { as: log, ports: { text: mesage } }\n  Beep: { as: log, colour: red }\n",
    )
    .expect("write");
    let xml = dir.path().join("t.xml");
    std::fs::write(
        &xml,
        r#"<root BTCPP_format="4"><BehaviorTree ID="T"><MoveTo goal="a"/></BehaviorTree></root>"#,
    )
    .expect("write");
    let o = errand(&[
        "import",
        "btcpp",
        xml.to_str().unwrap(),
        "--map",
        map.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr);
    assert!(
        err.contains("`as: navigat`: errand has no such node"),
        "{err}"
    );
    assert!(err.contains("did you mean `navigate`?"), "{err}");
    assert!(err.contains("robot.yaml:2:"), "the place in the map: {err}");
    assert!(err.contains("`log` has no argument `mesage`"), "{err}");
    assert!(err.contains("did you mean `message`?"), "{err}");
    assert!(err.contains("unknown key `colour`"), "{err}");
    // A good map, but the tree uses a port it does not map.
    std::fs::write(
        &map,
        "nodes:\n  MoveTo: { as: navigate, ports: { target: to } }\n",
    )
    .expect("write");
    let o = errand(&[
        "import",
        "btcpp",
        xml.to_str().unwrap(),
        "--map",
        map.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr).replace('│', " ");
    let err = err.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(err.contains("`MoveTo` has the port `goal`"), "{err}");
    assert!(err.contains("`ports:` or `ignore:`"), "{err}");
    // No such map.
    let o = errand(&["import", "btcpp", xml.to_str().unwrap(), "--map", "ros1"]);
    assert!(
        text(&o.stderr).contains("it ships nav2, btcpp-tutorials"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn the_shipped_missions_go_export_import_export_unchanged() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let ward = root().join("locations.yaml");
    let ward = ward.to_str().expect("UTF-8");
    for m in ["patrol", "fetch", "fetch_aligned", "inspect", "singulate"] {
        let src = format!("missions/{m}.yaml");
        let o = errand(&["--locations", ward, "tree", "--format", "btcpp", &src]);
        assert!(o.status.success(), "{}", text(&o.stderr));
        let xml = dir.path().join(format!("{m}.xml"));
        std::fs::write(&xml, &o.stdout).expect("write");
        let back = dir.path().join(format!("{m}.yaml"));
        let o = errand(&[
            "import",
            "btcpp",
            xml.to_str().expect("UTF-8"),
            "--out",
            back.to_str().expect("UTF-8"),
        ]);
        assert!(o.status.success(), "{m}: {}", text(&o.stderr));
        let o2 = errand(&[
            "--locations",
            ward,
            "tree",
            "--format",
            "btcpp",
            back.to_str().expect("UTF-8"),
        ]);
        assert!(o2.status.success(), "{m}: {}", text(&o2.stderr));
        assert!(
            std::fs::read(&xml).expect("read") == o2.stdout,
            "{m}: export → import → export differs:\n{}\n---\n{}",
            text(&std::fs::read(&xml).expect("read")),
            text(&o2.stdout)
        );
        // And the imported mission checks against the ward.
        let o = errand(&["--locations", ward, "check", back.to_str().expect("UTF-8")]);
        assert!(o.status.success(), "{m}: {}", text(&o.stderr));
    }
}

#[test]
fn behaviortree_cpp_constructs_map_to_their_errand_nodes() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let xml = dir.path().join("t.xml");
    std::fs::write(
        &xml,
        r#"<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence name="all">
      <Script code="n := 0"/>
      <RetryUntilSuccessful num_attempts="3">
        <Timeout msec="1500">
          <Sleep msec="250"/>
        </Timeout>
      </RetryUntilSuccessful>
      <Inverter><AlwaysFailure/></Inverter>
      <ReactiveFallback>
        <ScriptCondition code="n == 0"/>
        <AlwaysSuccess _skipIf="!(n > 2)"/>
      </ReactiveFallback>
      <Parallel success_count="1" failure_count="2">
        <Delay delay_msec="100"><AlwaysSuccess/></Delay>
        <Repeat num_cycles="2"><AlwaysSuccess/></Repeat>
      </Parallel>
      <SubTree ID="Go"/>
    </Sequence>
  </BehaviorTree>
  <BehaviorTree ID="Go">
    <navigate to="or_3"/>
  </BehaviorTree>
</root>
"#,
    )
    .expect("write");
    let o = errand(&["import", "btcpp", xml.to_str().expect("UTF-8")]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let yaml = text(&o.stdout);
    for want in [
        "mission: Main",
        "  n: { type: any }",
        "retry:",
        "times: 3",
        "after: 1500ms",
        "wait: 250ms",
        "invert:",
        "reactive_fallback:",
        "condition: \"n == 0\"",
        "when: \"n > 2\"",
        "success: 1",
        "failure: 2",
        "for: 100ms",
        "navigate: { to: or_3 }",
        "name: all",
    ] {
        assert!(yaml.contains(want), "no {want:?} in:\n{yaml}");
    }
    // Refused by name and line.
    std::fs::write(
        &xml,
        "<root BTCPP_format=\"4\">\n  <BehaviorTree ID=\"M\">\n    <Sequence>\n      <SaySomething message=\"hi\"/>\n    </Sequence>\n  </BehaviorTree>\n</root>\n",
    )
    .expect("write");
    let o = errand(&["import", "btcpp", xml.to_str().expect("UTF-8")]);
    assert_eq!(o.status.code(), Some(1));
    let err = text(&o.stderr)
        .split_whitespace()
        .filter(|w| *w != "│")
        .collect::<Vec<_>>()
        .join(" ");
    assert!(
        err.contains("t.xml:4: a node errand does not have: `SaySomething` (line 4)"),
        "{err}"
    );
}

/// #36: BT.CPP's include test trees follow their `<include path>`s (`../` within the tree of the
/// file imported), a file of several trees takes `--tree`, and every node errand does not
/// have is listed at once.
#[test]
fn includes_are_followed_trees_chosen_and_every_unknown_node_listed_at_once() {
    let trees = support::shared_data("bt_xml/btcpp/files/tests/trees");
    let run = |args: &[&str]| {
        let o = errand(args);
        // The report's words, its frame and wrapping left out.
        let err: String = text(&o.stderr)
            .split_whitespace()
            .filter(|w| *w != "│")
            .collect::<Vec<_>>()
            .join(" ");
        (o.status.code(), text(&o.stdout), err)
    };
    for f in [
        "parent_include_child.xml",
        "parent_include_child_include_child.xml",
        "parent_include_child_include_sibling.xml",
        "parent_include_child_include_parent.xml",
    ] {
        let p = trees.join(f);
        let (code, yaml, err) = run(&["import", "btcpp", p.to_str().unwrap()]);
        assert_eq!(code, Some(0), "{f}: {err}");
        // The included trees are inlined: no SubTree is left, their leaves are there.
        assert!(yaml.starts_with("mission: "), "{f}:\n{yaml}");
        assert!(yaml.matches("wait: 0s").count() >= 2, "{f}:\n{yaml}");
    }
    // Imported on its own, a child that includes `../` leaves the directory it was given in.
    let child = trees.join("child/child_include_parent.xml");
    let (code, _, err) = run(&["import", "btcpp", child.to_str().unwrap()]);
    assert_eq!(code, Some(1));
    let one = err.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(one.contains("child_include_parent.xml:2:"), "{one}");
    assert!(one.contains("--allow-outside"), "{one}");
    let (code, _, err) = run(&[
        "--allow-outside",
        "import",
        "btcpp",
        child.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{err}");

    // Several trees: which one is asked for, and `--tree` chooses.
    let dir = tempfile::tempdir().unwrap();
    let two = dir.path().join("two.xml");
    std::fs::write(
        &two,
        "<root BTCPP_format=\"4\">\n  <BehaviorTree ID=\"First\"><Sleep msec=\"100\"/></BehaviorTree>\n  <BehaviorTree ID=\"Second\"><AlwaysSuccess/></BehaviorTree>\n</root>\n",
    )
    .unwrap();
    let (code, _, err) = run(&["import", "btcpp", two.to_str().unwrap()]);
    assert_eq!(code, Some(1));
    let one = err.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(
        one.contains("`First`, `Second`") && one.contains("--tree"),
        "{one}"
    );
    let (code, yaml, err) = run(&["import", "btcpp", two.to_str().unwrap(), "--tree", "Second"]);
    assert_eq!(code, Some(0), "{err}");
    assert!(yaml.starts_with("mission: Second"), "{yaml}");
    let (code, _, err) = run(&["import", "btcpp", two.to_str().unwrap(), "--tree", "Third"]);
    assert_eq!(code, Some(1));
    assert!(err.contains("no such tree"), "{err}");

    // The crossing-door example: its five custom nodes, each with its line, in one message.
    let door = support::shared_data("bt_xml/btcpp/examples_embedded/t05_crossdoor__L13.xml");
    let (code, _, err) = run(&["import", "btcpp", door.to_str().unwrap()]);
    assert_eq!(code, Some(1));
    let one = err.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(one.contains("5 nodes errand does not have"), "{one}");
    for (n, l) in [
        ("IsDoorClosed", 7),
        ("PassThroughDoor", 11),
        ("OpenDoor", 17),
        ("PickLock", 19),
        ("SmashDoor", 21),
    ] {
        assert!(one.contains(&format!("`{n}` (line {l})")), "{n}: {one}");
    }
}

#[test]
fn the_map_in_docs_import_md_loads_and_maps_what_it_says() {
    let page = std::fs::read_to_string(root().join("docs/import.md")).expect("docs/import.md");
    let start = page.find("```yaml\n# robot.yaml").expect("the map example") + "```yaml\n".len();
    let end = start + page[start..].find("```").expect("its end");
    let dir = tempfile::tempdir().expect("a temp dir");
    let map = dir.path().join("robot.yaml");
    std::fs::write(&map, &page[start..end]).expect("write");
    let xml = r#"<root BTCPP_format="4"><BehaviorTree ID="T"><Sequence>
      <RecoveryNode number_of_retries="2">
        <MoveBase goal="1;2;0.5" timeout="30" planner_id="x"/>
        <RateController hz="1"><ClearCostmap service_name="c"/></RateController>
      </RecoveryNode>
      <ThinkWhatToSay text="{words}"/>
      <SaySomething message="{words}"/>
      <Script code="c := RED"/>
    </Sequence></BehaviorTree></root>"#;
    let f = dir.path().join("t.xml");
    std::fs::write(&f, xml).expect("write");
    let o = errand(&[
        "import",
        "btcpp",
        f.to_str().unwrap(),
        "--map",
        map.to_str().unwrap(),
    ]);
    let yaml = text(&o.stdout);
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        yaml.contains("- navigate: { to: [1, 2, 0.5], timeout: 30s }"),
        "{yaml}"
    );
    assert!(yaml.contains("- recovery:\n          retries: 2"), "{yaml}");
    assert!(yaml.contains("- log: { message: \"{words}\" }"), "{yaml}");
    assert!(yaml.contains("words: { type: any }"), "{yaml}");
    assert!(yaml.contains("c = 1"), "{yaml}");
    assert!(
        yaml.contains("`ClearCostmap` succeeds: errand keeps no costmap"),
        "{yaml}"
    );
}

#[test]
fn errands_new_nodes_go_export_import_export_unchanged() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let m = dir.path().join("n.yaml");
    std::fs::write(
        &m,
        "mission: newnodes\nblackboard: { n: 0, flag: false }\ntree:\n  sequence:\n    - sequence_with_memory: [ { script: \"n += 1\" }, { wait: 1s } ]\n    - if_then_else: [ { condition: flag }, { log: a }, { log: b } ]\n    - while_do_else: [ { condition: \"!flag\" }, { wait: 1s } ]\n    - run_once: { then_skip: false, do: { log: once } }\n    - parallel_all: { failure: 1, do: [ { wait: 1s }, { wait: 2s } ] }\n    - recovery: { retries: 2, do: [ { condition: \"n > 0\" }, { script: \"n += 1\" } ] }\n",
    )
    .expect("write");
    let ward = root().join("locations.yaml");
    let ward = ward.to_str().unwrap();
    let o = errand(&[
        "--locations",
        ward,
        "tree",
        "--format",
        "btcpp",
        m.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let xml = dir.path().join("n.xml");
    std::fs::write(&xml, &o.stdout).expect("write");
    for tag in [
        "SequenceWithMemory",
        "IfThenElse",
        "WhileDoElse",
        "RunOnce",
        "ParallelAll",
        "Recovery",
    ] {
        assert!(
            text(&o.stdout).contains(&format!("<{tag}")),
            "{tag}: {}",
            text(&o.stdout)
        );
    }
    let back = dir.path().join("back.yaml");
    let i = errand(&[
        "import",
        "btcpp",
        xml.to_str().unwrap(),
        "--out",
        back.to_str().unwrap(),
    ]);
    assert!(i.status.success(), "{}", text(&i.stderr));
    let o2 = errand(&[
        "--locations",
        ward,
        "tree",
        "--format",
        "btcpp",
        back.to_str().unwrap(),
    ]);
    assert_eq!(text(&o.stdout), text(&o2.stdout));
}

#[test]
fn hostile_trees_are_refused_not_a_stack_overflow_nor_an_explosion() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let run = |name: &str, xml: String| {
        let f = dir.path().join(name);
        std::fs::write(&f, xml).expect("write");
        let o = errand(&["import", "btcpp", f.to_str().unwrap()]);
        let err = text(&o.stderr).replace('│', " ");
        let err = err.split_whitespace().collect::<Vec<_>>().join(" ");
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert!(
            !err.contains("overflow") && !err.contains("panicked"),
            "{name}: {err}"
        );
        err
    };
    let nest = |n: usize| {
        format!(
            "<root BTCPP_format=\"4\"><BehaviorTree ID=\"T\">{}<AlwaysSuccess/>{}</BehaviorTree></root>",
            "<Inverter>".repeat(n),
            "</Inverter>".repeat(n)
        )
    };
    // 200,000 deep overflowed the XML parser's stack: refused before it parses.
    assert!(run("deep.xml", nest(200_000)).contains("nest more than 1000 deep"));
    assert!(run("deeper.xml", nest(150)).contains("nests more than 100 nodes deep"));
    // Each subtree used twice by the one above it: 2^25 nodes inlined.
    let mut xml = String::from("<root BTCPP_format=\"4\" main_tree_to_execute=\"T0\">");
    for k in 0..25 {
        xml.push_str(&format!(
            "<BehaviorTree ID=\"T{k}\"><Sequence><SubTree ID=\"T{n}\"/><SubTree ID=\"T{n}\"/></Sequence></BehaviorTree>",
            n = k + 1
        ));
    }
    xml.push_str("<BehaviorTree ID=\"T25\"><AlwaysSuccess/></BehaviorTree></root>");
    assert!(run("wide.xml", xml).contains("more than 20000 nodes"));
}
