//! The robot link's decoders: commands (the controller's side), replies, HELLO answers and
//! states (errand's side), picture headers and base64 parts.
#![no_main]

use errand::robot::wire;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(c) = wire::Command::parse(&text) {
        // What parses, prints and parses the same.
        assert_eq!(wire::Command::parse(&c.text()).ok(), Some(c));
    }
    let _ = wire::parse_reply(&text);
    let _ = wire::Hello::parse(&text);
    let _ = wire::State::parse(&text);
    let _ = wire::parse_picture_header(&text);
    let _ = wire::unbase64(&text);
    let _ = errand::line::unframe(&text);
});
