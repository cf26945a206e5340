//! Several simulated vehicles in one ward (`errand fleet-sim`): a dock each, on free floor
//! near the ward's dock, far enough apart that their footprints do not touch.

use crate::world::Ward;

/// Room between two docked vehicles' footprints, metres.
const GAP_M: f64 = 0.3;

/// `n` start poses: the ward's dock first, then the nearest places on a 0.25 m lattice the
/// robot could stand on (free floor, reachable from the dock) whose footprints keep `GAP_M`
/// from every other, facing the dock's way. `Err`: the ward has no room for `n`.
pub fn docks(ward: &Ward, n: usize) -> Result<Vec<[f64; 3]>, String> {
    let Some(dock) = ward.location(&ward.dock).map(|l| l.pose) else {
        return Err(format!("the ward has no dock `{}`", ward.dock));
    };
    let mut poses = vec![dock];
    let apart = 2.0 * ward.radius_m + GAP_M;
    let (w, h) = ward.map.size_m();
    let step = 0.25;
    let mut spots: Vec<(f64, f64, f64)> = Vec::new();
    let (nx, ny) = ((w / step) as i64, (h / step) as i64);
    for j in 0..=ny {
        for i in 0..=nx {
            let x = ward.map.origin[0] + i as f64 * step;
            let y = ward.map.origin[1] + j as f64 * step;
            if ward.problem_at(x, y).is_none() {
                spots.push(((x - dock[0]).hypot(y - dock[1]), x, y));
            }
        }
    }
    spots.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (_, x, y) in spots {
        if poses.len() >= n {
            break;
        }
        // Also clear of every location, so a docked vehicle blocks none.
        let clear = poses.iter().all(|p| (p[0] - x).hypot(p[1] - y) >= apart)
            && ward
                .locations
                .iter()
                .all(|l| (l.pose[0] - x).hypot(l.pose[1] - y) >= apart);
        if clear {
            poses.push([x, y, dock[2]]);
        }
    }
    poses.truncate(n);
    if poses.len() < n {
        return Err(format!(
            "the ward has room for {} vehicles {apart:.2} m apart, not {n}",
            poses.len()
        ));
    }
    Ok(poses)
}
