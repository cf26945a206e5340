//! Ellipses (tilted circles): RANSAC conic fits at centres the circle test cannot explain.

use super::*;

/// A conic `A x² + B xy + C y² + D x + E y + F = 0` through points (least squares, algebraic:
/// the smallest right singular vector of the design matrix), coordinates relative to `o` and
/// divided by `k` for conditioning.
pub(super) fn conic(pts: &[(f64, f64)], o: (f64, f64), k: f64) -> Option<[f64; 6]> {
    let n = pts.len().max(6);
    let mut m = nalgebra::DMatrix::<f64>::zeros(n, 6);
    for (i, &(x, y)) in pts.iter().enumerate() {
        let (u, v) = ((x - o.0) / k, (y - o.1) / k);
        for (j, t) in [u * u, u * v, v * v, u, v, 1.0].into_iter().enumerate() {
            m[(i, j)] = t;
        }
    }
    let svd = m.svd(false, true);
    let vt = svd.v_t?;
    let (mut best, mut sv) = (0, f64::INFINITY);
    for (i, &s) in svd.singular_values.iter().enumerate() {
        if s < sv {
            sv = s;
            best = i;
        }
    }
    // A thin SVD of fewer than 6 rows lacks the null vector: padded to 6 rows above, so the
    // smallest singular value's row is it.
    let r = vt.row(best);
    Some([r[0], r[1], r[2], r[3], r[4], r[5]])
}

/// Centre, semi-axes (a ≥ b) and the major axis's angle of an ellipse conic (in the scaled,
/// shifted frame of [`conic`]); `None` if it is not a real ellipse.
pub(super) fn ellipse_of(c: [f64; 6]) -> Option<(f64, f64, f64, f64, f64)> {
    let [a, b, cc, d, e, f] = c;
    let det = 4.0 * a * cc - b * b;
    if det <= 1e-12 {
        return None;
    }
    let x0 = (b * e - 2.0 * cc * d) / det;
    let y0 = (b * d - 2.0 * a * e) / det;
    let f0 = a * x0 * x0 + b * x0 * y0 + cc * y0 * y0 + d * x0 + e * y0 + f;
    // Eigenvalues of [[a, b/2], [b/2, c]].
    let (m, q) = ((a + cc) / 2.0, ((a - cc) / 2.0).hypot(b / 2.0));
    let (l1, l2) = (m - q, m + q);
    let (s1, s2) = (-f0 / l1, -f0 / l2);
    if !(s1 > 0.0 && s2 > 0.0) {
        return None;
    }
    // θ: the direction of the eigenvector of l2 (the larger eigenvalue); its semi-axis is
    // √s2, the one across it (θ + π/2, l1's) √s1.
    let theta = 0.5 * b.atan2(a - cc);
    let (major, minor, angle) = if s1 >= s2 {
        (s1.sqrt(), s2.sqrt(), theta + std::f64::consts::FRAC_PI_2)
    } else {
        (s2.sqrt(), s1.sqrt(), theta)
    };
    Some((x0, y0, major, minor, angle.rem_euclid(std::f64::consts::PI)))
}

/// An ellipse (a tilted circle) around a centre the circle test could not explain: edge pixels
/// whose gradient points roughly at it, a conic through random fives of them (RANSAC), the one
/// most of them lie on refitted to those; kept when its edge covers `min_score` of it.
pub(super) fn fit_ellipse(e: &Edges, o: &CircleOptions, cx: f64, cy: f64) -> Option<Circle> {
    let mut pts: Vec<(f64, f64, f32, f32)> = Vec::new();
    in_band(
        e,
        cx,
        cy,
        0.5 * o.min_r,
        o.max_r + 1.0,
        0.7f32.cos(),
        |k, dx, dy, _, _| {
            let (gx, gy) = e.dir[k];
            pts.push((cx + dx, cy + dy, gx, gy));
        },
    );
    if pts.len() < 24 {
        return None;
    }
    let k = o.max_r.max(1.0);
    let inliers_of = |c: [f64; 6], tol: f64| -> Vec<usize> {
        let [a, b, cc, d, ee, _] = c;
        (0..pts.len())
            .filter(|&i| {
                let (x, y, gx, gy) = pts[i];
                let (u, v) = ((x - cx) / k, (y - cy) / k);
                let q = a * u * u + b * u * v + cc * v * v + d * u + ee * v + c[5];
                let (qx, qy) = (2.0 * a * u + b * v + d, b * u + 2.0 * cc * v + ee);
                let g = qx.hypot(qy);
                if g < 1e-12 {
                    return false;
                }
                // Sampson distance in pixels; the edge's gradient along the conic's normal.
                let dist = (q / g).abs() * k;
                let along = ((qx * gx as f64 + qy * gy as f64) / g).abs();
                dist <= tol && along >= 0.94
            })
            .collect()
    };
    let plausible = |c: [f64; 6]| -> bool {
        ellipse_of(c).is_some_and(|(x0, y0, a, b, _)| {
            let (a, b) = (a * k, b * k);
            (x0 * k).hypot(y0 * k) < 0.35 * a + 3.0
                && a <= o.max_r * 1.05
                && b >= 0.5 * o.min_r
                && b / a >= 0.3
        })
    };
    let mut seed = (cx.to_bits() ^ cy.to_bits().rotate_left(17)) | 1;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let mut best: Vec<usize> = Vec::new();
    for _ in 0..500 {
        let mut pick = [0usize; 5];
        for p in pick.iter_mut() {
            *p = (next() % pts.len() as u64) as usize;
        }
        let five: Vec<(f64, f64)> = pick.iter().map(|&i| (pts[i].0, pts[i].1)).collect();
        let Some(c) = conic(&five, (cx, cy), k) else {
            continue;
        };
        if !plausible(c) {
            continue;
        }
        let inl = inliers_of(c, 1.0);
        if inl.len() > best.len() {
            best = inl;
        }
    }
    if best.len() < 12 {
        return None;
    }
    let mut c = conic(
        &best
            .iter()
            .map(|&i| (pts[i].0, pts[i].1))
            .collect::<Vec<_>>(),
        (cx, cy),
        k,
    )?;
    for _ in 0..2 {
        let inl = inliers_of(c, 1.0);
        if inl.len() < 12 {
            return None;
        }
        c = conic(
            &inl.iter()
                .map(|&i| (pts[i].0, pts[i].1))
                .collect::<Vec<_>>(),
            (cx, cy),
            k,
        )?;
    }
    if !plausible(c) {
        return None;
    }
    let (x0, y0, a, b, angle) = ellipse_of(c)?;
    let (ex, ey, a, b) = (cx + x0 * k, cy + y0 * k, a * k, b * k);
    // Coverage: 64 sectors of the ellipse's own angle.
    let mut hit = [false; 64];
    let (sa, ca) = angle.sin_cos();
    for i in inliers_of(c, 1.0) {
        let (dx, dy) = (pts[i].0 - ex, pts[i].1 - ey);
        let (u, v) = (dx * ca + dy * sa, -dx * sa + dy * ca);
        let t = (v / b).atan2(u / a) + std::f64::consts::PI;
        hit[((t / std::f64::consts::TAU * 64.0) as usize).min(63)] = true;
    }
    let score = hit.iter().filter(|&&h| h).count() as f64 / 64.0;
    (score >= o.min_score).then(|| Circle {
        x: ex,
        y: ey,
        r: (a * b).sqrt(),
        inner_r: None,
        score,
        ellipse: Some([a, b, angle]),
    })
}
