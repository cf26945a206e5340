//! The reliability campaign's defects (issue #15), one test each, through the command line as a
//! technician meets them: outputs that destroyed inputs, panics, messages, unbounded inputs,
//! paths that left the ward.

mod support;
use support::{errand_in, root};

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_errand");

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A ward of its own in a temporary directory: the demo ward's map and locations, no templates
/// (the patrol does not look at trays), and the patrol mission.
fn temp_ward(name: &str) -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::Builder::new()
        .prefix(&format!("errand-defects-{name}-"))
        .tempdir()
        .unwrap();
    let d = tmp.path().to_path_buf();
    std::fs::create_dir_all(d.join("maps")).unwrap();
    for f in ["maps/ward.yaml", "maps/ward.pgm", "missions/patrol.yaml"] {
        std::fs::create_dir_all(d.join(f).parent().unwrap()).unwrap();
        std::fs::copy(root().join(f), d.join(f)).unwrap();
    }
    let locations = std::fs::read_to_string(root().join("locations.yaml"))
        .unwrap()
        .replace("templates: templates/\n", "");
    std::fs::write(d.join("locations.yaml"), locations).unwrap();
    (tmp, d)
}

fn no_panic(o: &Output) {
    let e = stderr(o);
    assert!(!e.contains("panicked"), "{e}");
    assert_ne!(o.status.code(), Some(101), "{e}");
}

#[test]
fn a_trace_or_picture_never_overwrites_an_input() {
    let (_t, d) = temp_ward("overwrite");
    let before = std::fs::read(d.join("locations.yaml")).unwrap();
    for (flag, target) in [
        ("--trace", "locations.yaml"),
        ("--trace", "missions/patrol.yaml"),
        ("--png", "maps/ward.pgm"),
        ("--png", "maps/ward.yaml"),
    ] {
        let o = errand_in(&d, &["run", "missions/patrol.yaml", flag, target]);
        assert_eq!(o.status.code(), Some(2), "{flag} {target}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains("which this command reads") || e.contains("does not write over it"),
            "{e}"
        );
    }
    assert_eq!(std::fs::read(d.join("locations.yaml")).unwrap(), before);
    assert_eq!(
        std::fs::read(d.join("maps/ward.pgm")).unwrap(),
        std::fs::read(root().join("maps/ward.pgm")).unwrap()
    );
    // Any other file that is not a trace is not written over either.
    std::fs::write(d.join("notes.txt"), "keep me").unwrap();
    let o = errand_in(&d, &["run", "missions/patrol.yaml", "--trace", "notes.txt"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("is not a trace"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(d.join("notes.txt")).unwrap(),
        "keep me"
    );
    // A trace over an earlier trace is fine.
    let o = errand_in(&d, &["run", "missions/patrol.yaml", "--trace", "t.jsonl"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = errand_in(&d, &["run", "missions/patrol.yaml", "--trace", "t.jsonl"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_trace_that_cannot_be_written_fails_the_run() {
    let (_t, d) = temp_ward("full");
    let o = errand_in(&d, &["run", "missions/patrol.yaml", "--trace", "/dev/full"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("writing the trace failed"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_closed_stdout_is_an_exit_code_not_a_panic() {
    let (_t, d) = temp_ward("pipe");
    let mut child = Command::new(BIN)
        .args(["run", "missions/patrol.yaml", "--trace", "/dev/stdout"])
        .current_dir(&d)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Read one line, then close the pipe (`| head -1`).
    let mut out = child.stdout.take().unwrap();
    let mut first = [0u8; 64];
    let n = std::io::Read::read(&mut out, &mut first).unwrap();
    assert!(n > 0);
    drop(out);
    let o = child.wait_with_output().unwrap();
    no_panic(&o);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("Broken pipe"), "{}", stderr(&o));
}

#[test]
fn a_problem_past_column_65535_is_reported_not_panicked() {
    let (_t, d) = temp_ward("wide");
    let wide = format!(
        "mission: m\ntree:\n  sequence: [{}bogus: 1]\n",
        "wait: 1s, ".repeat(7000)
    );
    std::fs::write(d.join("wide.yaml"), wide).unwrap();
    for cmd in ["check", "tree", "run"] {
        let o = errand_in(&d, &[cmd, "wide.yaml"]);
        no_panic(&o);
        assert_eq!(o.status.code(), Some(1), "{cmd}");
        assert!(
            stderr(&o).contains("wide.yaml:3:70014"),
            "{cmd}: {}",
            stderr(&o)
        );
    }
    // The same in the ward's own file.
    let loc = std::fs::read_to_string(d.join("locations.yaml")).unwrap();
    let loc = loc.replace(
        "robot: { radius_m: 0.25, dock: dock }",
        &format!(
            "robot: {{ radius_m: 0.25,{} dock: dock, bogus: 1 }}",
            " ".repeat(70_000)
        ),
    );
    std::fs::write(d.join("locations.yaml"), loc).unwrap();
    let o = errand_in(&d, &["check", "missions/patrol.yaml"]);
    no_panic(&o);
    assert_eq!(o.status.code(), Some(1));
}

#[test]
fn bare_carriage_returns_are_line_ends() {
    let (_t, d) = temp_ward("cr");
    std::fs::write(
        d.join("cr.yaml"),
        "mission: m\rtree:\r  sequence:\r    - wait: 1s\r    - bogus: 2\r",
    )
    .unwrap();
    let o = errand_in(&d, &["check", "cr.yaml"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("cr.yaml:5:7"), "{}", stderr(&o));
}

#[test]
fn templates_generate_does_not_replace_a_library_unasked() {
    let tmp = tempfile::tempdir().unwrap();
    let o = errand_in(tmp.path(), &["templates", "generate"]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "--out is required: {}",
        stderr(&o)
    );
    std::fs::write(tmp.path().join("library.yaml"), "instruments: []\n").unwrap();
    let o = errand_in(tmp.path(), &["templates", "generate", "--out", "."]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("already holds a template library"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("library.yaml")).unwrap(),
        "instruments: []\n"
    );
}

#[test]
fn a_missing_template_library_fails_the_check_before_the_robot_moves() {
    let (_t, d) = temp_ward("notemplates");
    let loc = std::fs::read_to_string(d.join("locations.yaml")).unwrap();
    std::fs::write(
        d.join("locations.yaml"),
        loc.replace(
            "map: maps/ward.yaml\n",
            "map: maps/ward.yaml\ntemplates: nowhere/\n",
        ),
    )
    .unwrap();
    let o = errand_in(&d, &["check", "missions/patrol.yaml"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("template library"), "{}", stderr(&o));
    assert!(stderr(&o).contains("is missing"), "{}", stderr(&o));
    let o = errand_in(&d, &["run", "missions/patrol.yaml", "--json"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(o.stdout.is_empty(), "the run never started");
}

/// Runs errand in `dir` with an environment variable set.
fn errand_env(dir: &Path, env: (&str, &str), args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .env(env.0, env.1)
        .output()
        .unwrap()
}

fn quick(o: &Output, t0: std::time::Instant, says: &str) {
    no_panic(o);
    assert!(
        t0.elapsed() < std::time::Duration::from_secs(20),
        "took {:?}",
        t0.elapsed()
    );
    assert!(matches!(o.status.code(), Some(1 | 2)), "{}", stderr(o));
    let e = stderr(o).split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(e.contains(says), "expected `{says}` in: {e}");
}

#[test]
fn endless_and_oversized_inputs_are_refused_with_the_limit() {
    let (_t, d) = temp_ward("limits");
    let t0 = std::time::Instant::now();
    // Devices, pipes and directories are not files.
    let o = errand_in(&d, &["check", "/dev/zero"]);
    quick(&o, t0, "not a regular file");
    let fifo = d.join("fifo.yaml");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let o = errand_in(&d, &["check", "fifo.yaml"]);
    quick(&o, t0, "not a regular file");
    // `check DIR` checks the missions in it; a directory where a file is expected is an error.
    let o = errand_in(&d, &["tree", "maps"]);
    quick(&o, t0, "is a directory");
    let o = errand_in(&d, &["check", "maps"]);
    quick(&o, t0, "holds no mission");
    let o = errand_in(
        &d,
        &["run", "missions/patrol.yaml", "--scenario", "/dev/zero"],
    );
    quick(&o, t0, "not a regular file");
    let o = errand_in(
        &d,
        &["--locations", "/dev/zero", "check", "missions/patrol.yaml"],
    );
    quick(&o, t0, "not a regular file");
    // A file past the size limit, which a user may raise.
    let big = format!(
        "mission: m\ndoc: \"{}\"\ntree:\n  wait: 1s\n",
        "x".repeat(1_200_000)
    );
    std::fs::write(d.join("big.yaml"), big).unwrap();
    let o = errand_env(&d, ("ERRAND_MAX_INPUT_MB", "1"), &["check", "big.yaml"]);
    quick(&o, t0, "more than the 1 MB errand reads");
    let o = errand_env(&d, ("ERRAND_MAX_INPUT_MB", "2"), &["check", "big.yaml"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn maps_are_bounded_in_cells_resolution_and_robot_size() {
    let (_t, d) = temp_ward("maps");
    let t0 = std::time::Instant::now();
    let map = std::fs::read_to_string(d.join("maps/ward.yaml")).unwrap();
    for res in ["0.00005", "1e-300"] {
        std::fs::write(
            d.join("maps/ward.yaml"),
            map.replace("resolution: 0.05", &format!("resolution: {res}")),
        )
        .unwrap();
        let o = errand_in(&d, &["check", "missions/patrol.yaml"]);
        quick(&o, t0, "from 0.001 to 100 m");
    }
    std::fs::write(d.join("maps/ward.yaml"), &map).unwrap();
    // A small PNG that unpacks into a picture far larger than any floor.
    image::GrayImage::from_pixel(12_000, 12_000, image::Luma([255]))
        .save(d.join("maps/huge.png"))
        .unwrap();
    assert!(std::fs::metadata(d.join("maps/huge.png")).unwrap().len() < 2_000_000);
    std::fs::write(
        d.join("maps/huge.yaml"),
        "image: huge.png\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n",
    )
    .unwrap();
    let o = errand_in(
        &d,
        &[
            "plan",
            "--map",
            "maps/huge.yaml",
            "--from",
            "1,1",
            "--to",
            "2,2",
        ],
    );
    quick(&o, t0, "12000×12000 pixels");
    // The robot's radius against the cells.
    let o = errand_in(
        &d,
        &["plan", "--from", "dock", "--to", "or_3", "--radius", "5000"],
    );
    quick(&o, t0, "at most 100");
    // Drawings.
    std::fs::write(d.join("drawing.txt"), "####\n#..#\n####\n").unwrap();
    for (scale, says) in [
        (&["--cell", "1e300"][..], "more than the 25 million"),
        (
            &["--cell", "1000", "--resolution", "0.001"][..],
            "more than the 25 million",
        ),
        (&["--resolution", "0"][..], "at least 0.001"),
    ] {
        let mut args = vec!["map", "from-text", "drawing.txt", "--out", "m.yaml"];
        args.extend_from_slice(scale);
        let o = errand_in(&d, &args);
        quick(&o, t0, says);
    }
}

#[test]
fn pictures_and_searches_are_bounded() {
    let (_t, d) = temp_ward("pictures");
    let t0 = std::time::Instant::now();
    let o = errand_in(
        &d,
        &[
            "scene",
            "generate",
            "--templates",
            &root().join("templates").to_string_lossy(),
            "--out",
            "s",
            "--width",
            "100000",
            "--height",
            "100000",
        ],
    );
    quick(&o, t0, "64 to 8000 pixels");
    image::GrayImage::from_pixel(2000, 2000, image::Luma([90]))
        .save(d.join("plain.png"))
        .unwrap();
    let o = errand_in(
        &d,
        &["circles", "plain.png", "--min-r", "1", "--max-r", "4096"],
    );
    quick(&o, t0, "more than the 4e9");
    // A picture cut short, and a 0×0 BMP.
    let bytes = std::fs::read(d.join("plain.png")).unwrap();
    std::fs::write(d.join("cut.png"), &bytes[..bytes.len() / 3]).unwrap();
    let o = errand_in(&d, &["barcodes", "cut.png"]);
    quick(&o, t0, "cut.png");
    assert!(
        !stderr(&o).contains("failed to fill whole buffer"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_non_utf8_ward_is_pointed_at() {
    let (_t, d) = temp_ward("latin1");
    let mut loc = std::fs::read(d.join("locations.yaml")).unwrap();
    let at = loc.windows(5).position(|w| w == b"or_1:").unwrap();
    loc.splice(at..at + 1, [0xF6u8]); // `ö` in Latin-1
    std::fs::write(d.join("locations.yaml"), &loc).unwrap();
    let o = errand_in(&d, &["check", "missions/patrol.yaml"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("not UTF-8 text (byte 0xF6)"), "{e}");
    assert!(e.contains("locations.yaml:"), "with its line: {e}");
}

#[test]
fn yaml_limits_and_extra_documents_are_said_plainly() {
    let (_t, d) = temp_ward("yamlwords");
    let many = format!(
        "mission: m\ntree:\n  sequence:\n{}",
        "    - wait: 1s\n".repeat(90_000)
    );
    let deep = format!("mission: m\ntree: {}{}\n", "[".repeat(250), "]".repeat(250));
    let multi = "mission: a\ntree: {wait: 1s}\n---\nmission: b\ntree: {wait: 1s}\n";
    for (name, text, says) in [
        ("many.yaml", many.as_str(), "more than 250000 YAML values"),
        ("deep.yaml", deep.as_str(), "nests deeper than 200 levels"),
        ("multi.yaml", multi, "more than one YAML document"),
    ] {
        std::fs::write(d.join(name), text).unwrap();
        let o = errand_in(&d, &["check", name]);
        assert_eq!(o.status.code(), Some(1));
        let e = stderr(&o);
        assert!(e.contains(says), "{name}: {e}");
        assert!(
            !e.contains("budget breached") && !e.contains("from_str_multiple"),
            "{e}"
        );
    }
    let o = errand_env(
        &d,
        ("ERRAND_MAX_YAML_NODES", "1000000"),
        &["check", "many.yaml"],
    );
    assert!(!stderr(&o).contains("YAML values"), "{}", stderr(&o));
}

#[test]
fn paths_in_data_files_stay_in_their_directory_and_nothing_else_is_shown() {
    let (_t, d) = temp_ward("paths");
    // A secret beside the ward, not in it.
    let secret_dir = tempfile::tempdir().unwrap();
    let secret = secret_dir.path().join("shadow");
    std::fs::write(&secret, "root:$6$very-secret-hash:19000:0:99999:7:::\n").unwrap();
    let loc = std::fs::read_to_string(d.join("locations.yaml")).unwrap();
    let rel = pathdiff(&secret, &d);
    std::fs::write(
        d.join("locations.yaml"),
        loc.replace("map: maps/ward.yaml", &format!("map: {rel}")),
    )
    .unwrap();
    let o = errand_in(&d, &["check", "missions/patrol.yaml"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("leads") && e.contains("outside"), "{e}");
    assert!(!e.contains("very-secret-hash"), "{e}");
    assert!(e.contains("--allow-outside"), "{e}");
    // A symbolic link out is the same.
    std::os::unix::fs::symlink(&secret, d.join("maps/link.yaml")).unwrap();
    std::fs::write(
        d.join("locations.yaml"),
        loc.replace("map: maps/ward.yaml", "map: maps/link.yaml"),
    )
    .unwrap();
    let o = errand_in(&d, &["check", "missions/patrol.yaml"]);
    assert!(stderr(&o).contains("outside"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("very-secret-hash"), "{}", stderr(&o));
    std::fs::write(d.join("locations.yaml"), &loc).unwrap();
    // A map image, and a subtree, leaving their directories.
    std::fs::write(
        d.join("maps/escape.yaml"),
        format!("image: {}\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.25\n", pathdiff(&secret, &d.join("maps"))),
    )
    .unwrap();
    let o = errand_in(
        &d,
        &[
            "plan",
            "--map",
            "maps/escape.yaml",
            "--from",
            "1,1",
            "--to",
            "2,2",
        ],
    );
    assert!(stderr(&o).contains("outside"), "{}", stderr(&o));
    std::fs::create_dir_all(d.join("missions/sub")).unwrap();
    std::fs::write(
        d.join("missions/sub/m.yaml"),
        format!(
            "mission: m\ntree:\n  subtree: {}\n",
            pathdiff(&secret, &d.join("missions/sub"))
        ),
    )
    .unwrap();
    let o = errand_in(&d, &["check", "missions/sub/m.yaml"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("outside"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("very-secret-hash"), "{}", stderr(&o));
    // Inside is fine: a subtree in a sibling directory of the root mission's tree.
    std::fs::write(
        d.join("missions/sub/ok.yaml"),
        "mission: ok\ntree:\n  subtree: ../patrol.yaml\n",
    )
    .unwrap();
    let o = errand_in(&d, &["check", "missions/sub/ok.yaml"]);
    assert!(
        stderr(&o).contains("outside"),
        "the root's directory is missions/sub: {}",
        stderr(&o)
    );
    // And the user may allow it.
    let o = errand_in(&d, &["--allow-outside", "check", "missions/sub/ok.yaml"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// `to` relative to `from` (both absolute), with as many `..` as it takes.
fn pathdiff(to: &Path, from: &Path) -> String {
    let to = std::fs::canonicalize(to).unwrap();
    let from = std::fs::canonicalize(from).unwrap();
    let common = to
        .components()
        .zip(from.components())
        .take_while(|(a, b)| a == b)
        .count();
    let ups = from.components().count() - common;
    let mut out: Vec<String> = vec!["..".to_string(); ups];
    out.extend(
        to.components()
            .skip(common)
            .map(|c| c.as_os_str().to_string_lossy().into_owned()),
    );
    out.join("/")
}
