//! The language server's transport: `Content-Length` framing and JSON-RPC classification on
//! arbitrary bytes (`edit::rpc`), as an editor or anything on the pipe sends them. Bodies are
//! bounded; nothing panics.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let mut r = std::io::BufReader::new(data);
    for _ in 0..64 {
        match errand::edit::rpc::read_frame(&mut r, 1 << 16) {
            Ok(errand::edit::rpc::Frame::End) | Err(_) => break,
            Ok(errand::edit::rpc::Frame::Bad(_)) => {}
            Ok(errand::edit::rpc::Frame::Message(m)) => {
                let _ = errand::edit::rpc::classify(m);
            }
        }
    }
});
