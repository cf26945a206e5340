//! Plane geometry shared by navigation, vision, the simulator and the pictures: angles wrapped
//! one way everywhere, so a heading computed in one module compares equal in another, and the
//! points every drawing walks along a segment.
//!
//! Architecture invariant: a leaf; it depends on nothing in errand.

use std::f64::consts::{PI, TAU};

/// Angle wrapped to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI { w + TAU } else { w }
}

/// The difference `a − b` of two angles, wrapped to (−π, π].
pub fn angle_diff(a: f64, b: f64) -> f64 {
    wrap_angle(a - b)
}

/// `n + 1` evenly spaced points from `a` to `b`, both ends included (`n` is at least 1): what a
/// line is drawn through, whatever it is drawn on.
pub fn points_along(a: [f64; 2], b: [f64; 2], n: usize) -> impl Iterator<Item = [f64; 2]> {
    let n = n.max(1);
    (0..=n).map(move |i| {
        let t = i as f64 / n as f64;
        [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angles_wrap_into_one_half_open_turn() {
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
        assert_eq!(wrap_angle(-PI), PI);
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(0.25), 0.25);
        assert!((angle_diff(0.1, 2.0 * PI - 0.1) - 0.2).abs() < 1e-12);
        assert!((angle_diff(-3.0, 3.0) - (2.0 * PI - 6.0)).abs() < 1e-12);
    }

    #[test]
    fn a_segment_is_walked_end_to_end() {
        let p: Vec<[f64; 2]> = points_along([0.0, 0.0], [2.0, 4.0], 2).collect();
        assert_eq!(p, vec![[0.0, 0.0], [1.0, 2.0], [2.0, 4.0]]);
        assert_eq!(points_along([1.0, 1.0], [1.0, 1.0], 0).count(), 2);
    }
}
