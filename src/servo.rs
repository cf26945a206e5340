//! Image-based visual servoing (the seed's section V): drive a camera until image features reach
//! their desired positions, with the classic law
//!
//! ```text
//! v = −λ L⁺ e,    e = s − s*
//! ```
//!
//! where `s` stacks point features in normalised image coordinates (unit focal length), `L`
//! stacks each point's interaction matrix
//!
//! ```text
//! [ −1/Z    0    x/Z    xy     −(1+x²)   y ]
//! [   0   −1/Z   y/Z   1+y²    −xy      −x ]
//! ```
//!
//! and `v = (vx, vy, vz, ωx, ωy, ωz)` is the camera's velocity in its own frame. A controller
//! may use only some of the six (the arm's gripper camera translates but does not turn): `L` then
//! keeps those columns. The set-based (non-vector space) controller of the seed is not here: its
//! `D(S)` is not given in a form that can be implemented as stated.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

/// The interaction matrix rows of one point at normalised (x, y) and depth z.
pub fn point_rows(x: f64, y: f64, z: f64) -> [[f64; 6]; 2] {
    [
        [-1.0 / z, 0.0, x / z, x * y, -(1.0 + x * x), y],
        [0.0, -1.0 / z, y / z, 1.0 + y * y, -x * y, -x],
    ]
}

/// One step of the law: the camera velocity for features `s` (at depths `z`) towards `desired`,
/// using the velocity components `dofs` marks (the others are 0). `None` when the features do
/// not match up or `L` has no usable rank.
pub fn velocity(
    s: &[[f64; 2]],
    desired: &[[f64; 2]],
    z: &[f64],
    gain: f64,
    dofs: [bool; 6],
) -> Option<[f64; 6]> {
    if s.len() != desired.len() || s.len() != z.len() || s.is_empty() {
        return None;
    }
    if z.iter().any(|&d| !(d.is_finite() && d > 1e-6)) {
        return None;
    }
    let cols: Vec<usize> = (0..6).filter(|&i| dofs[i]).collect();
    let n = s.len();
    let mut l = DMatrix::<f64>::zeros(2 * n, cols.len());
    let mut e = DVector::<f64>::zeros(2 * n);
    for i in 0..n {
        let rows = point_rows(s[i][0], s[i][1], z[i]);
        for (k, &c) in cols.iter().enumerate() {
            l[(2 * i, k)] = rows[0][c];
            l[(2 * i + 1, k)] = rows[1][c];
        }
        e[2 * i] = s[i][0] - desired[i][0];
        e[2 * i + 1] = s[i][1] - desired[i][1];
    }
    let pinv = l.pseudo_inverse(1e-9).ok()?;
    let v = -(pinv * e) * gain;
    let mut out = [0.0; 6];
    for (k, &c) in cols.iter().enumerate() {
        out[c] = v[k];
    }
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// The norm of `s − desired`.
pub fn error(s: &[[f64; 2]], desired: &[[f64; 2]]) -> f64 {
    s.iter()
        .zip(desired)
        .map(|(a, b)| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// A camera's pose as `cMo`: a point of the scene `X_o` is `R X_o + t` in the camera frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// Rotation from the scene's frame to the camera's.
    pub r: Rotation3<f64>,
    /// The scene's origin in the camera's frame.
    pub t: Vector3<f64>,
}

impl CameraPose {
    /// The pose of a camera at `position` (in the scene frame) turned by `axis_angle`, both as in
    /// ViSP's `vpHomogeneousMatrix(tx, ty, tz, θux, θuy, θuz)` for `cMo`.
    pub fn new(t: [f64; 3], axis_angle: [f64; 3]) -> Self {
        CameraPose {
            r: Rotation3::from_scaled_axis(Vector3::from(axis_angle)),
            t: Vector3::from(t),
        }
    }

    /// A scene point in normalised image coordinates and its depth.
    pub fn project(&self, p: [f64; 3]) -> ([f64; 2], f64) {
        let c = self.r * Vector3::from(p) + self.t;
        ([c.x / c.z, c.y / c.z], c.z)
    }

    /// The camera moved by velocity `v` (its own frame) for `dt`: the exact exponential of the
    /// twist, as ViSP's `vpExponentialMap::direct`.
    pub fn moved(&self, v: [f64; 6], dt: f64) -> Self {
        let u = Vector3::new(v[0], v[1], v[2]) * dt;
        let w = Vector3::new(v[3], v[4], v[5]) * dt;
        let th = w.norm();
        let dr = Rotation3::from_scaled_axis(w);
        let k = w.cross_matrix();
        let vmat = if th < 1e-12 {
            Matrix3::identity()
        } else {
            Matrix3::identity()
                + k * ((1.0 - th.cos()) / (th * th))
                + k * k * ((th - th.sin()) / (th * th * th))
        };
        let dt_ = vmat * u;
        // cMo' = (cMc')⁻¹ cMo, with cMc' = (dr, dt_).
        let inv_r = dr.inverse();
        CameraPose {
            r: inv_r * self.r,
            t: inv_r * (self.t - dt_),
        }
    }
}

/// One iteration of a simulated servo.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// ‖s − s*‖ before the step.
    pub error: f64,
    /// The velocity commanded.
    pub velocity: [f64; 6],
}

/// Servos a simulated camera from `start` on the scene `points` to `desired` features: at most
/// `iterations` steps of `dt`, gain `gain`, interaction matrices at the current features and
/// depths. Stops early when the error is below `tolerance`.
pub fn simulate(
    points: &[[f64; 3]],
    start: CameraPose,
    desired: &[[f64; 2]],
    gain: f64,
    dt: f64,
    iterations: usize,
    tolerance: f64,
) -> (Vec<Step>, CameraPose) {
    let mut cam = start;
    let mut steps = Vec::new();
    for _ in 0..iterations {
        let (s, z): (Vec<[f64; 2]>, Vec<f64>) = points.iter().map(|p| cam.project(*p)).unzip();
        let e = error(&s, desired);
        if e < tolerance {
            steps.push(Step {
                error: e,
                velocity: [0.0; 6],
            });
            break;
        }
        let Some(v) = velocity(&s, desired, &z, gain, [true; 6]) else {
            break;
        };
        steps.push(Step {
            error: e,
            velocity: v,
        });
        cam = cam.moved(v, dt);
    }
    (steps, cam)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ViSP's four-point IBVS tutorial: points at ±0.1 m, desired 0.75 m in front, start at
    /// (0.15, −0.1, 1.0) turned (10°, −10°, 50°), λ = 0.5, 40 ms steps.
    fn scenario() -> (Vec<[f64; 3]>, CameraPose, Vec<[f64; 2]>) {
        let pts = vec![
            [-0.1, -0.1, 0.0],
            [0.1, -0.1, 0.0],
            [0.1, 0.1, 0.0],
            [-0.1, 0.1, 0.0],
        ];
        let d = std::f64::consts::PI / 180.0;
        let start = CameraPose::new([0.15, -0.1, 1.0], [10.0 * d, -10.0 * d, 50.0 * d]);
        let goal = CameraPose::new([0.0, 0.0, 0.75], [0.0; 3]);
        let desired = pts.iter().map(|p| goal.project(*p).0).collect();
        (pts, start, desired)
    }

    #[test]
    fn the_four_point_scenario_converges() {
        let (pts, start, desired) = scenario();
        let (steps, cam) = simulate(&pts, start, &desired, 0.5, 0.04, 2000, 1e-3);
        let e: Vec<f64> = steps.iter().map(|s| s.error).collect();
        // The error falls at every step, as e(t) = e(0)·exp(−λt) for the linearised system.
        assert!(e.windows(2).all(|w| w[1] < w[0]), "{e:?}");
        // After 150 steps (6 s): e^−3 of the start, within 15 %.
        let ratio = e[150] / e[0];
        assert!((ratio / (-3.0f64).exp() - 1.0).abs() < 0.15, "{ratio}");
        // The feature error as ViSP's tutorials measure it, `task.getError().sumSquare()`
        // (‖s − s*‖²): below 1e-3 within the tutorial's 150 iterations, first at ≈ 135 (where
        // ‖e‖ = e0·exp(−λ·dt·k) reaches √1e-3).
        let first = e.iter().position(|&x| x * x < 1e-3).unwrap();
        assert!((125..=145).contains(&first), "{first}");
        assert!(e[150] * e[150] < 1e-3, "{}", e[150] * e[150]);
        // The norm itself is below 1e-3 after ln(e0/1e-3)/(λ·dt) ≈ 308 steps.
        let n = e.len() - 1;
        assert!(
            e[n] < 1e-3 && (280..=330).contains(&n),
            "{n} steps, {}",
            e[n]
        );
        // The camera's speed falls too, and it ends where it should.
        let speed = |s: &Step| s.velocity.iter().map(|v| v * v).sum::<f64>().sqrt();
        let v: Vec<f64> = steps[..n].iter().map(speed).collect();
        assert!(v[10..].windows(2).all(|w| w[1] <= w[0] * 1.0001), "{v:?}");
        assert!(v[n - 1] < v[0] / 100.0);
        let goal = CameraPose::new([0.0, 0.0, 0.75], [0.0; 3]);
        assert!((cam.t - goal.t).norm() < 2e-3, "{:?}", cam.t);
    }

    #[test]
    fn translation_only_servoing_of_a_gripper_camera() {
        // A camera looking straight down that can only translate reaches the features of a
        // translated copy of its view.
        let pts = [
            [0.02, 0.01, 0.0],
            [0.03, 0.01, 0.0],
            [0.03, 0.02, 0.0],
            [0.02, 0.02, 0.0],
        ];
        let goal = CameraPose::new([-0.025, -0.015, 0.12], [0.0; 3]);
        let desired: Vec<[f64; 2]> = pts.iter().map(|p| goal.project(*p).0).collect();
        let mut cam = CameraPose::new([-0.03, -0.01, 0.2], [0.0; 3]);
        for _ in 0..400 {
            let (s, z): (Vec<_>, Vec<_>) = pts.iter().map(|p| cam.project(*p)).unzip();
            let v = velocity(
                &s,
                &desired,
                &z,
                2.0,
                [true, true, true, false, false, false],
            )
            .unwrap();
            cam = cam.moved(v, 0.05);
        }
        assert!((cam.t - goal.t).norm() < 1e-6, "{:?}", cam.t);
        assert!(velocity(&[[0.0, 0.0]], &[[0.0, 0.0]], &[0.0], 1.0, [true; 6]).is_none());
    }
}
