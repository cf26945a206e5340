//! The ward's terminal for `errand serve`: the master side of a real pseudo-terminal whose
//! slave the server opens. Shared by `tests/link.rs` and `tests/view.rs`.

use std::os::fd::AsRawFd;
use std::time::{Duration, Instant};

use errand::line::{Got, Lines};
use serialport::TTYPort;

pub struct Terminal {
    pub lines: Lines<TTYPort>,
    _slave: TTYPort,
    pub path: String,
    pub seen: Vec<String>,
}

impl Terminal {
    pub fn new() -> Terminal {
        let (master, slave) = TTYPort::pair().expect("a pseudo-terminal pair");
        // The pair's descriptors are inheritable: were the server started by this test to
        // inherit the master, unplugging the terminal would not hang its line up.
        for fd in [master.as_raw_fd(), slave.as_raw_fd()] {
            unsafe { libc::fcntl(fd, libc::F_SETFD, libc::FD_CLOEXEC) };
        }
        let path = serialport::SerialPort::name(&slave).unwrap();
        Terminal {
            lines: Lines::new(master),
            _slave: slave,
            path,
            seen: Vec::new(),
        }
    }

    pub fn type_line(&mut self, line: &str) {
        // A terminal's Enter sends a carriage return.
        std::io::Write::write_all(self.lines.port(), format!("{line}\r").as_bytes()).unwrap();
    }

    /// Reads lines until one satisfies `want`; fails with the transcript after `secs`.
    pub fn expect(&mut self, secs: u64, want: impl Fn(&str) -> bool) -> String {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            match self.lines.next_line(deadline) {
                Got::Line(b) => {
                    let l = String::from_utf8(b).unwrap();
                    self.seen.push(l.clone());
                    if want(&l) {
                        return l;
                    }
                }
                Got::TooLong => panic!("a line too long"),
                Got::Timeout | Got::Closed(_) => {
                    panic!(
                        "not seen within {secs} s; the terminal saw:\n{}",
                        self.seen.join("\n")
                    )
                }
            }
        }
    }
}
