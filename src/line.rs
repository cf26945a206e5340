//! Lines over a byte stream: what both of errand's wire protocols (requests from the ward, the
//! robot controller's link) are made of.
//!
//! A line is ASCII ended by `\n`, `\r` or `\r\n`, at most [`MAX_LINE`] bytes (the robot link's
//! picture chunks allow more: [`Lines::with_max`]). It may end in an NMEA-style checksum `*HH`:
//! two hex digits, the XOR of every byte before the `*` (after a leading `$`, if there is one).
//! A port is a serial device (`serialport`, no libudev) or a TCP stream; reading waits until a
//! deadline and tells a quiet line from a dead one.

// Bytes from a serial line flow through here: no indexing that could panic.

use std::io::{self, Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

/// The longest request line, bytes.
pub const MAX_LINE: usize = 256;

/// `text` fit for one line: every character but printable ASCII and space becomes `instead`.
pub fn printable(text: &str, instead: char) -> String {
    text.chars()
        .map(|c| {
            if c.is_ascii_graphic() || c == ' ' {
                c
            } else {
                instead
            }
        })
        .collect()
}

/// The XOR of `bytes`, NMEA's checksum.
pub fn checksum(bytes: &[u8]) -> u8 {
    bytes.iter().fold(0, |a, b| a ^ b)
}

/// `body*HH`: a line with its checksum appended (no line end).
pub fn with_checksum(body: &str) -> String {
    format!("{body}*{:02X}", checksum(body.as_bytes()))
}

/// What a received line says about its checksum.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Framed<'a> {
    /// The line carried a checksum and it matched: the body without `$` and `*HH`.
    Checked(&'a str),
    /// The line carried none: the body (without a leading `$`).
    Plain(&'a str),
    /// The checksum did not match (or was not two hex digits).
    BadChecksum,
}

/// Splits a line (ASCII, no line end) into its body and checksum verdict. The checksum is the
/// *last* `*` followed by exactly two hex digits, so a body may itself hold `*`.
pub fn unframe(line: &str) -> Framed<'_> {
    let line = line.strip_prefix('$').unwrap_or(line);
    if let Some((body, tail)) = line.rsplit_once('*') {
        if tail.len() == 2 && tail.bytes().all(|b| b.is_ascii_hexdigit()) {
            return match u8::from_str_radix(tail, 16) {
                Ok(sum) if sum == checksum(body.as_bytes()) => Framed::Checked(body),
                _ => Framed::BadChecksum,
            };
        }
        if tail.is_empty() || (tail.len() < 3 && tail.bytes().all(|b| b.is_ascii_alphanumeric())) {
            // `*`, `*H` or `*G7`: meant as a checksum, mangled.
            return Framed::BadChecksum;
        }
    }
    Framed::Plain(line)
}

/// What waiting for a line gave.
#[derive(Debug)]
pub enum Got {
    /// A line (line end stripped; may be empty, may be any bytes).
    Line(Vec<u8>),
    /// A line longer than the limit arrived; it was thrown away up to its end.
    TooLong,
    /// Nothing complete before the deadline (a partial line stays buffered).
    Timeout,
    /// The port is gone: end of file, a hang-up, an I/O error.
    Closed(String),
}

/// A byte stream errand talks over.
pub trait Port: Read + Write + Send {
    /// How long the next read may wait (`None` is never used: reads always have a deadline).
    fn set_read_timeout(&mut self, d: Duration) -> io::Result<()>;
    /// Throws away whatever was received and not read (stale replies on a reopened link).
    fn discard_input(&mut self) {}
}

impl<P: Port + ?Sized> Port for Box<P> {
    fn set_read_timeout(&mut self, d: Duration) -> io::Result<()> {
        (**self).set_read_timeout(d)
    }
    fn discard_input(&mut self) {
        (**self).discard_input()
    }
}

impl Port for TcpStream {
    fn set_read_timeout(&mut self, d: Duration) -> io::Result<()> {
        TcpStream::set_read_timeout(self, Some(d.max(Duration::from_micros(1))))
    }
}

impl Port for serialport::TTYPort {
    fn set_read_timeout(&mut self, d: Duration) -> io::Result<()> {
        serialport::SerialPort::set_timeout(self, d).map_err(io::Error::other)
    }
    fn discard_input(&mut self) {
        let _ = serialport::SerialPort::clear(self, serialport::ClearBuffer::Input);
    }
}

/// Why a port could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The serial device is not there, not a terminal, or not ours to open.
    #[error("cannot open {path}: {source}")]
    Serial {
        /// The device.
        path: String,
        /// What the system said.
        source: serialport::Error,
    },
    /// The host name does not resolve.
    #[error("cannot resolve {addr}: {source}")]
    Resolve {
        /// `host:port` as given.
        addr: String,
        /// What the resolver said.
        source: io::Error,
    },
    /// The name resolves to nothing.
    #[error("{addr} resolves to no address")]
    NoAddress {
        /// `host:port` as given.
        addr: String,
    },
    /// Nobody answered at the address (the last one tried, when it resolves to several).
    #[error("cannot connect to {addr}: {source}")]
    Connect {
        /// `host:port` as given.
        addr: String,
        /// What the connection attempt said.
        source: io::Error,
    },
}

/// Opens a serial device (or a pseudo-terminal's slave side) raw, 8N1, without flow control.
pub fn open_serial(path: &str, baud: u32) -> Result<serialport::TTYPort, OpenError> {
    serialport::new(path, baud)
        .timeout(Duration::from_millis(100))
        .open_native()
        .map_err(|source| OpenError::Serial {
            path: path.to_string(),
            source,
        })
}

/// Connects to `host:port` with a timeout, Nagle off (one short line per message).
pub fn open_tcp(addr: &str, timeout: Duration) -> Result<TcpStream, OpenError> {
    use std::net::ToSocketAddrs;
    let addrs = addr
        .to_socket_addrs()
        .map_err(|source| OpenError::Resolve {
            addr: addr.to_string(),
            source,
        })?;
    let mut last = OpenError::NoAddress {
        addr: addr.to_string(),
    };
    for a in addrs {
        match TcpStream::connect_timeout(&a, timeout) {
            Ok(s) => {
                let _ = s.set_nodelay(true);
                return Ok(s);
            }
            Err(source) => {
                last = OpenError::Connect {
                    addr: addr.to_string(),
                    source,
                }
            }
        }
    }
    Err(last)
}

/// Reads lines from a port, each before a deadline, within a length limit.
pub struct Lines<P> {
    port: P,
    buf: Vec<u8>,
    /// Where the scan for a line end resumes.
    scanned: usize,
    /// Dropping an over-long line up to its end.
    skipping: bool,
    max: usize,
    /// Bytes read in all.
    pub bytes_in: u64,
}

impl<P: Port> Lines<P> {
    /// Lines of at most [`MAX_LINE`] bytes.
    pub fn new(port: P) -> Self {
        Self::with_max(port, MAX_LINE)
    }

    /// Lines of at most `max` bytes.
    pub fn with_max(port: P, max: usize) -> Self {
        Lines {
            port,
            buf: Vec::new(),
            scanned: 0,
            skipping: false,
            max,
            bytes_in: 0,
        }
    }

    /// The port, to write to.
    pub fn port(&mut self) -> &mut P {
        &mut self.port
    }

    /// Writes `text` and a `\r\n`, whole.
    pub fn send(&mut self, text: &str) -> io::Result<()> {
        let mut out = Vec::with_capacity(text.len() + 2);
        out.extend_from_slice(text.as_bytes());
        out.extend_from_slice(b"\r\n");
        self.port.write_all(&out)?;
        self.port.flush()
    }

    /// Throws away buffered and pending input.
    pub fn discard(&mut self) {
        self.buf.clear();
        self.scanned = 0;
        self.skipping = false;
        self.port.discard_input();
    }

    /// The next line, waiting until `deadline` at most.
    pub fn next_line(&mut self, deadline: Instant) -> Got {
        loop {
            // A complete line already buffered?
            while let Some(i) = self
                .buf
                .get(self.scanned..)
                .unwrap_or_default()
                .iter()
                .position(|&b| b == b'\n' || b == b'\r')
            {
                let end = self.scanned + i;
                let mut line: Vec<u8> = self.buf.drain(..=end).collect();
                line.pop();
                self.scanned = 0;
                if self.skipping {
                    self.skipping = false;
                    return Got::TooLong;
                }
                if line.is_empty() {
                    // `\r\n`'s second half, or a blank line.
                    continue;
                }
                return Got::Line(line);
            }
            self.scanned = self.buf.len();
            if self.buf.len() > self.max {
                self.buf.clear();
                self.scanned = 0;
                self.skipping = true;
            }
            let now = Instant::now();
            if now >= deadline {
                return Got::Timeout;
            }
            if let Err(e) = self.port.set_read_timeout(deadline - now) {
                return Got::Closed(e.to_string());
            }
            let mut chunk = [0u8; 4096];
            match self.port.read(&mut chunk) {
                Ok(0) => return Got::Closed("end of file: the other side closed the link".into()),
                Ok(n) => {
                    self.bytes_in += n as u64;
                    self.buf
                        .extend_from_slice(chunk.get(..n).unwrap_or_default());
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::TimedOut
                            | io::ErrorKind::WouldBlock
                            | io::ErrorKind::Interrupted
                    ) => {}
                Err(e) => return Got::Closed(e.to_string()),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksums_frame_and_unframe() {
        let l = with_checksum("FETCH scissors-mayo");
        assert_eq!(unframe(&l), Framed::Checked("FETCH scissors-mayo"));
        assert_eq!(
            unframe(&format!("${l}")),
            Framed::Checked("FETCH scissors-mayo")
        );
        // NMEA's own example sentence.
        assert_eq!(
            unframe("$GPGLL,5300.97914,N,00259.98174,E,125926,A*28"),
            Framed::Checked("GPGLL,5300.97914,N,00259.98174,E,125926,A")
        );
        assert_eq!(unframe("STATUS"), Framed::Plain("STATUS"));
        assert_eq!(unframe("STATUS*00"), Framed::BadChecksum);
        assert_eq!(unframe("STATUS*"), Framed::BadChecksum);
        assert_eq!(unframe("STATUS*4"), Framed::BadChecksum);
        // A `*` inside the body is the body's.
        let l = with_checksum("OK {\"a\":\"*\"}");
        assert_eq!(unframe(&l), Framed::Checked("OK {\"a\":\"*\"}"));
        assert_eq!(unframe("2 * 3 = six"), Framed::Plain("2 * 3 = six"));
    }
}
