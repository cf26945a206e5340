//! `errand lsp`: a language server over stdio (JSON-RPC with `Content-Length` framing, by
//! rust-analyzer's `lsp-server`). The answers come from `errand::edit`; this file holds the
//! protocol loop, the open documents and the wards they belong to.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use errand::edit::{self, Position};
use errand::world::Ward;
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, Response};
use serde_json::{Value as Json, json};

use super::{Failure, Outcome};

/// The language server for missions.
#[derive(clap::Args)]
pub struct LspArgs {
    /// Talk over stdin and stdout (the only transport; editors pass it).
    #[arg(long)]
    stdio: bool,
}

struct Server<'c> {
    connection: &'c Connection,
    /// `--locations`, when given: every document's ward.
    given_ward: Option<PathBuf>,
    /// Open documents: URI → (path, text).
    docs: HashMap<String, (PathBuf, String)>,
    /// Wards by their `locations.yaml`, loaded once (again after that file is saved).
    wards: HashMap<PathBuf, Option<Arc<Ward>>>,
}

const WARD_FILE: &str = "locations.yaml";

impl Server<'_> {
    /// The ward of a document: `--locations`, else `locations.yaml` beside it or in a parent.
    fn ward_path(&self, doc: &Path) -> Option<PathBuf> {
        if let Some(p) = &self.given_ward {
            return Some(p.clone());
        }
        doc.parent()?
            .ancestors()
            .map(|d| d.join(WARD_FILE))
            .find(|f| f.is_file())
    }

    fn ward_for(&mut self, doc: &Path) -> Option<Arc<Ward>> {
        let path = self.ward_path(doc)?;
        if let Some(w) = self.wards.get(&path) {
            return w.clone();
        }
        let loaded = match Ward::load(&path) {
            Ok(w) => {
                let problems: Vec<Json> = w
                    .problems
                    .iter()
                    .map(|d| edit::lsp_diagnostic(d, 1))
                    .collect();
                self.publish(&path, problems);
                Some(Arc::new(w))
            }
            Err(d) => {
                let diags = d.iter().map(|x| edit::lsp_diagnostic(x, 1)).collect();
                self.publish(&path, diags);
                None
            }
        };
        self.wards.insert(path, loaded.clone());
        loaded
    }

    fn publish(&self, path: &Path, diagnostics: Vec<Json>) {
        let params = json!({"uri": edit::path_to_uri(path), "diagnostics": diagnostics});
        let _ = self
            .connection
            .sender
            .send(Message::Notification(Notification::new(
                "textDocument/publishDiagnostics".into(),
                params,
            )));
    }

    fn check(&mut self, uri: &str) {
        let Some((path, text)) = self.docs.get(uri).cloned() else {
            return;
        };
        if !edit::is_mission(&path, &text) {
            return;
        }
        let ward = self.ward_for(&path);
        let actions = errand::actions::declared::<()>().specs();
        for (file, diags) in edit::diagnostics(&path, &text, &actions, ward.as_deref()) {
            self.publish(&file, diags);
        }
    }

    fn notification(&mut self, n: Notification) {
        let p = &n.params;
        let uri = p
            .pointer("/textDocument/uri")
            .and_then(Json::as_str)
            .unwrap_or("")
            .to_string();
        match n.method.as_str() {
            "textDocument/didOpen" => {
                let Some(path) = edit::uri_to_path(&uri) else {
                    return;
                };
                let text = p
                    .pointer("/textDocument/text")
                    .and_then(Json::as_str)
                    .unwrap_or("")
                    .to_string();
                self.docs.insert(uri.clone(), (path, text));
                self.check(&uri);
            }
            "textDocument/didChange" => {
                // Full synchronisation: the last change holds the whole text.
                let text = p
                    .get("contentChanges")
                    .and_then(Json::as_array)
                    .and_then(|c| c.last())
                    .and_then(|c| c.get("text"))
                    .and_then(Json::as_str)
                    .map(str::to_string);
                if let (Some(text), Some(doc)) = (text, self.docs.get_mut(&uri)) {
                    doc.1 = text;
                    self.check(&uri);
                }
            }
            "textDocument/didSave" => {
                let saved = edit::uri_to_path(&uri);
                if saved
                    .as_deref()
                    .is_some_and(|s| s.file_name().is_some_and(|n| n == WARD_FILE))
                {
                    // The ward changed: load it again, check every open mission again.
                    self.wards.clear();
                    let open: Vec<String> = self.docs.keys().cloned().collect();
                    for u in open {
                        self.check(&u);
                    }
                }
            }
            "textDocument/didClose" => {
                if let Some((path, _)) = self.docs.remove(&uri) {
                    self.publish(&path, Vec::new());
                }
            }
            _ => {}
        }
    }

    fn request(&mut self, r: &Request) -> Response {
        const ANSWERED: [&str; 3] = [
            "textDocument/completion",
            "textDocument/hover",
            "textDocument/definition",
        ];
        if !ANSWERED.contains(&r.method.as_str()) {
            return Response::new_err(
                r.id.clone(),
                ErrorCode::MethodNotFound as i32,
                format!("errand lsp does not answer {}", r.method),
            );
        }
        let p = &r.params;
        let uri = p
            .pointer("/textDocument/uri")
            .and_then(Json::as_str)
            .unwrap_or("");
        let pos = Position {
            line: p
                .pointer("/position/line")
                .and_then(Json::as_u64)
                .unwrap_or(0) as u32,
            character: p
                .pointer("/position/character")
                .and_then(Json::as_u64)
                .unwrap_or(0) as u32,
        };
        let Some((path, text)) = self.docs.get(uri).cloned() else {
            return Response::new_ok(r.id.clone(), Json::Null);
        };
        let ward = self.ward_for(&path);
        let actions = errand::actions::declared::<()>().specs();
        let rhai = path.extension().is_some_and(|e| e == "rhai");
        let result = match r.method.as_str() {
            "textDocument/completion" => {
                let items = if rhai {
                    edit::completion_rhai(&text, pos, &actions, ward.as_deref())
                } else {
                    edit::completion(&text, pos, &actions, ward.as_deref())
                };
                json!({"isIncomplete": false, "items": items})
            }
            "textDocument/hover" => match edit::hover(&text, pos, &actions, ward.as_deref()) {
                Some(md) => json!({"contents": {"kind": "markdown", "value": md}}),
                None => Json::Null,
            },
            "textDocument/definition" => {
                match edit::definition(&path, &text, pos, ward.as_deref()) {
                    Some((file, at)) => json!({
                        "uri": edit::path_to_uri(&file),
                        "range": {"start": at.json(), "end": at.json()},
                    }),
                    None => Json::Null,
                }
            }
            _ => Json::Null,
        };
        Response::new_ok(r.id.clone(), result)
    }
}

/// Serves one editor until it says `shutdown` and `exit`.
pub fn lsp(locations: Option<&Path>, _a: &LspArgs) -> Outcome {
    let (connection, io) = Connection::stdio();
    let capabilities = json!({
        "capabilities": {
            "positionEncoding": "utf-16",
            "textDocumentSync": {"openClose": true, "change": 1, "save": true},
            "completionProvider": {"triggerCharacters": ["$", ":", " ", "-", "\""]},
            "hoverProvider": true,
            "definitionProvider": true,
        },
        "serverInfo": {"name": "errand", "version": env!("CARGO_PKG_VERSION")},
    });
    let (id, _params) = connection
        .initialize_start()
        .map_err(|e| Failure::Error(format!("the editor did not initialize: {e}")))?;
    connection
        .initialize_finish(id, capabilities)
        .map_err(|e| Failure::Error(format!("the editor did not initialize: {e}")))?;
    let mut server = Server {
        connection: &connection,
        given_ward: locations.map(Path::to_path_buf),
        docs: HashMap::new(),
        wards: HashMap::new(),
    };
    for msg in &connection.receiver {
        match msg {
            Message::Request(r) => {
                match connection.handle_shutdown(&r) {
                    Ok(true) => break,
                    Ok(false) => {}
                    Err(e) => return Err(Failure::Error(format!("the editor left: {e}"))),
                }
                let resp = server.request(&r);
                if connection.sender.send(Message::Response(resp)).is_err() {
                    break;
                }
            }
            Message::Notification(n) => server.notification(n),
            Message::Response(_) => {}
        }
    }
    drop(server);
    drop(connection);
    io.join()
        .map_err(|e| Failure::Error(format!("the editor's connection failed: {e}")))?;
    Ok(ExitCode::SUCCESS)
}
