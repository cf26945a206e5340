//! Commands of the command line that have grown their own file.

pub mod link;
pub mod vision;
