//! JSON-RPC 2.0 over the Language Server Protocol's base protocol: `Content-Length` headers,
//! then a JSON body. What an editor (or anything on the other end of the pipe) sends is read
//! with every size bounded; a message that cannot be read is skipped and answered with a parse
//! error, as JSON-RPC says, and the session goes on.
//!
//! - A header line is at most [`MAX_HEADER_LINE`] bytes, a header at most [`MAX_HEADERS`]
//!   lines; a line may end with `\r\n` (the protocol) or a bare `\n` (lenient).
//! - A body is at most [`max_body`] bytes (errand's input limit, `ERRAND_MAX_INPUT_MB`): a
//!   larger one is read past without keeping it, so a header that only announces gigabytes
//!   costs no memory.
//! - A body that is not UTF-8 or not JSON (a lone surrogate included) is a [`Frame::Bad`].

use std::io::{BufRead, Read, Write};

use serde_json::Value;

/// The longest header line read, bytes.
pub const MAX_HEADER_LINE: usize = 1024;
/// The most header lines one message has.
pub const MAX_HEADERS: usize = 16;

/// JSON-RPC's error codes errand answers with.
pub mod code {
    /// The body is not JSON.
    pub const PARSE_ERROR: i32 = -32700;
    /// The JSON is not a request or notification.
    pub const INVALID_REQUEST: i32 = -32600;
    /// A method errand does not answer.
    pub const METHOD_NOT_FOUND: i32 = -32601;
    /// Parameters errand cannot use (a position past 2³² − 1).
    pub const INVALID_PARAMS: i32 = -32602;
    /// LSP: a request before `initialize`.
    pub const SERVER_NOT_INITIALIZED: i32 = -32002;
}

/// The largest body read, bytes: errand's limit on any input.
pub fn max_body() -> u64 {
    crate::diag::max_input_bytes()
}

/// One message off the wire.
#[derive(Debug, Clone, PartialEq)]
pub enum Frame {
    /// A JSON body.
    Message(Value),
    /// A message that could not be read, and why (to answer with [`code::PARSE_ERROR`]).
    Bad(String),
    /// The other end closed the stream.
    End,
}

/// Reads one message from `r`, the body at most `limit` bytes.
pub fn read_frame(r: &mut impl BufRead, limit: u64) -> std::io::Result<Frame> {
    let mut length: Option<u64> = None;
    let mut bad: Option<String> = None;
    let mut lines = 0;
    loop {
        let mut line = Vec::new();
        let n = r
            .by_ref()
            .take(MAX_HEADER_LINE as u64 + 1)
            .read_until(b'\n', &mut line)?;
        if n == 0 {
            return Ok(match (lines, length) {
                (0, _) => Frame::End,
                _ => Frame::Bad("the stream ended inside a header".into()),
            });
        }
        if !line.ends_with(b"\n") {
            if line.len() > MAX_HEADER_LINE {
                // Past the limit: read to the line's end without keeping it.
                skip_line(r)?;
                bad.get_or_insert(format!(
                    "a header line is longer than {MAX_HEADER_LINE} bytes"
                ));
            } else {
                return Ok(Frame::Bad("the stream ended inside a header".into()));
            }
        }
        lines += 1;
        let text = String::from_utf8_lossy(&line);
        let text = text.trim_end_matches(['\r', '\n']);
        if text.is_empty() {
            if lines == 1 {
                // A blank line where a header should start: skipped.
                lines = 0;
                continue;
            }
            break;
        }
        if lines > MAX_HEADERS {
            bad.get_or_insert(format!("a header has more than {MAX_HEADERS} lines"));
            continue;
        }
        if let Some((key, value)) = text.split_once(':')
            && key.trim().eq_ignore_ascii_case("content-length")
        {
            match value.trim().parse::<u64>() {
                Ok(v) => length = Some(v),
                Err(_) => {
                    bad.get_or_insert(format!(
                        "`Content-Length: {}` is not a number of bytes",
                        crate::diag::cut(value.trim(), 40)
                    ));
                }
            }
        }
    }
    let Some(length) = length else {
        return Ok(Frame::Bad(bad.unwrap_or_else(|| {
            "a message without a Content-Length header".into()
        })));
    };
    if length > limit {
        let skipped = std::io::copy(&mut r.by_ref().take(length), &mut std::io::sink())?;
        let why = format!(
            "a body of {length} bytes, more than the {limit} errand reads (ERRAND_MAX_INPUT_MB raises it)"
        );
        return Ok(if skipped < length {
            Frame::Bad(format!("{why}; the stream ended inside it"))
        } else {
            Frame::Bad(why)
        });
    }
    let mut body = Vec::with_capacity(length.min(1 << 20) as usize);
    let got = r.by_ref().take(length).read_to_end(&mut body)?;
    if (got as u64) < length {
        return Ok(Frame::Bad(format!(
            "the stream ended after {got} of the body's {length} bytes"
        )));
    }
    if let Some(why) = bad {
        return Ok(Frame::Bad(why));
    }
    let Ok(text) = std::str::from_utf8(&body) else {
        return Ok(Frame::Bad("the body is not UTF-8".into()));
    };
    Ok(match serde_json::from_str::<Value>(text) {
        Ok(v) => Frame::Message(v),
        Err(e) => Frame::Bad(format!("the body is not JSON: {e}")),
    })
}

fn skip_line(r: &mut impl BufRead) -> std::io::Result<()> {
    loop {
        let buf = r.fill_buf()?;
        if buf.is_empty() {
            return Ok(());
        }
        match buf.iter().position(|b| *b == b'\n') {
            Some(i) => {
                r.consume(i + 1);
                return Ok(());
            }
            None => {
                let n = buf.len();
                r.consume(n);
            }
        }
    }
}

/// Writes one message.
pub fn write_frame(w: &mut impl Write, msg: &Value) -> std::io::Result<()> {
    let body = msg.to_string();
    write!(w, "Content-Length: {}\r\n\r\n{body}", body.len())?;
    w.flush()
}

/// A message read, by kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Incoming {
    /// A request: its id, method and parameters.
    Request {
        /// Its id (a number or a string).
        id: Value,
        /// The method.
        method: String,
        /// The parameters (`null` when none).
        params: Value,
    },
    /// A notification: method and parameters.
    Notification {
        /// The method.
        method: String,
        /// The parameters.
        params: Value,
    },
    /// A response to a request of the server's (errand sends none): ignored.
    Response,
    /// Not a JSON-RPC message: answered with [`code::INVALID_REQUEST`] (with its id, if it has
    /// one that is a number or a string).
    Invalid {
        /// The id to answer, `null` when none could be read.
        id: Value,
        /// Why.
        why: String,
    },
}

/// What a JSON body is.
pub fn classify(v: Value) -> Incoming {
    let Value::Object(mut o) = v else {
        return Incoming::Invalid {
            id: Value::Null,
            why: "a message is a JSON object".into(),
        };
    };
    let id = o.remove("id");
    let id_ok = |id: &Value| matches!(id, Value::Number(_) | Value::String(_));
    let method = match o.remove("method") {
        Some(Value::String(m)) => Some(m),
        Some(_) => {
            return Incoming::Invalid {
                id: id.filter(id_ok).unwrap_or(Value::Null),
                why: "`method` is a string".into(),
            };
        }
        None => None,
    };
    let params = o.remove("params").unwrap_or(Value::Null);
    match (id, method) {
        (Some(id), Some(method)) if id_ok(&id) => Incoming::Request { id, method, params },
        (Some(Value::Null) | None, Some(method)) => Incoming::Notification { method, params },
        (Some(_), Some(_)) => Incoming::Invalid {
            id: Value::Null,
            why: "a request's `id` is a number or a string".into(),
        },
        (_, None) if o.contains_key("result") || o.contains_key("error") => Incoming::Response,
        (id, None) => Incoming::Invalid {
            id: id.filter(id_ok).unwrap_or(Value::Null),
            why: "a message without a `method`".into(),
        },
    }
}

/// A success response.
pub fn ok(id: Value, result: Value) -> Value {
    serde_json::json!({"jsonrpc": "2.0", "id": id, "result": result})
}

/// An error response.
pub fn err(id: Value, code: i32, message: impl Into<String>) -> Value {
    serde_json::json!({"jsonrpc": "2.0", "id": id, "error": {"code": code, "message": message.into()}})
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, reason = "tests")]
    use super::*;

    fn frames(bytes: &[u8], limit: u64) -> Vec<Frame> {
        let mut r = std::io::BufReader::new(bytes);
        let mut out = Vec::new();
        loop {
            let f = read_frame(&mut r, limit).unwrap();
            if f == Frame::End {
                return out;
            }
            out.push(f);
        }
    }

    fn msg(body: &str) -> Vec<u8> {
        format!("Content-Length: {}\r\n\r\n{body}", body.len()).into_bytes()
    }

    #[test]
    fn good_messages_read_and_bad_ones_are_skipped() {
        let mut s = msg(r#"{"a":1}"#);
        s.extend(msg("{not json"));
        s.extend(b"Content-Length: 8\r\n\r\n\"\\ud800\"");
        s.extend(b"Content-Length: 2\r\n\r\n\xff\xfe");
        s.extend(b"Content-Length: 7\n\n{\"b\":2}");
        s.extend(msg(r#"{"c":3}"#));
        let f = frames(&s, 1000);
        assert_eq!(f.len(), 6, "{f:?}");
        assert_eq!(f[0], Frame::Message(serde_json::json!({"a": 1})));
        assert!(
            matches!(&f[1], Frame::Bad(w) if w.contains("not JSON")),
            "{f:?}"
        );
        assert!(
            matches!(&f[2], Frame::Bad(w) if w.contains("not JSON")),
            "{f:?}"
        );
        assert!(
            matches!(&f[3], Frame::Bad(w) if w.contains("UTF-8")),
            "{f:?}"
        );
        assert_eq!(f[4], Frame::Message(serde_json::json!({"b": 2})));
        assert_eq!(f[5], Frame::Message(serde_json::json!({"c": 3})));
    }

    #[test]
    fn announced_sizes_cost_nothing_and_never_overflow() {
        let f = frames(b"Content-Length: 2200000000\r\n\r\n", 1 << 20);
        assert!(
            matches!(&f[0], Frame::Bad(w) if w.contains("2200000000")),
            "{f:?}"
        );
        let f = frames(b"Content-Length: 18446744073709551615\r\n\r\n{}", 1 << 20);
        assert!(matches!(&f[0], Frame::Bad(_)), "{f:?}");
        let f = frames(b"Content-Length: 99999999999999999999999\r\n\r\n", 1 << 20);
        assert!(
            matches!(&f[0], Frame::Bad(w) if w.contains("not a number")),
            "{f:?}"
        );
        // A body over the limit is skipped, and the next message is read.
        let mut s = b"Content-Length: 3000\r\n\r\n".to_vec();
        s.extend(std::iter::repeat_n(b'x', 3000));
        s.extend(msg("{}"));
        let f = frames(&s, 1000);
        assert_eq!(f.len(), 2, "{f:?}");
        assert_eq!(f[1], Frame::Message(serde_json::json!({})));
        let mut long = vec![b'X'; 100_000];
        long.extend(b"\r\n\r\n");
        long.extend(msg("{}"));
        let f = frames(&long, 1000);
        assert!(
            matches!(&f[0], Frame::Bad(w) if w.contains("header line")),
            "{f:?}"
        );
        assert_eq!(f[1], Frame::Message(serde_json::json!({})));
    }

    #[test]
    fn messages_are_classified_as_json_rpc_says() {
        use serde_json::json;
        assert!(matches!(
            classify(json!({"jsonrpc": "2.0", "id": 1, "method": "m"})),
            Incoming::Request { .. }
        ));
        assert!(matches!(
            classify(json!({"jsonrpc": "2.0", "method": "n"})),
            Incoming::Notification { .. }
        ));
        assert_eq!(
            classify(json!({"jsonrpc": "2.0", "id": 3, "result": null})),
            Incoming::Response
        );
        assert!(matches!(
            classify(json!([1, 2])),
            Incoming::Invalid {
                id: Value::Null,
                ..
            }
        ));
        assert!(matches!(
            classify(json!({"id": {"x": 1}, "method": "m"})),
            Incoming::Invalid {
                id: Value::Null,
                ..
            }
        ));
        assert!(matches!(
            classify(json!({"id": 5, "method": 7})),
            Incoming::Invalid {
                id: Value::Number(_),
                ..
            }
        ));
    }
}
