//! The serial link: lines with NMEA-style checksums ([`line`]), and the ward's requests to the
//! robot (`FETCH … FROM … TO …`): their parser, the journal that keeps every accepted request,
//! and the server that runs them.

pub mod journal;
pub mod line;
pub mod request;
pub mod server;
