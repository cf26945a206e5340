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
    assert!(files.len() >= 50, "only {} trees found", files.len());
    let (mut imported, mut refused) = (0, 0);
    for f in &files {
        let shown = f.display().to_string();
        let o = errand(&["import", "btcpp", &shown]);
        let err = text(&o.stderr);
        assert!(!err.contains("panicked"), "{shown}: {err}");
        match o.status.code() {
            Some(0) => {
                imported += 1;
                // What came out is a mission errand checks (without a ward).
                let yaml = text(&o.stdout);
                assert!(yaml.starts_with("mission: "), "{shown}:\n{yaml}");
            }
            Some(1) => {
                refused += 1;
                let one_line = err.split_whitespace().collect::<Vec<_>>().join(" ");
                let name = f.file_name().and_then(|n| n.to_str()).unwrap_or("");
                // The reason names the file and, past a parse, the line.
                assert!(one_line.contains(name), "{shown}: no file in {err}");
                assert!(
                    one_line.contains("errand::import::btcpp")
                        || one_line.contains("errand::import::read"),
                    "{shown}: {err}"
                );
            }
            other => panic!("{shown}: exit {other:?}: {err}"),
        }
    }
    println!(
        "of {} trees, {imported} import and {refused} are refused (a custom node errand has no \
         action for, port remapping, a file that is not XML, ...)",
        files.len()
    );
    assert!(imported >= 1);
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
