//! Affine transforms between a template and an image, and the 4-DOF pose (x, y, angle, scale)
//! they carry.
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices come from loops bounded by the picture's own width and height, and every table is sized from them; `fuzz/` drives arbitrary pictures through this code (the `barcodes` and `identify` targets)"
)]

use nalgebra::{DMatrix, DVector};

/// `p' = [a b; c d] p + [tx; ty]`, stored as two rows `[a, b, tx]`, `[c, d, ty]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine(pub [[f64; 3]; 2]);

/// A weak pose in the image plane: where the template's centre lands, how it is turned
/// (radians, image axes: x right, y down, so positive turns clockwise on screen) and scaled.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pose4 {
    /// Image x of the template centre, pixels.
    pub x: f64,
    /// Image y of the template centre, pixels.
    pub y: f64,
    /// Rotation, radians.
    pub angle: f64,
    /// Scale (image pixels per template pixel).
    pub scale: f64,
}

impl Affine {
    /// The identity.
    pub const IDENTITY: Affine = Affine([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);

    /// Least-squares affine transform taking each `src[i]` to `dst[i]` (at least three points,
    /// not all on a line); solved by SVD.
    pub fn fit(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<Affine> {
        let n = src.len().min(dst.len());
        if n < 3 {
            return None;
        }
        let mut a = DMatrix::<f64>::zeros(2 * n, 6);
        let mut b = DVector::<f64>::zeros(2 * n);
        for i in 0..n {
            let [x, y] = src[i];
            a[(2 * i, 0)] = x;
            a[(2 * i, 1)] = y;
            a[(2 * i, 2)] = 1.0;
            a[(2 * i + 1, 3)] = x;
            a[(2 * i + 1, 4)] = y;
            a[(2 * i + 1, 5)] = 1.0;
            b[2 * i] = dst[i][0];
            b[2 * i + 1] = dst[i][1];
        }
        let svd = a.svd(true, true);
        // Degenerate (collinear) points leave a tiny singular value.
        let sv = &svd.singular_values;
        let (max, min) = (sv.max(), sv.min());
        if max.is_nan() || max <= 0.0 || min / max < 1e-9 {
            return None;
        }
        let p = svd.solve(&b, 1e-12).ok()?;
        let t = Affine([[p[0], p[1], p[2]], [p[3], p[4], p[5]]]);
        t.0.iter().flatten().all(|v| v.is_finite()).then_some(t)
    }

    /// The transform of a pose: template point `p` goes to `s R(angle) (p − center) + (x, y)`.
    pub fn from_pose(pose: &Pose4, center: [f64; 2]) -> Affine {
        let (s, c) = pose.angle.sin_cos();
        let (a, b, cc, d) = (
            pose.scale * c,
            -pose.scale * s,
            pose.scale * s,
            pose.scale * c,
        );
        Affine([
            [a, b, pose.x - a * center[0] - b * center[1]],
            [cc, d, pose.y - cc * center[0] - d * center[1]],
        ])
    }

    /// Where `p` goes.
    #[inline]
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let m = &self.0;
        [
            m[0][0] * p[0] + m[0][1] * p[1] + m[0][2],
            m[1][0] * p[0] + m[1][1] * p[1] + m[1][2],
        ]
    }

    /// The stretch `[a, b]` of the row at height `y` whose points `[x, y]` go inside the
    /// rectangle `[0, w] × [0, h]` (bounds solved for, so only up to rounding), `None` when
    /// none do.
    pub fn inside_along_row(&self, y: f64, w: f64, h: f64) -> Option<[f64; 2]> {
        let m = &self.0;
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for (row, size) in m.iter().zip([w, h]) {
            // row[0] x + c stays within 0..size.
            let c = row[1] * y + row[2];
            if row[0].abs() < 1e-12 {
                if !(-1e-6..=size + 1e-6).contains(&c) {
                    return None;
                }
                continue;
            }
            let (p, q) = (-c / row[0], (size - c) / row[0]);
            lo = lo.max(p.min(q));
            hi = hi.min(p.max(q));
        }
        (lo <= hi).then_some([lo, hi])
    }

    /// The pixels of image row `y`, within `x0..x1`, whose centres can go inside the rectangle
    /// `[0, w] × [0, h]`: [`Affine::inside_along_row`] with two pixels to spare either side for
    /// rounding, so every pixel that does lies in it (the caller tests each exactly).
    pub fn pixels_along_row(
        &self,
        y: usize,
        w: f64,
        h: f64,
        x0: usize,
        x1: usize,
    ) -> std::ops::Range<usize> {
        let Some([a, b]) = self
            .inside_along_row(y as f64 + 0.5, w, h)
            .filter(|_| x0 < x1)
        else {
            return x0..x0;
        };
        // A pixel's centre is x + 0.5.
        let clamp = |v: f64| v.clamp(x0 as f64, x1 as f64) as usize;
        let lo = clamp((a - 0.5).floor() - 2.0);
        lo..clamp((b - 0.5).ceil() + 3.0).max(lo)
    }

    /// The inverse, if the linear part is invertible.
    pub fn inverse(&self) -> Option<Affine> {
        let m = &self.0;
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        if det.abs() < 1e-12 || !det.is_finite() {
            return None;
        }
        let (a, b, c, d) = (m[1][1] / det, -m[0][1] / det, -m[1][0] / det, m[0][0] / det);
        Some(Affine([
            [a, b, -(a * m[0][2] + b * m[1][2])],
            [c, d, -(c * m[0][2] + d * m[1][2])],
        ]))
    }

    /// The 4-DOF pose it carries for a template centred at `center`: the centre's image, the
    /// rotation of the template's x axis, the square root of the area scale.
    pub fn pose(&self, center: [f64; 2]) -> Pose4 {
        let m = &self.0;
        let [x, y] = self.apply(center);
        let angle = m[1][0].atan2(m[0][0]);
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        Pose4 {
            x,
            y,
            angle,
            scale: det.abs().sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_recovers_a_pose_from_four_corners() {
        let pose = Pose4 {
            x: 812.5,
            y: 433.0,
            angle: 2.1,
            scale: 0.93,
        };
        let center = [210.0, 60.0];
        let t = Affine::from_pose(&pose, center);
        let src = [[138.0, 35.0], [198.0, 35.0], [198.0, 95.0], [138.0, 95.0]];
        let dst: Vec<[f64; 2]> = src.iter().map(|&p| t.apply(p)).collect();
        let fit = Affine::fit(&src, &dst).unwrap();
        let got = fit.pose(center);
        assert!((got.x - pose.x).abs() < 1e-6 && (got.y - pose.y).abs() < 1e-6);
        assert!(crate::geom::angle_diff(got.angle, pose.angle).abs() < 1e-9);
        assert!((got.scale - pose.scale).abs() < 1e-9);
        let back = fit.inverse().unwrap().apply(fit.apply([5.0, 7.0]));
        assert!((back[0] - 5.0).abs() < 1e-9 && (back[1] - 7.0).abs() < 1e-9);
    }

    #[test]
    fn collinear_points_have_no_fit() {
        let src = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]];
        assert!(Affine::fit(&src, &src).is_none());
        assert!(Affine::fit(&src[..2], &src[..2]).is_none());
    }
}
