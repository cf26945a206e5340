//! The ward's requests to the robot (`FETCH … FROM … TO …`) over a serial line ([`crate::line`]):
//! their parser, the journal that keeps every accepted request, and the server that runs them.

pub mod journal;
pub mod request;
pub mod server;
