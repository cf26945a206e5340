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

/// A calibrated camera (ROS `camera_info`, `plumb_bob`) and its pose over the work surface.
#[derive(Debug, Clone, PartialEq)]
pub struct Lens {
    /// Focal lengths, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// `plumb_bob` distortion: k1, k2, p1, p2, k3.
    pub dist: [f64; 5],
    /// The optical centre's height over the surface, metres.
    pub height_m: f64,
    /// How far the optical axis leans forward from straight down, radians.
    pub tilt: f64,
}

impl Lens {
    /// Normalised ideal coordinates → distorted ones (OpenCV's and ROS's `plumb_bob`).
    pub fn distort(&self, [x, y]: [f64; 2]) -> [f64; 2] {
        let [k1, k2, p1, p2, k3] = self.dist;
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        [
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        ]
    }

    /// Distorted normalised coordinates → ideal ones, by fixed-point iteration as OpenCV's
    /// `undistortPoints` does (converges for any lens a calibration would accept).
    pub fn undistort(&self, d: [f64; 2]) -> [f64; 2] {
        let mut p = d;
        for _ in 0..20 {
            let q = self.distort(p);
            let e = [q[0] - d[0], q[1] - d[1]];
            p = [p[0] - e[0], p[1] - e[1]];
            if e[0].abs() + e[1].abs() < 1e-12 {
                break;
            }
        }
        p
    }

    /// A pixel → ideal normalised coordinates.
    pub fn normalised(&self, px: [f64; 2]) -> [f64; 2] {
        self.undistort([(px[0] - self.cx) / self.fx, (px[1] - self.cy) / self.fy])
    }

    /// Ideal normalised coordinates → a pixel.
    pub fn pixel(&self, n: [f64; 2]) -> [f64; 2] {
        let d = self.distort(n);
        [d[0] * self.fx + self.cx, d[1] * self.fy + self.cy]
    }

    /// Where the ray through normalised `n` meets the surface: metres forward of the point
    /// below the optical axis' foot and to the left (the axis' foot is at `[0, 0]`); `None` for
    /// a ray that does not reach it.
    pub fn on_surface(&self, [x, y]: [f64; 2]) -> Option<[f64; 2]> {
        // Camera frame: x image right (the robot's right), y image down (towards the robot),
        // z the optical axis, leaning forward by `tilt` from straight down.
        let (s, c) = self.tilt.sin_cos();
        let down = y * s + c;
        if down <= 1e-9 {
            return None;
        }
        let t = self.height_m / down;
        // From the optical centre, which stands `height tan(tilt)` behind the axis' foot.
        Some([t * (s - y * c) - self.height_m * s / c, -t * x])
    }

    /// Where a surface point (as [`Lens::on_surface`] gives it) is seen: normalised coordinates.
    pub fn seen_at(&self, [f, l]: [f64; 2]) -> Option<[f64; 2]> {
        let (s, c) = self.tilt.sin_cos();
        let f = f + self.height_m * s / c;
        let (x, y, z) = (-l, -f * c + self.height_m * s, f * s + self.height_m * c);
        (z > 1e-9).then(|| [x / z, y / z])
    }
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
