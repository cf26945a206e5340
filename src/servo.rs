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
//! keeps those columns.
//!
//! The seed's second law, set-based (non-vector space) control, takes the features as a *set*
//! `S` (no feature is paired with its desired one) and stabilises it at the desired set `Ŝ`:
//!
//! ```text
//! u = −α · D(S) / (D(S)ᵀ D(S)) · [ Σ_{x∈S} d²_Ŝ(x) + Σ_{x̂∈Ŝ} d²_S(x̂) ]
//! ```
//!
//! with `d_A(x)` the distance from `x` to the nearest point `Π_A(x)` of the set `A`. The seed
//! leaves `D(S)` to its source; for a finite set of image points moving by `ẋ = L(x) u` it is
//! the derivative of the bracket `W` along `u` (halved), which follows from the definition:
//!
//! ```text
//! D(S) = Σ_{x∈S} L(x)ᵀ (x − Π_Ŝ(x)) − Σ_{x̂∈Ŝ} L(Π_S(x̂))ᵀ (x̂ − Π_S(x̂))
//! ```
//!
//! so that `Ẇ = 2 D(S)ᵀ u = −2α W`: the bracket falls as `e^(−2αt)` wherever `D(S) ≠ 0`
//! (in the vector-space case, with each nearest point the matching one, `W = 2 ‖e‖²` and
//! `D = 2 Lᵀ e`). [`set_velocity`] is this law; [`velocity`] the classic one.
#![allow(
    clippy::indexing_slicing,
    reason = "fixed-size feature and Jacobian tables: indices run over the 4 corners and 6 degrees of freedom the tables are sized for"
)]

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

/// The set-based law: the camera velocity taking the feature set `s` (points at depths `z`)
/// to the set `desired`, neither ordered, using the velocity components `dofs` marks; `gain` is
/// α. `None` when a set is empty, a depth is not positive, or `D(S)` vanishes away from the
/// goal (a point where the law cannot tell which way to go).
pub fn set_velocity(
    s: &[[f64; 2]],
    desired: &[[f64; 2]],
    z: &[f64],
    gain: f64,
    dofs: [bool; 6],
    step: Option<f64>,
) -> Option<[f64; 6]> {
    if s.is_empty() || desired.is_empty() || s.len() != z.len() {
        return None;
    }
    if z.iter().any(|&d| !(d.is_finite() && d > 1e-6)) {
        return None;
    }
    let nearest = |p: [f64; 2], set: &[[f64; 2]]| -> (usize, f64) {
        set.iter()
            .enumerate()
            .map(|(i, q)| (i, (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f64::INFINITY))
    };
    // The pairs the two sums make: (point of S whose motion counts, its sign, the residual).
    let mut pairs = Vec::with_capacity(s.len() + desired.len());
    let mut bracket = 0.0;
    for (i, &x) in s.iter().enumerate() {
        let (j, d2) = nearest(x, desired);
        bracket += d2;
        pairs.push((i, 1.0, [x[0] - desired[j][0], x[1] - desired[j][1]]));
    }
    for &xh in desired {
        let (j, d2) = nearest(xh, s);
        bracket += d2;
        pairs.push((j, -1.0, [xh[0] - s[j][0], xh[1] - s[j][1]]));
    }
    if bracket == 0.0 {
        return Some([0.0; 6]);
    }
    let rows: Vec<[[f64; 6]; 2]> = s
        .iter()
        .zip(z)
        .map(|(p, &z)| point_rows(p[0], p[1], z))
        .collect();
    let mut d = [0.0f64; 6];
    for &(i, sign, e) in &pairs {
        for (c, dc) in d.iter_mut().enumerate() {
            if dofs[c] {
                *dc += sign * (rows[i][0][c] * e[0] + rows[i][1][c] * e[1]);
            }
        }
    }
    let dd: f64 = d.iter().map(|v| v * v).sum();
    if !dd.is_finite() || dd <= 1e-24 || !bracket.is_finite() {
        return None;
    }
    // The seed's step along −D, held to where the linearised bracket is least: moving by −κD
    // changes each residual by ∓κ L D, and Σ r·(±L D) = DᵀD, so the least is at
    // κ = DᵀD / Σ‖L D‖². Past it a discrete step would overshoot in the directions L moves
    // features most (the continuous law never does).
    let moved: f64 = pairs
        .iter()
        .map(|&(i, _, _)| {
            let m = |r: usize| (0..6).map(|c| rows[i][r][c] * d[c]).sum::<f64>();
            m(0).powi(2) + m(1).powi(2)
        })
        .sum();
    let mut k = gain * bracket / dd;
    if let Some(dt) = step.filter(|&dt| dt > 0.0 && moved > 0.0) {
        k = k.min(dd / moved / dt);
    }
    let out = d.map(|v| -k * v);
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// The seed's bracket for two point sets: `Σ_{x∈S} d²_Ŝ(x) + Σ_{x̂∈Ŝ} d²_S(x̂)` (0 when the
/// sets are equal, whatever their order).
pub fn set_distance(s: &[[f64; 2]], desired: &[[f64; 2]]) -> f64 {
    let one_way = |a: &[[f64; 2]], b: &[[f64; 2]]| -> f64 {
        a.iter()
            .map(|p| {
                b.iter()
                    .map(|q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
                    .fold(f64::INFINITY, f64::min)
            })
            .sum()
    };
    one_way(s, desired) + one_way(desired, s)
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

    /// A code's corners 1 cm apart on the table, and a camera 12 cm straight above it.
    fn code_from_above() -> ([[f64; 3]; 4], CameraPose) {
        let pts = [
            [0.02, 0.01, 0.0],
            [0.03, 0.01, 0.0],
            [0.03, 0.02, 0.0],
            [0.02, 0.02, 0.0],
        ];
        (pts, CameraPose::new([-0.025, -0.015, 0.12], [0.0; 3]))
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
        assert!(v.windows(2).all(|w| w[1] <= w[0] * 1.0001), "{v:?}");
        assert!(v[n - 1] < v[0] / 100.0);
        let goal = CameraPose::new([0.0, 0.0, 0.75], [0.0; 3]);
        assert!((cam.t - goal.t).norm() < 2e-3, "{:?}", cam.t);
    }

    /// The set-based law on a set given in another order, six velocities: the bracket W falls
    /// at every step, first as e^(−2αt); then slower, as the seed's choice of u (the shortest
    /// with Ẇ = −2αW, along D) is a steepest descent, slow along the directions the features
    /// hardly move in.
    #[test]
    fn set_based_servoing_converges_without_correspondences() {
        let (pts, _, _) = scenario();
        let goal = CameraPose::new([0.0, 0.0, 0.75], [0.0; 3]);
        // The desired set, listed in another order than the scene's points.
        let desired: Vec<[f64; 2]> = [2, 0, 3, 1]
            .iter()
            .map(|&i| goal.project(pts[i]).0)
            .collect();
        let d = std::f64::consts::PI / 180.0;
        let mut cam = CameraPose::new([0.05, -0.03, 0.9], [4.0 * d, -3.0 * d, 15.0 * d]);
        let (alpha, dt) = (0.5, 0.04);
        let mut w = Vec::new();
        for _ in 0..400 {
            let (s, z): (Vec<[f64; 2]>, Vec<f64>) = pts.iter().map(|p| cam.project(*p)).unzip();
            w.push(set_distance(&s, &desired));
            let v = set_velocity(&s, &desired, &z, alpha, [true; 6], Some(dt)).unwrap();
            cam = cam.moved(v, dt);
        }
        assert!(w.windows(2).all(|p| p[1] < p[0]), "{w:?}");
        let per_step = (w[100] / w[0]).powf(1.0 / 100.0);
        let want = (-2.0 * alpha * dt).exp();
        assert!((per_step - want).abs() < 0.005, "{per_step} vs {want}");
        assert!(w[399] < 5e-4 * w[0], "{}", w[399]);
        // A set is a set: the same velocity whatever order the features come in.
        let (s, z): (Vec<[f64; 2]>, Vec<f64>) = pts.iter().map(|p| cam.project(*p)).unzip();
        let a = set_velocity(&s, &desired, &z, alpha, [true; 6], Some(dt)).unwrap();
        let (mut s2, mut z2) = (s.clone(), z.clone());
        s2.reverse();
        z2.reverse();
        let b = set_velocity(&s2, &desired, &z2, alpha, [true; 6], Some(dt)).unwrap();
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12));
        let at_goal = set_velocity(&desired, &desired, &[0.75; 4], 0.5, [true; 6], None);
        assert_eq!(at_goal, Some([0.0; 6]));
        assert!(set_velocity(&[], &desired, &[], 0.5, [true; 6], None).is_none());
    }

    /// The gripper camera's case: translation only, looking down on a code 1 cm across from
    /// 12 cm, the arm 8 mm off; the corners unordered. It ends within 0.1 mm.
    #[test]
    fn set_based_servoing_of_a_gripper_camera() {
        let (pts, goal) = code_from_above();
        let desired: Vec<[f64; 2]> = [3, 1, 0, 2]
            .iter()
            .map(|&i| goal.project(pts[i]).0)
            .collect();
        let mut cam = CameraPose::new([-0.031, -0.01, 0.12], [0.0; 3]);
        let dt = 0.05;
        let mut w = Vec::new();
        for _ in 0..200 {
            let (s, z): (Vec<_>, Vec<_>) = pts.iter().map(|p| cam.project(*p)).unzip();
            w.push(set_distance(&s, &desired));
            let v = set_velocity(
                &s,
                &desired,
                &z,
                2.0,
                [true, true, true, false, false, false],
                Some(dt),
            )
            .unwrap();
            cam = cam.moved(v, dt);
        }
        assert!(w.windows(2).all(|p| p[1] <= p[0]), "{w:?}");
        assert!((cam.t - goal.t).norm() < 1e-4, "{:?}", cam.t);
    }

    /// From the four-point scenario's start (50° about the axis) the set-based law turns the
    /// camera on towards the square's other fit a quarter turn on (the same set), but crawls:
    /// the bracket only halves in 600 steps. (BENCHMARKS.md has the figures.)
    #[test]
    fn set_based_servoing_from_fifty_degrees() {
        let (pts, start, desired) = scenario();
        let mut cam = start;
        let mut w = Vec::new();
        for _ in 0..600 {
            let (s, z): (Vec<[f64; 2]>, Vec<f64>) = pts.iter().map(|p| cam.project(*p)).unzip();
            w.push(set_distance(&s, &desired));
            let Some(v) = set_velocity(&s, &desired, &z, 0.5, [true; 6], Some(0.04)) else {
                break;
            };
            cam = cam.moved(v, 0.04);
        }
        assert_eq!(w.len(), 600);
        assert!(w.windows(2).all(|p| p[1] <= p[0]));
        assert!(
            w[599] < 0.6 * w[0] && w[599] > 0.1 * w[0],
            "{} → {}",
            w[0],
            w[599]
        );
        assert!(cam.r.scaled_axis().z > 50f64.to_radians());
    }

    #[test]
    fn translation_only_servoing_of_a_gripper_camera() {
        // A camera looking straight down that can only translate reaches the features of a
        // translated copy of its view.
        let (pts, goal) = code_from_above();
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
