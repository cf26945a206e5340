//! `errand lsp` driven as an editor drives it: a real process over stdio, JSON-RPC with
//! `Content-Length` framing, `initialize`, `didOpen`, `didChange`, `completion`, `hover`,
//! `definition`, `shutdown` and `exit`, and broken documents that must not bring it down.

mod support;
use support::root;

use std::time::Duration;

use serde_json::{Value, json};

#[path = "support/lsp_client.rs"]
mod lsp_client;
use lsp_client::Client;

fn uri(rel: &str) -> String {
    format!("file://{}", root().join(rel).display())
}

fn at(uri: &str, line: u32, character: u32) -> Value {
    json!({"textDocument": {"uri": uri}, "position": {"line": line, "character": character}})
}

fn labels(result: &Value) -> Vec<String> {
    result["items"]
        .as_array()
        .expect("completion items")
        .iter()
        .map(|i| i["label"].as_str().unwrap_or("").to_string())
        .collect()
}

const BROKEN: &str = "mission: probe
params:
  pause: { type: duration, default: 2s, doc: how long to stay }
tree:
  sequence:
    - navigat: or_3
    - navigate: or9
    - wait: $pause
";

const FIXED: &str = "mission: probe
params:
  pause: { type: duration, default: 2s, doc: how long to stay }
tree:
  sequence:
    - navigate: sterile_store
    - identify: { item: scissors-mayo }
    - wait: $pause
    - navigate: { to: o }
    - \n";

#[test]
fn an_editor_session_gets_diagnostics_completion_hover_and_definitions() {
    let mut c = Client::start_at(env!("CARGO_BIN_EXE_errand"));
    let init = c.request(
        "initialize",
        json!({"processId": null, "rootUri": uri(""), "capabilities": {}}),
    );
    assert_eq!(init["capabilities"]["hoverProvider"], true);
    assert_eq!(init["capabilities"]["definitionProvider"], true);
    assert!(init["capabilities"]["completionProvider"].is_object());
    c.notify("initialized", json!({}));

    // Open a broken mission: both problems, as `check` reports them, at their places.
    let doc = uri("missions/probe_from_the_editor.yaml");
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": doc, "languageId": "yaml", "version": 1, "text": BROKEN}}),
    );
    let diags = c.diagnostics_for(&doc);
    let codes: Vec<&str> = diags
        .iter()
        .map(|d| d["code"].as_str().unwrap_or(""))
        .collect();
    assert_eq!(
        codes,
        [
            "errand::mission::unknown_node",
            "errand::mission::unknown_location"
        ],
        "{diags:?}"
    );
    assert_eq!(
        diags[0]["range"]["start"],
        json!({"line": 5, "character": 6})
    );
    assert_eq!(
        diags[0]["range"]["end"],
        json!({"line": 5, "character": 13})
    );
    assert!(
        diags[0]["message"]
            .as_str()
            .is_some_and(|m| m.contains("help: did you mean `navigate`?")),
        "{}",
        diags[0]
    );
    assert_eq!(
        diags[1]["range"]["start"],
        json!({"line": 6, "character": 16})
    );

    // Fix it: the problems go away.
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": doc, "version": 2}, "contentChanges": [{"text": FIXED.replace("    - navigate: { to: o }\n    - \n", "")}]}),
    );
    assert_eq!(c.diagnostics_for(&doc), Vec::<Value>::new());
    c.notify(
        "textDocument/didChange",
        json!({"textDocument": {"uri": doc, "version": 3}, "contentChanges": [{"text": FIXED}]}),
    );
    let _ = c.diagnostics_for(&doc);

    // Completion: locations from the ward, nodes in a list, $parameters, arguments, enums.
    let places = labels(&c.request("textDocument/completion", at(&doc, 8, 23)));
    for l in ["or_1", "or_2", "or_3", "dock", "central_supply"] {
        assert!(
            places.contains(&l.to_string()),
            "{l} not offered: {places:?}"
        );
    }
    let nodes = labels(&c.request("textDocument/completion", at(&doc, 9, 6)));
    for n in ["sequence", "retry", "navigate", "identify", "pick"] {
        assert!(nodes.contains(&n.to_string()), "{n} not offered: {nodes:?}");
    }
    let items = labels(&c.request("textDocument/completion", at(&doc, 6, 24)));
    assert!(items.contains(&"scissors-mayo".to_string()), "{items:?}");
    let refs = labels(&c.request("textDocument/completion", at(&doc, 7, 13)));
    assert!(refs.contains(&"$pause".to_string()), "{refs:?}");
    let args = labels(&c.request("textDocument/completion", at(&doc, 8, 18)));
    assert!(args.contains(&"to".to_string()), "{args:?}");
    let types = labels(&c.request("textDocument/completion", at(&doc, 2, 17)));
    assert!(types.contains(&"duration".to_string()), "{types:?}");
    let keys = labels(&c.request("textDocument/completion", at(&doc, 10, 0)));
    assert!(keys.contains(&"on_halt".to_string()), "{keys:?}");

    // Hover: a node's semantics and arguments, a location's pose and kind, an instrument.
    let h = c.request("textDocument/hover", at(&doc, 5, 9));
    let text = h["contents"]["value"].as_str().unwrap_or("");
    assert!(
        text.contains("**navigate**") && text.contains("`to`"),
        "{text}"
    );
    let h = c.request("textDocument/hover", at(&doc, 5, 18));
    let text = h["contents"]["value"].as_str().unwrap_or("");
    assert!(
        text.contains("**sterile_store**: source at [21.25, 9.75"),
        "{text}"
    );
    let h = c.request("textDocument/hover", at(&doc, 6, 28));
    let text = h["contents"]["value"].as_str().unwrap_or("");
    assert!(
        text.contains("**scissors-mayo**") && text.contains("sides: front, back"),
        "{text}"
    );
    let h = c.request("textDocument/hover", at(&doc, 7, 14));
    let text = h["contents"]["value"].as_str().unwrap_or("");
    assert!(text.contains("`$pause`: parameter"), "{text}");

    // Go to definition: a $parameter to its declaration, a location to locations.yaml.
    let d = c.request("textDocument/definition", at(&doc, 7, 14));
    assert_eq!(d["uri"], doc);
    assert_eq!(d["range"]["start"], json!({"line": 2, "character": 2}));
    let d = c.request("textDocument/definition", at(&doc, 5, 18));
    assert_eq!(d["uri"], uri("locations.yaml"));
    let ward = std::fs::read_to_string(root().join("locations.yaml")).expect("the ward");
    let line = ward
        .lines()
        .position(|l| l.trim_start().starts_with("sterile_store:"))
        .expect("sterile_store in the ward");
    assert_eq!(d["range"]["start"]["line"], line);

    // A subtree's file.
    let sub = uri("tests/cases/with_a_subtree.yaml");
    let text = "mission: s\ntree:\n  subtree: { file: helpers/deliver_one.yaml }\n";
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": sub, "languageId": "yaml", "version": 1, "text": text}}),
    );
    let _ = c.diagnostics_for(&sub);
    let d = c.request("textDocument/definition", at(&sub, 2, 24));
    assert_eq!(d["uri"], uri("tests/cases/helpers/deliver_one.yaml"));

    // Shut down cleanly.
    let r = c.request("shutdown", Value::Null);
    assert_eq!(r, Value::Null);
    c.notify("exit", Value::Null);
    let status = c.child.wait().expect("the server exits");
    assert!(status.success(), "{status}");
}

#[test]
fn a_subtree_file_completes_to_errands_library() {
    let mut c = Client::start_at(env!("CARGO_BIN_EXE_errand"));
    c.request(
        "initialize",
        json!({"processId": null, "rootUri": uri(""), "capabilities": {}}),
    );
    c.notify("initialized", json!({}));
    let doc = uri("missions/library_from_the_editor.yaml");
    let text = "mission: lib\ntree:\n  sequence:\n    - subtree: { file:  }\n";
    c.notify(
        "textDocument/didOpen",
        json!({"textDocument": {"uri": doc, "languageId": "yaml", "version": 1, "text": text}}),
    );
    let _ = c.diagnostics_for(&doc);
    let r = c.request("textDocument/completion", at(&doc, 3, 23));
    let offered = labels(&r);
    for l in ["errand:take", "errand:clear_tray"] {
        assert!(
            offered.contains(&l.to_string()),
            "{l} not offered: {offered:?}"
        );
    }
    // Each with the subtree's own `doc:` line.
    let take = r["items"]
        .as_array()
        .unwrap()
        .iter()
        .find(|i| i["label"] == "errand:take")
        .unwrap();
    assert!(take.to_string().contains("digging it out"), "{take}");
}

#[test]
fn broken_documents_never_bring_the_server_down() {
    let mut c = Client::start_at(env!("CARGO_BIN_EXE_errand"));
    c.request(
        "initialize",
        json!({"processId": null, "rootUri": uri(""), "capabilities": {}}),
    );
    c.notify("initialized", json!({}));
    let doc = uri("missions/broken_in_the_editor.yaml");
    let wide = format!("mission: w\ntree:\n  log: \"{}\"\n", "x".repeat(200_000));
    let deep = format!("mission: d\ntree: {}\n", "[".repeat(5000));
    let texts = [
        "",
        "mission:",
        "mission: m\ntree:\n  sequence:\n    - navigate: { to: \"or_3\n",
        "mission: m\ntree:\n\tsequence: [\n",
        "\u{0}\u{1}\u{7f}mission: m\r\rtree: {{{{",
        "mission: m\ntree:\n  - - - - - :\n    : : :\n",
        "mission: m\nparams:\n  a: { type: \ntree:\n  wait: $",
        "mission: é🦀\ntree:\n  log: \"é🦀\u{200d}\"\n  navigate: { to: 🦀 }\n",
        wide.as_str(),
        deep.as_str(),
    ];
    for (v, text) in texts.iter().enumerate() {
        if v == 0 {
            c.notify(
                "textDocument/didOpen",
                json!({"textDocument": {"uri": doc, "languageId": "yaml", "version": 1, "text": text}}),
            );
        } else {
            c.notify(
                "textDocument/didChange",
                json!({"textDocument": {"uri": doc, "version": v + 1}, "contentChanges": [{"text": text}]}),
            );
        }
        // Every kind of question, at places inside, at the edges and past the end.
        for (line, ch) in [
            (0, 0),
            (1, 3),
            (2, 9),
            (3, 2),
            (0, 999),
            (50, 1),
            (2, 200_001),
        ] {
            for method in [
                "textDocument/completion",
                "textDocument/hover",
                "textDocument/definition",
            ] {
                c.request(method, at(&doc, line, ch));
            }
        }
    }
    // Questions about a document never opened, and unknown methods, are answered too.
    let r = c.request(
        "textDocument/hover",
        at(&uri("missions/never_opened.yaml"), 0, 0),
    );
    assert_eq!(r, Value::Null);
    c.next_id += 1;
    let id = c.next_id;
    c.send(json!({"jsonrpc": "2.0", "id": id, "method": "errand/unknown", "params": {}}));
    loop {
        let msg = c
            .inbox
            .recv_timeout(Duration::from_secs(30))
            .expect("an answer to an unknown method");
        if msg["id"] == id {
            assert!(msg["error"]["code"] == -32601, "{msg}");
            break;
        }
    }
    c.request("shutdown", Value::Null);
    c.notify("exit", Value::Null);
    let status = c.child.wait().expect("the server exits");
    assert!(status.success(), "{status}");
}

/// docs/editors.md's configuration for Neovim 0.7–0.10, run in the Neovim Debian ships (0.7):
/// a broken mission under a ward gets the server's diagnostic at its line and column (#36).
#[test]
fn neovim_0_7_with_the_documented_configuration_shows_the_diagnostics() {
    let nvim = ["/usr/bin/nvim", "/usr/local/bin/nvim"]
        .into_iter()
        .find(|p| std::path::Path::new(p).exists())
        .expect("nvim is not installed: `apt-get install neovim` (.ci/run installs it)");
    let page = std::fs::read_to_string(root().join("docs/editors.md")).unwrap();
    let config = page
        .split("```lua\n")
        .skip(1)
        .filter_map(|b| b.split("```").next())
        .find(|b| b.contains("nvim_create_autocmd"))
        .expect("docs/editors.md has the Neovim 0.7 configuration");
    let dir = tempfile::tempdir().unwrap();
    let ward = dir.path().join("ward");
    for rel in ["locations.yaml", "maps/ward.yaml", "maps/ward.pgm"] {
        let to = ward.join(rel);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        std::fs::copy(root().join(rel), to).unwrap();
    }
    std::fs::create_dir_all(ward.join("templates")).unwrap();
    for e in std::fs::read_dir(root().join("templates")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), ward.join("templates").join(e.file_name())).unwrap();
    }
    std::fs::create_dir_all(ward.join("missions")).unwrap();
    let mission = ward.join("missions/probe.yaml");
    std::fs::write(
        &mission,
        "mission: probe\ntree:\n  sequence:\n    - navigat: or_3\n",
    )
    .unwrap();
    std::fs::write(dir.path().join("init.lua"), config).unwrap();
    std::fs::write(
        dir.path().join("probe.lua"),
        r#"local ok = vim.wait(20000, function() return #vim.diagnostic.get(0) > 0 end, 100)
local out = {}
for _, d in ipairs(vim.diagnostic.get(0)) do
  table.insert(out, string.format("%d:%d %s", d.lnum + 1, d.col + 1, (d.message:gsub("\n.*", ""))))
end
io.stdout:write((ok and "ATTACHED " or "NONE ") .. table.concat(out, " | ") .. "\n")
vim.cmd("qa!")
"#,
    )
    .unwrap();
    let bin_dir = std::path::Path::new(env!("CARGO_BIN_EXE_errand"))
        .parent()
        .unwrap()
        .to_path_buf();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let o = std::process::Command::new(nvim)
        .args(["--headless", "-n", "-i", "NONE", "-u"])
        .arg(dir.path().join("init.lua"))
        .arg(&mission)
        .arg("-c")
        .arg(format!(
            "luafile {}",
            dir.path().join("probe.lua").display()
        ))
        .env("PATH", path)
        .env("HOME", dir.path())
        .env("XDG_STATE_HOME", dir.path().join("state"))
        .env("XDG_DATA_HOME", dir.path().join("data"))
        .current_dir(dir.path())
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("ATTACHED 4:7 unknown node `navigat`"),
        "stdout: {out}\nstderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}
