//! errand robots as VDA 5050 2.1 vehicles: master control's orders and instant actions over
//! MQTT, run as missions on the robot (docs/vda5050.md).
//!
//! `msg` reads the messages in; `order` is the order book (the specification's rules for
//! taking, stitching, progressing and cancelling orders); `vehicle` drives the robot through
//! `session` and publishes `state`, `visualization` and `factsheet`; `mqtt` is the broker
//! connection with its `connection` topic and last will. `fleet` places several simulated
//! vehicles in one ward.

pub mod fleet;
pub mod mqtt;
pub mod msg;
pub mod order;
pub mod vehicle;
