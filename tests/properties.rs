//! Properties of the entry points a technician's input or a controller's line flows into,
//! checked on generated inputs (proptest; bounded to stay fast): nothing panics, what is
//! accepted round-trips, what is refused says why.

use proptest::prelude::*;

use errand::link::request::{Request, parse};
use errand::robot::wire::{Command, State};

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 256,
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn request_lines_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let _ = parse(&bytes);
    }

    #[test]
    fn a_fetch_parses_to_what_was_typed(
        item in "[a-z][a-z0-9_.-]{0,20}",
        from in proptest::option::of("[a-z][a-z0-9_]{0,12}"),
        to in proptest::option::of("[a-z][a-z0-9_]{0,12}"),
    ) {
        let mut line = format!("FETCH {item}");
        if let Some(f) = &from { line += &format!(" FROM {f}"); }
        if let Some(t) = &to { line += &format!(" to {t}"); }
        let checked = errand::line::with_checksum(&line);
        for l in [line.clone(), checked] {
            let p = parse(l.as_bytes()).unwrap().unwrap();
            prop_assert_eq!(p.request, Request::Fetch { item: item.clone(), from: from.clone(), to: to.clone() });
        }
    }

    #[test]
    fn wire_commands_round_trip(l in -1e3f64..1e3, r in -1e3f64..1e3, us in 0u64..10_000_000) {
        for c in [Command::Wheels(l, r), Command::Magnet(l), Command::Arm([l, r, l]), Command::Tick(us)] {
            prop_assert_eq!(Command::parse(&c.text()).unwrap(), c);
        }
    }

    #[test]
    fn controller_lines_never_panic(text in "\\PC{0,200}") {
        let _ = Command::parse(&text);
        let _ = State::parse(&text);
        let _ = errand::robot::wire::Hello::parse(&text);
        let _ = errand::robot::wire::parse_reply(&text);
    }

    #[test]
    fn states_round_trip_or_are_refused(
        t in 0f64..1e6, l in any::<i64>(), r in any::<i64>(), hdg in -10f64..10.0,
        son in proptest::collection::vec(proptest::option::of(0f64..100.0), 0..8),
        load in -1e3f64..1e6,
    ) {
        let s = State { t, encoders: (l, r), heading: hdg, sonar: son, load, ..State::default() };
        prop_assert_eq!(State::parse(&s.text()).unwrap(), s);
    }

    #[test]
    fn yaml_never_panics_and_reports_render(text in "\\PC{0,300}") {
        let f = errand::diag::SourceFile::new("p.yaml", text);
        if let Err(d) = errand::yaml::parse_yaml(&f) {
            let _ = format!("{:?}", miette::Report::new(d));
        }
    }

    #[test]
    fn missions_never_panic(text in "(mission: m\n)?(tree:\n)?(  [a-z_]{1,10}: [^\n]{0,20}\n){0,6}") {
        let specs = errand::actions::declared::<()>().specs();
        if let Err(d) = errand::mission::load_text("p.yaml", &text, &specs) {
            for x in d {
                let _ = format!("{:?}", miette::Report::new(x));
            }
        }
    }

    #[test]
    fn line_and_column_round_trip(text in "[a-zé\n\r ]{0,80}", at in 0usize..90) {
        let f = errand::diag::SourceFile::new("p", text);
        let at = at.min(f.text().len());
        let (line, col) = f.line_col(at);
        let back = f.offset_of(line, col);
        prop_assert_eq!(f.line_col(back), (line, col));
    }
}
