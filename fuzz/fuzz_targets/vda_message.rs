//! A VDA 5050 vehicle's input: `order` and `instantActions` bytes as master control (or anyone
//! with publish rights on the broker) sends them, read and checked (`vda::msg::read`), then an
//! order taken by the order book against the demo ward. Every refusal stays within the
//! declared limits: an error's text is bounded, the errors list is.
#![no_main]

mod common;

use std::sync::OnceLock;

use errand::vda::msg::{self, Identity, InstantActions, Order, limits};
use errand::vda::order::Book;

fn ward() -> &'static errand::world::Ward {
    static W: OnceLock<errand::world::Ward> = OnceLock::new();
    W.get_or_init(|| errand::world::Ward::load(&common::repo().join("locations.yaml")).unwrap())
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let me = Identity {
        interface: "uagv".into(),
        manufacturer: "errand".into(),
        serial: "f1".into(),
    };
    let mut book = Book::default();
    let (first, rest) = data.split_at(data.len().min(1));
    let data = if first == [0] { rest } else { data };
    if first == [0] {
        if let Err(e) = msg::read::<InstantActions>(data, &me, "instantActions") {
            book.report(errand::vda::order::VdaError::warning("validationError", e.why, e.references));
        }
    } else {
        match msg::read::<Order>(data, &me, "order") {
            Err(e) => book.report(errand::vda::order::VdaError::warning(
                "validationError",
                e.why,
                e.references,
            )),
            Ok(order) => {
                let capable = |_: &msg::Action, _: &errand::vda::order::Stop| Ok(());
                let _ = book.take(order, [1.75, 2.75, 1.5708], ward(), &capable);
                let _ = book.next();
            }
        }
    }
    assert!(book.errors.len() <= limits::STATE_ERRORS);
    for e in &book.errors {
        assert!(e.description.chars().count() <= limits::TEXT_LEN);
        assert!(e.references.len() <= limits::ERROR_REFERENCES);
    }
});
