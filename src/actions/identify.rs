//! `identify`: the tray camera's picture through the vision pipeline (`vision::identify`),
//! with the choices a mission asks for (an item, a kind, what lies on a buried one) and the
//! lessons of failed picks.
#![allow(
    clippy::indexing_slicing,
    reason = "indices of an identification into its own `instruments` and `occlusions`, made by `vision::identify` for those vectors"
)]

use super::target::Target;
use super::{ITEM, TEXT};
use crate::bt::{ActionSpec, ArgSpec, ArgType, OutputSpec, ValueType};

/// `identify`: its signature, which `check` validates missions against.
pub const IDENTIFY: ActionSpec = ActionSpec {
    name: "identify",
    doc: "Captures the tray, reads every DataMatrix code, estimates poses, reasons about occlusion and chooses an instrument that nothing lies on, with its pick point. Fails with the reason (e.g. \"occluded by X, Y\") when nothing pickable is seen.",
    args: &[
        ArgSpec::maybe(
            "item",
            ITEM,
            "the instrument wanted; any pickable one when not given",
        ),
        ArgSpec::maybe(
            "kind",
            TEXT,
            "only instruments of this kind (scissors, forceps, ...)",
        ),
        ArgSpec::maybe(
            "on_kind",
            TEXT,
            "only instruments lying on instruments of this kind (to dig one out), as `on` does for one instrument",
        ),
        ArgSpec::maybe(
            "on",
            ITEM,
            "only instruments lying on this one (to dig it out); when its code is hidden, those lying on unidentified parts of the pile",
        ),
        ArgSpec::optional(
            "by",
            ArgType::Choice(&["any", "code"]),
            "any",
            "`code`: only instruments whose code is read count as known; `any`: also those identified by their shape (where no code explains a part of the pile)",
        ),
        ArgSpec::optional(
            "min_confidence",
            super::FLOAT,
            "0.85",
            "an instrument identified by shape less surely than this (0 to 1) stays unknown",
        ),
        ArgSpec::optional(
            "unknown",
            ArgType::Value(ValueType::Bool),
            "false",
            "when nothing asked for can be picked, take a part of the pile no code explains (touching the one to dig out, with `on`/`on_kind`): an instrument to set aside, `target.id` and `held` then `unknown`",
        ),
    ],
    outputs: &[
        OutputSpec {
            name: "target",
            ty: ValueType::Any,
            doc: "the chosen instrument: id, kind, pick point in the robot frame, `by` (`code`, or `shape` where its code could not be read) and `confidence` (0 to 1)",
        },
        OutputSpec {
            name: "seen",
            ty: ValueType::Int,
            doc: "how many instruments the camera saw, a part of the pile nothing explains counting as one (the number its note says; written even when identify fails: 0 is an empty tray)",
        },
    ],
    shorthand: Some("item"),
};

/// `identify`: the tray camera's picture through the vision pipeline; the chosen instrument
/// goes to the blackboard as `target`.
pub(super) struct Identify;

impl<R: crate::robot::Robot> crate::bt::Action<super::RobotWorld<R>> for Identify {
    fn start(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
    ) -> crate::bt::Status {
        use crate::vision::identify::{self, NoPick};
        let (lib, camera, img) = match look(cx.world) {
            Ok(seen) => seen,
            Err(why) => return cx.fail(why),
        };
        // An empty name (a text parameter left empty) means any.
        let item = cx.text("item").filter(|s| !s.trim().is_empty());
        let kind = cx.text("kind").filter(|s| !s.trim().is_empty());
        let min_confidence = match cx.number("min_confidence") {
            Ok(c) if (0.0..=1.0).contains(&c) => c,
            Ok(c) => return cx.fail(format!("min_confidence {c}: a confidence is from 0 to 1")),
            Err(e) => return cx.fail(e),
        };
        let opt = identify::Options {
            by_shape: cx.text("by").is_none_or(|b| b != "code"),
            min_shape_confidence: min_confidence,
            ..identify::Options::default()
        };
        let mut id = identify::identify(&img, &lib, &opt);
        // A pick that found its instrument held down is evidence against the vision.
        let here = cx
            .world
            .nav
            .location_here()
            .map(|l| l.name.clone())
            .unwrap_or_default();
        // Kept for the gripper camera's look before a pick (`handeye`).
        cx.world.tray_shot = Some(super::world::TrayShot {
            location: here.clone(),
            picture: std::sync::Arc::new(img.clone()),
            found: std::sync::Arc::new(id.instruments.clone()),
        });
        let grip = &cx.world.grip;
        id.doubt_after_failed_picks(
            |f| grip.times_given_up(&here, &f.instrument, [f.pose.x, f.pose.y]),
            |f| lib.instrument(&f.instrument).map_or(0.0, |i| i.weight_g),
        );
        let seen: Vec<String> = id.instruments.iter().map(|f| f.id.clone()).collect();
        // Unidentified parts of the pile count as one more: the tray is not empty.
        let count = seen.len() as i64 + (id.unexplained_px > 0) as i64;
        if let Err(e) = cx.set("seen", rhai::Dynamic::from(count)) {
            return cx.fail(e);
        }
        let cycles = id.cycle_names();
        // No wall-clock time here: the trace is the same for the same seed, byte for byte.
        // The note says the number `seen` holds.
        let mut said = crate::diag::count(count as usize, "instrument seen", "instruments seen");
        if id.unexplained_px > 0 {
            said.push_str(&format!(
                " ({} by code or shape, and a part of the pile nothing explains)",
                seen.len()
            ));
        }
        if !cycles.is_empty() {
            said.push_str(&format!("; occlusion cycles: {}", cycles.join("; ")));
        }
        cx.note(said);
        // What was seen and what lies on what, for the live view, replays and exports; the
        // pick (or why there is none) is added below.
        let mut seen_doc = seen_json(&id, cycles);
        if cx.tracing
            && let Some(doc) = seen_doc.as_object_mut()
        {
            // The picture itself, a quarter across, for replays and exports (Foxglove).
            doc.insert("picture".into(), picture_png(&img).into());
        }
        let mut said = |cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
                        key: &str,
                        value: serde_json::Value| {
            if let Some(doc) = seen_doc.as_object_mut() {
                doc.insert(key.into(), value);
            }
            cx.record("identify", std::mem::take(&mut seen_doc));
        };
        let on = cx.text("on").filter(|s| !s.trim().is_empty());
        let on_kind = cx.text("on_kind").filter(|s| !s.trim().is_empty());
        // Digging: whatever lies on `on` (or on any `on_kind`).
        let unknown = match cx.flag("unknown") {
            Ok(u) => u,
            Err(e) => return cx.fail(e),
        };
        // What is dug for, when digging: an unreadable instrument touching it may lie on it.
        let roots: Vec<usize> = (0..id.instruments.len())
            .filter(|&k| {
                let f = &id.instruments[k];
                on.as_deref().is_some_and(|o| f.instrument == o)
                    || (on.is_none() && on_kind.as_deref().is_some_and(|kd| f.kind == kd))
            })
            .collect();
        // The unreadable part of the pile to take: one touching what is dug for (when
        // digging), and first one touching an instrument a pick gave up on (it may be what
        // holds that one down).
        let unknown_pick = |id: &crate::vision::identify::Identification,
                            grip: &crate::grip::GripState| {
            let given_up = |k: usize| {
                let f = &id.instruments[k];
                grip.gave_up_on(&here, &f.instrument, [f.pose.x, f.pose.y])
            };
            let mut pieces: Vec<_> = id
                .unknowns()
                .into_iter()
                .filter(|u| roots.is_empty() || u.touches.iter().any(|k| roots.contains(k)))
                .collect();
            // Stable, largest first within each group: a piece a pick gave up on comes last (a
            // slip is not forever).
            pieces.sort_by_key(|u| {
                (
                    grip.times_given_up(&here, super::target::UNKNOWN, u.point),
                    !u.touches.iter().any(|&k| given_up(k)),
                )
            });
            pieces.into_iter().next()
        };
        let pools = match id.dig_pools(on.as_deref(), on_kind.as_deref()) {
            Ok(p) => p,
            Err(why) => {
                if unknown && let Some(u) = unknown_pick(&id, &cx.world.grip) {
                    let status = take_unknown(cx, &u, &camera, &lib);
                    said(cx, "pick", unknown_json(&u, &status));
                    return status;
                }
                said(cx, "pick", serde_json::Value::Null);
                return cx.fail(why);
            }
        };
        let grip = &cx.world.grip;
        let choice = id.choose_in(
            &pools,
            |f| {
                item.as_deref().is_none_or(|i| f.instrument == i)
                    && kind.as_deref().is_none_or(|k| f.kind == k)
            },
            |f| grip.gave_up_on(&here, &f.instrument, [f.pose.x, f.pose.y]),
            &opt,
        );
        // A known instrument comes before an unreadable one, unless a pick has given up on it
        // already: then what no code explains goes first.
        let tried = |p: &crate::vision::identify::Pick| {
            let f = &id.instruments[p.index];
            cx.world
                .grip
                .times_given_up(&here, &f.instrument, [f.pose.x, f.pose.y])
        };
        let choice = match choice {
            Ok(p) if unknown && tried(&p) > 0 => match unknown_pick(&id, &cx.world.grip) {
                // The one given up on fewer times; a known one when even.
                Some(u)
                    if cx
                        .world
                        .grip
                        .times_given_up(&here, super::target::UNKNOWN, u.point)
                        < tried(&p) =>
                {
                    let status = take_unknown(cx, &u, &camera, &lib);
                    said(cx, "pick", unknown_json(&u, &status));
                    return status;
                }
                _ => Ok(p),
            },
            Err(e) if unknown => match unknown_pick(&id, &cx.world.grip) {
                Some(u) => {
                    let status = take_unknown(cx, &u, &camera, &lib);
                    said(cx, "pick", unknown_json(&u, &status));
                    return status;
                }
                None => Err(e),
            },
            c => c,
        };
        let status = match choice {
            Ok(pick) => {
                // What else lies in the tray, by weight: the pick's load cell check tells the
                // target from them.
                cx.world.grip.seen_g = weights_seen(&id, &lib);
                let f = &id.instruments[pick.index];
                let target = Target::chosen(&id, &pick, &camera, &lib);
                let (x, y) = (target.x, target.y);
                cx.note(format!(
                    "chose {} ({}) at pixel ({:.0}, {:.0}) = {:.3} m ahead, {:.3} m left",
                    f.id, f.side, pick.point[0], pick.point[1], x, y
                ));
                let r = |v: f64| (v * 1000.0).round() / 1000.0;
                said(
                    cx,
                    "pick",
                    serde_json::json!({
                        "instance": f.id,
                        "u": r(pick.point[0]),
                        "v": r(pick.point[1]),
                        "x": r(x),
                        "y": r(y),
                    }),
                );
                match target.write(cx) {
                    Ok(()) => crate::bt::Status::Success,
                    Err(e) => cx.fail(e),
                }
            }
            Err(NoPick::NotSeen) => {
                let wanted = match (&item, &kind) {
                    (Some(i), _) => format!("{i} not seen"),
                    (None, Some(k)) => format!("no {k} seen"),
                    (None, None) => "no instrument seen".to_string(),
                };
                cx.fail(id.not_seen(&wanted))
            }
            Err(NoPick::Occluded(on)) => {
                let wanted = match (&item, &kind) {
                    (Some(i), _) => i.clone(),
                    (None, Some(k)) => format!("every {k}"),
                    (None, None) => "every instrument".to_string(),
                };
                cx.fail(format!("{wanted} occluded by {}", on.join(", ")))
            }
        };
        if status != crate::bt::Status::Success {
            // Why is in the node's failure.
            said(cx, "pick", serde_json::Value::Null);
        }
        status
    }

    fn running(
        &mut self,
        cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
    ) -> crate::bt::Status {
        self.start(cx)
    }

    fn halt(&mut self, _cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>) {}
}

/// `img` shrunk four times in each direction (4×4 means), as a base64 PNG.
fn picture_png(img: &image::GrayImage) -> String {
    use base64::Engine as _;
    let (w, h) = (img.width() / 4, img.height() / 4);
    let small = image::GrayImage::from_fn(w.max(1), h.max(1), |x, y| {
        let mut sum = 0u32;
        for dy in 0..4 {
            for dx in 0..4 {
                sum += img
                    .get_pixel_checked(x * 4 + dx, y * 4 + dy)
                    .map_or(0, |p| u32::from(p.0[0]));
            }
        }
        image::Luma([(sum / 16) as u8])
    });
    let mut png = Vec::new();
    let encoded = image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new(&mut png),
        small.as_raw(),
        small.width(),
        small.height(),
        image::ExtendedColorType::L8,
    );
    match encoded {
        Ok(()) => base64::engine::general_purpose::STANDARD.encode(&png),
        Err(_) => String::new(),
    }
}

/// Chooses an unreadable part of the pile: `target` says `unknown`, with the library's
/// strongest calibrated current (enough for any of its instruments).
fn take_unknown<R: crate::robot::Robot>(
    cx: &mut crate::bt::ActionContext<'_, super::RobotWorld<R>>,
    u: &crate::vision::identify::Unknown,
    camera: &crate::robot::Camera,
    lib: &crate::vision::library::Library,
) -> crate::bt::Status {
    let [x, y] = camera.to_robot(u.point);
    let current_a = lib
        .instruments
        .iter()
        .map(|i| i.magnet_current_a)
        .fold(0.0, f64::max);
    cx.world.grip.seen_g.clear();
    cx.note(format!(
        "chose a part of the pile no code explains ({} px) at pixel ({:.0}, {:.0}) = {x:.3} m ahead, {y:.3} m left: an instrument to set aside",
        u.area_px, u.point[0], u.point[1]
    ));
    let target = Target {
        id: super::target::UNKNOWN.into(),
        instance: super::target::UNKNOWN.into(),
        kind: super::target::UNKNOWN.into(),
        side: String::new(),
        x,
        y,
        angle: 0.0,
        u: u.point[0],
        v: u.point[1],
        current_a,
        weight_g: 0.0,
        on_top: true,
        cx: u.point[0],
        cy: u.point[1],
        code: Vec::new(),
        code_text: String::new(),
        by: "none".into(),
        confidence: 0.0,
        aligned: false,
    };
    match target.write(cx) {
        Ok(()) => crate::bt::Status::Success,
        Err(e) => cx.fail(e),
    }
}

/// The trace's `pick` of an unknown part of the pile.
fn unknown_json(
    u: &crate::vision::identify::Unknown,
    status: &crate::bt::Status,
) -> serde_json::Value {
    if *status != crate::bt::Status::Success {
        return serde_json::Value::Null;
    }
    let r = |v: f64| (v * 1000.0).round() / 1000.0;
    serde_json::json!({
        "instance": super::target::UNKNOWN,
        "u": r(u.point[0]),
        "v": r(u.point[1]),
    })
}

/// The ward's template library, the robot's tray camera and its picture now.
#[allow(clippy::type_complexity)]
fn look<R: crate::robot::Robot>(
    w: &mut super::RobotWorld<R>,
) -> Result<
    (
        std::sync::Arc<crate::vision::library::Library>,
        crate::robot::Camera,
        image::GrayImage,
    ),
    String,
> {
    let Some(lib) = w.nav.ward.library.clone() else {
        return Err(match &w.nav.ward.templates {
            Some(dir) => format!(
                "the ward has no template library: {} holds no library.yaml",
                dir.display()
            ),
            None => "the ward names no template library (`templates:` in its location library)"
                .to_string(),
        });
    };
    let Some(camera) = w.robot.geometry().camera.clone() else {
        return Err("this robot has no camera".into());
    };
    let img = w
        .robot
        .capture()
        .map_err(|e| format!("cannot see a tray: {e}"))?;
    Ok((lib, camera, img))
}

/// What lies in the tray, by weight: the pick's load cell check tells the target from them.
fn weights_seen(
    id: &crate::vision::identify::Identification,
    lib: &crate::vision::library::Library,
) -> Vec<(String, f64)> {
    id.instruments
        .iter()
        .filter_map(|o| {
            let w = lib.instrument(&o.instrument)?.weight_g;
            Some((o.instrument.clone(), w))
        })
        .collect()
}

/// What identify saw, for the trace: each instrument, what lies on what, the cycles and how
/// much of the pile no code explains.
fn seen_json(
    id: &crate::vision::identify::Identification,
    cycles: Vec<String>,
) -> serde_json::Value {
    serde_json::json!({
        "instruments": id.instruments.iter().map(|f| serde_json::json!({
            "instance": f.id,
            "id": f.instrument,
            "kind": f.kind,
            "side": f.side,
            "by": f.by.name(),
            "confidence": (f.confidence * 1000.0).round() / 1000.0,
            "u": (f.pose.x * 10.0).round() / 10.0,
            "v": (f.pose.y * 10.0).round() / 10.0,
        })).collect::<Vec<_>>(),
        "on": id.occlusions.iter().filter_map(|o| Some([
            id.instruments.get(o.upper)?.id.clone(),
            id.instruments.get(o.lower)?.id.clone(),
        ])).collect::<Vec<_>>(),
        "cycles": cycles,
        "unexplained_px": id.unexplained_px,
    })
}

impl Target {
    /// The target identify chose: instrument `pick.index`, its pick point and code's corners
    /// (in the code's own order) in the robot frame through the tray `camera` — what the
    /// gripper camera looks for when `align` servos onto it — and the library's current and
    /// weight for it.
    fn chosen(
        id: &crate::vision::identify::Identification,
        pick: &crate::vision::identify::Pick,
        camera: &crate::robot::Camera,
        lib: &crate::vision::library::Library,
    ) -> Target {
        let f = &id.instruments[pick.index];
        let inst = lib.instrument(&f.instrument);
        let [x, y] = camera.to_robot(pick.point);
        Target {
            id: f.instrument.clone(),
            instance: f.id.clone(),
            kind: f.kind.clone(),
            side: f.side.clone(),
            x,
            y,
            angle: camera.angle_to_robot_at([f.pose.x, f.pose.y], f.pose.angle),
            u: pick.point[0],
            v: pick.point[1],
            current_a: inst.map_or(0.0, |i| i.magnet_current_a),
            weight_g: inst.map_or(0.0, |i| i.weight_g),
            on_top: id.occluders(pick.index).is_empty(),
            cx: f.pose.x,
            cy: f.pose.y,
            code: f
                .code
                .iter()
                .flat_map(|c| c.corners.iter().map(|c| camera.to_robot(*c)))
                .collect(),
            code_text: f.code.as_ref().map_or_else(String::new, |c| c.text.clone()),
            by: f.by.name().to_string(),
            confidence: f.confidence,
            aligned: false,
        }
    }
}
