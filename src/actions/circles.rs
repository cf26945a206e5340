//! `detect_circles`: Hough circles (finger rings, bosses) in the tray camera's picture, in the
//! robot frame; with `within`, only those near the target.

use super::FLOAT;
use super::RobotWorld;
use crate::bt::{ActionContext, Status};
use crate::bt::{ActionSpec, ArgSpec, ArgType, OutputSpec, ValueType};
use crate::robot::Robot;

/// `detect_circles`: its signature, which `check` validates missions against.
pub const DETECT_CIRCLES: ActionSpec = ActionSpec {
    name: "detect_circles",
    doc: "Finds circles in the tray camera's picture with the gradient-direction Hough transform (e.g. the two finger rings of closed scissors).",
    args: &[
        ArgSpec::optional("min_r", FLOAT, "8", "smallest radius, px"),
        ArgSpec::optional("max_r", FLOAT, "60", "largest radius, px"),
        ArgSpec::maybe(
            "within",
            FLOAT,
            "only circles whose centre lies this near the target's centre, m",
        ),
        ArgSpec::maybe(
            "expect",
            ArgType::Count,
            "fail unless at least this many are found",
        ),
    ],
    outputs: &[OutputSpec {
        name: "circles",
        ty: ValueType::Any,
        doc: "the circles found, strongest first: x, y (robot frame, m), u, v (px), r (px), r_m, score",
    }],
    shorthand: None,
};

/// `detect_circles`: the tray camera's picture through `vision::hough`.
pub(super) struct DetectCircles;

impl<R: Robot> crate::bt::Action<RobotWorld<R>> for DetectCircles {
    fn start(&mut self, cx: &mut ActionContext<'_, RobotWorld<R>>) -> Status {
        let Some(camera) = cx.world.robot.geometry().camera.clone() else {
            return cx.fail("this robot has no camera");
        };
        let img = match cx.world.robot.capture() {
            Ok(i) => i,
            Err(e) => return cx.fail(format!("cannot see a tray: {e}")),
        };
        let (min_r, max_r) = match (cx.number("min_r"), cx.number("max_r")) {
            (Ok(a), Ok(b)) => (a, b),
            (Err(e), _) | (_, Err(e)) => return cx.fail(e),
        };
        if !(min_r >= 1.0 && max_r >= min_r && max_r <= 4096.0) {
            return cx.fail(format!(
                "the radius range {min_r}–{max_r} px is not 1 ≤ min_r ≤ max_r ≤ 4096"
            ));
        }
        let opts = crate::vision::hough::CircleOptions {
            min_r,
            max_r,
            ..Default::default()
        };
        let mut found = crate::vision::hough::detect_circles(&img, &opts);
        let within = cx.float("within");
        if let Some(d) = within {
            let (tx, ty) = match super::target::Target::read(cx) {
                Ok(t) => (t.cx, t.cy),
                Err(why) => return cx.fail(format!("`within` needs a target: {why}")),
            };
            let px = d * 1000.0 / camera.mm_per_px;
            found.retain(|c| (c.x - tx).hypot(c.y - ty) <= px);
        }
        let m = camera.mm_per_px / 1000.0;
        let list: rhai::Array = found
            .iter()
            .map(|c| {
                let [x, y] = camera.to_robot([c.x, c.y]);
                let mut e = rhai::Map::new();
                e.insert("x".into(), x.into());
                e.insert("y".into(), y.into());
                e.insert("u".into(), c.x.into());
                e.insert("v".into(), c.y.into());
                e.insert("r".into(), c.r.into());
                e.insert("r_m".into(), (c.r * m).into());
                e.insert("score".into(), c.score.into());
                rhai::Dynamic::from_map(e)
            })
            .collect();
        let n = list.len();
        cx.note(format!(
            "{n} circles{}",
            within.map_or(String::new(), |d| format!(
                " within {:.0} mm of the target",
                d * 1000.0
            ))
        ));
        if let Err(e) = cx.set("circles", list.into()) {
            return cx.fail(e);
        }
        match cx.int("expect") {
            Some(k) if (n as i64) < k => cx.fail(format!(
                "{} found, {k} expected",
                crate::diag::count(n, "circle", "circles")
            )),
            _ => Status::Success,
        }
    }
}
