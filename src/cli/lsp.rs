//! `errand lsp`: a language server over stdio (JSON-RPC with `Content-Length` framing,
//! `errand::edit::rpc`: every size bounded, a message that cannot be read answered with a parse
//! error and skipped). The answers come from `errand::edit`; this file holds the protocol's
//! lifecycle (initialize, shutdown, exit), the open documents and the wards they belong to.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use errand::edit::rpc::{self, Frame, Incoming, code};
use errand::edit::{self, Position};
use errand::world::Ward;
use serde_json::{Value as Json, json};

use super::Outcome;

/// The language server for missions.
#[derive(clap::Args)]
pub struct LspArgs {
    /// Talk over stdin and stdout (the only transport; editors pass it).
    #[arg(long)]
    stdio: bool,
}

struct Server<W: std::io::Write> {
    out: std::cell::RefCell<W>,
    /// `--locations`, when given: every document's ward.
    given_ward: Option<PathBuf>,
    /// Open documents: URI → (path, text).
    docs: HashMap<String, (PathBuf, String)>,
    /// Wards by their `locations.yaml`, loaded once (again after that file is saved).
    wards: HashMap<PathBuf, Option<Arc<Ward>>>,
}

const WARD_FILE: &str = "locations.yaml";

impl<W: std::io::Write> Server<W> {
    /// Sends one message; `false`: the editor is gone.
    fn send(&self, msg: &Json) -> bool {
        rpc::write_frame(&mut *self.out.borrow_mut(), msg).is_ok()
    }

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
        self.send(&json!({"jsonrpc": "2.0", "method": "textDocument/publishDiagnostics", "params": params}));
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

    fn notification(&mut self, method: &str, p: &Json) {
        let uri = p
            .pointer("/textDocument/uri")
            .and_then(Json::as_str)
            .unwrap_or("")
            .to_string();
        match method {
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

    fn request(&mut self, id: Json, method: &str, p: &Json) -> Json {
        const ANSWERED: [&str; 3] = [
            "textDocument/completion",
            "textDocument/hover",
            "textDocument/definition",
        ];
        if !ANSWERED.contains(&method) {
            return rpc::err(
                id,
                code::METHOD_NOT_FOUND,
                format!(
                    "errand lsp does not answer {}",
                    errand::diag::cut(method, 80)
                ),
            );
        }
        let uri = p
            .pointer("/textDocument/uri")
            .and_then(Json::as_str)
            .unwrap_or("");
        // A position is a u32 pair (LSP's uinteger): larger ones are refused, not wrapped
        // round to another line.
        let at = |key: &str| {
            p.pointer(key)
                .map_or(Some(0), |v| v.as_u64().and_then(|n| u32::try_from(n).ok()))
        };
        let (Some(line), Some(character)) = (at("/position/line"), at("/position/character"))
        else {
            return rpc::err(
                id,
                code::INVALID_PARAMS,
                "a position's line and character are numbers from 0 to 4294967295",
            );
        };
        let pos = Position { line, character };
        let Some((path, text)) = self.docs.get(uri).cloned() else {
            return rpc::ok(id, Json::Null);
        };
        let ward = self.ward_for(&path);
        let actions = errand::actions::declared::<()>().specs();
        let rhai = path.extension().is_some_and(|e| e == "rhai");
        let result = match method {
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
        rpc::ok(id, result)
    }
}

/// Serves one editor until it says `exit` (or closes the stream): exit code 0 after a
/// `shutdown`, 1 without one, as the protocol says.
pub fn lsp(locations: Option<&Path>, _a: &LspArgs) -> Outcome {
    let stdin = std::io::stdin();
    let mut input = stdin.lock();
    let code = serve(locations, &mut input, std::io::stdout().lock());
    Ok(ExitCode::from(code))
}

/// The protocol's lifecycle over `input` and `out`: the exit code.
pub fn serve(
    locations: Option<&Path>,
    input: &mut impl std::io::BufRead,
    out: impl std::io::Write,
) -> u8 {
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
    let mut server = Server {
        out: std::cell::RefCell::new(out),
        given_ward: locations.map(Path::to_path_buf),
        docs: HashMap::new(),
        wards: HashMap::new(),
    };
    let (mut initialized, mut shut_down) = (false, false);
    loop {
        let frame = match rpc::read_frame(input, rpc::max_body()) {
            Ok(f) => f,
            Err(_) => return u8::from(!shut_down),
        };
        let msg = match frame {
            Frame::End => return u8::from(!shut_down),
            Frame::Bad(why) => {
                if !server.send(&rpc::err(Json::Null, code::PARSE_ERROR, why)) {
                    return 1;
                }
                continue;
            }
            Frame::Message(m) => rpc::classify(m),
        };
        let answer = match msg {
            Incoming::Response => None,
            Incoming::Invalid { id, why } => Some(rpc::err(id, code::INVALID_REQUEST, why)),
            Incoming::Notification { method, params } => {
                match method.as_str() {
                    "exit" => return u8::from(!shut_down),
                    _ if !initialized || shut_down => {}
                    m => server.notification(m, &params),
                }
                None
            }
            Incoming::Request { id, method, params } => Some(match method.as_str() {
                _ if shut_down => rpc::err(
                    id,
                    code::INVALID_REQUEST,
                    "the server is shut down: only `exit` is taken now",
                ),
                "initialize" if initialized => {
                    rpc::err(id, code::INVALID_REQUEST, "initialize was sent already")
                }
                "initialize" => {
                    initialized = true;
                    rpc::ok(id, capabilities.clone())
                }
                _ if !initialized => {
                    rpc::err(id, code::SERVER_NOT_INITIALIZED, "send initialize first")
                }
                "shutdown" => {
                    shut_down = true;
                    rpc::ok(id, Json::Null)
                }
                m => server.request(id, m, &params),
            }),
        };
        if let Some(a) = answer
            && !server.send(&a)
        {
            return 1;
        }
    }
}
