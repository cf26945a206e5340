//! Vision: finding, in a cluttered tray, which instruments lie on top and where to grip one (the
//! seed's section III), with the DataMatrix reader, the template library and the scene renderer
//! it needs.

pub mod bitmask;
pub mod datamatrix;
pub mod eoh;
pub mod eval;
pub mod geometry;
pub mod handeye;
pub mod hough;
pub mod hybrid;
pub mod identify;
pub mod library;
pub mod overlay;
pub mod photos;
pub mod picture;
pub mod raster;
pub mod rings;
pub mod scene;
pub mod shape;
pub mod synth;
pub mod threads;
