//! `identify`: the tray camera's picture through the vision pipeline (`vision::identify`),
//! with the choices a mission asks for (an item, a kind, what lies on a buried one) and the
//! lessons of failed picks.
#![allow(
    clippy::indexing_slicing,
    reason = "indices of an identification into its own `instruments` and `occlusions`, made by `vision::identify` for those vectors"
)]

use super::{ITEM, TEXT};
use crate::bt::{ActionSpec, ArgSpec, OutputSpec, ValueType};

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
    ],
    outputs: &[
        OutputSpec {
            name: "target",
            ty: ValueType::Any,
            doc: "the chosen instrument: id, kind, pick point in the robot frame",
        },
        OutputSpec {
            name: "seen",
            ty: ValueType::Int,
            doc: "how many instruments the camera saw (written even when identify fails: 0 is an empty tray)",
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
        let Some(lib) = cx.world.nav.ward.library.clone() else {
            return cx.fail(match &cx.world.nav.ward.templates {
                Some(dir) => format!(
                    "the ward has no template library: {} holds no library.yaml",
                    dir.display()
                ),
                None => "the ward names no template library (`templates:` in its location library)"
                    .to_string(),
            });
        };
        let Some(camera) = cx.world.robot.geometry().camera.clone() else {
            return cx.fail("this robot has no camera");
        };
        let img = match cx.world.robot.capture() {
            Ok(i) => i,
            Err(e) => return cx.fail(format!("cannot see a tray: {e}")),
        };
        // An empty name (a text parameter left empty) means any.
        let item = cx.text("item").filter(|s| !s.trim().is_empty());
        let kind = cx.text("kind").filter(|s| !s.trim().is_empty());
        let opt = identify::Options::default();
        let mut id = identify::identify(&img, &lib, &opt);
        // A pick that found its instrument held down is evidence against the vision: only a
        // heavier instrument holds a magnet pick down, so of the decisions that put it on a
        // heavier one, the least sure is turned round — one more for every time a pick gave up
        // on it here.
        let here = cx
            .world
            .nav
            .location_here()
            .map(|l| l.name.clone())
            .unwrap_or_default();
        let mut flipped = false;
        for k in 0..id.instruments.len() {
            let f = &id.instruments[k];
            let times = cx
                .world
                .grip
                .times_given_up(&here, &f.instrument, [f.pose.x, f.pose.y]);
            if times == 0 {
                continue;
            }
            let weight = |j: usize| {
                lib.instrument(&id.instruments[j].instrument)
                    .map_or(0.0, |i| i.weight_g)
            };
            let mut above: Vec<usize> = (0..id.occlusions.len())
                .filter(|&i| {
                    id.occlusions[i].upper == k && weight(id.occlusions[i].lower) > weight(k)
                })
                .collect();
            let sure = |o: &identify::Occlusion| {
                (o.distances.1 - o.distances.0) / (o.distances.1 + o.distances.0).max(1e-9)
            };
            above.sort_by(|&a, &b| sure(&id.occlusions[a]).total_cmp(&sure(&id.occlusions[b])));
            for &i in above.iter().take(times) {
                let o = &mut id.occlusions[i];
                std::mem::swap(&mut o.upper, &mut o.lower);
                flipped = true;
            }
        }
        if flipped {
            let edges: Vec<[usize; 2]> = id.occlusions.iter().map(|o| [o.upper, o.lower]).collect();
            id.cycles = crate::vision::identify::cycles_of(id.instruments.len(), &edges);
        }
        let seen: Vec<String> = id.instruments.iter().map(|f| f.id.clone()).collect();
        // Unidentified parts of the pile count as one more: the tray is not empty.
        let count = seen.len() as i64 + (id.unexplained_px > 0) as i64;
        if let Err(e) = cx.set("seen", rhai::Dynamic::from(count)) {
            return cx.fail(e);
        }
        let cycles: Vec<String> = id
            .cycles
            .iter()
            .map(|c| {
                c.iter()
                    .map(|&k| id.instruments[k].id.as_str())
                    .collect::<Vec<_>>()
                    .join(" > ")
            })
            .collect();
        // No wall-clock time here: the trace is the same for the same seed, byte for byte.
        cx.note(if cycles.is_empty() {
            crate::diag::count(seen.len(), "instrument seen", "instruments seen")
        } else {
            format!(
                "{} instruments seen; occlusion cycles: {}",
                seen.len(),
                cycles.join("; ")
            )
        });
        // What was seen and what lies on what, for the live view, replays and exports; the
        // pick (or why there is none) is added below.
        let mut seen_doc = serde_json::json!({
            "instruments": id.instruments.iter().map(|f| serde_json::json!({
                "instance": f.id,
                "id": f.instrument,
                "kind": f.kind,
                "side": f.side,
                "u": (f.pose.x * 10.0).round() / 10.0,
                "v": (f.pose.y * 10.0).round() / 10.0,
            })).collect::<Vec<_>>(),
            "on": id.occlusions.iter().filter_map(|o| Some([
                id.instruments.get(o.upper)?.id.clone(),
                id.instruments.get(o.lower)?.id.clone(),
            ])).collect::<Vec<_>>(),
            "cycles": cycles,
            "unexplained_px": id.unexplained_px,
        });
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
        let n = id.instruments.len();
        // Digging: whatever lies on `on` (or on any `on_kind`), and on those, and so on (so that
        // the free one on top of the heap is taken first). When none is seen (codes hidden),
        // instruments lying on or beside parts of the pile no code explains come first, then any.
        let mut pools: Vec<Vec<usize>> = Vec::new();
        let buried: Option<(String, Vec<usize>)> = match (&on, &on_kind) {
            (Some(o), _) => Some((
                o.clone(),
                (0..n)
                    .filter(|&k| &id.instruments[k].instrument == o)
                    .collect(),
            )),
            (None, Some(kd)) => Some((
                format!("every {kd}"),
                (0..n).filter(|&k| &id.instruments[k].kind == kd).collect(),
            )),
            (None, None) => None,
        };
        match buried {
            None => pools.push((0..n).collect()),
            Some((what, roots)) if !roots.is_empty() => {
                let mut heap: Vec<usize> = Vec::new();
                let mut todo: Vec<usize> = roots.iter().flat_map(|&k| id.occluders(k)).collect();
                while let Some(j) = todo.pop() {
                    if !roots.contains(&j) && !heap.contains(&j) {
                        heap.push(j);
                        todo.extend(id.occluders(j));
                    }
                }
                if heap.is_empty() {
                    return cx.fail(format!("{what}: not buried, nothing lies on it"));
                }
                pools.push(heap);
            }
            Some(_) => {
                pools.push(
                    (0..n)
                        .filter(|&k| id.instruments[k].touches_unknown)
                        .collect(),
                );
                pools.push((0..n).collect());
            }
        }
        let grip = &cx.world.grip;
        let index_of = |f: &identify::Found| id.instruments.iter().position(|g| std::ptr::eq(g, f));
        let wanted = |f: &identify::Found, pool: &[usize], skip_failed: bool| {
            item.as_deref().is_none_or(|i| f.instrument == i)
                && kind.as_deref().is_none_or(|k| f.kind == k)
                && index_of(f).is_some_and(|k| pool.contains(&k))
                && !(skip_failed && grip.gave_up_on(&here, &f.instrument, [f.pose.x, f.pose.y]))
        };
        // Each pool in turn, skipping instruments a pick gave up on; then the same pools with
        // them (a slip is not forever). The failure reported is the first pool's with every
        // instrument counted: the pass that skips some would call a skipped one "not seen".
        let mut choice = None;
        let mut first_err = None;
        'pools: for skip_failed in [true, false] {
            for (i, pool) in pools.iter().enumerate() {
                match id.choose(|f| wanted(f, pool, skip_failed), &opt) {
                    Ok(p) => {
                        choice = Some(Ok(p));
                        break 'pools;
                    }
                    Err(e) if i == 0 && !skip_failed => first_err = Some(e),
                    Err(_) => {}
                }
            }
        }
        let choice = choice.unwrap_or_else(|| Err(first_err.unwrap_or(identify::NoPick::NotSeen)));
        let status = match choice {
            Ok(pick) => {
                // What else lies in the tray, by weight: the pick's load cell check tells the
                // target from them.
                cx.world.grip.seen_g = id
                    .instruments
                    .iter()
                    .filter_map(|o| {
                        let w = lib.instrument(&o.instrument)?.weight_g;
                        Some((o.instrument.clone(), w))
                    })
                    .collect();
                let f = &id.instruments[pick.index];
                let inst = lib.instrument(&f.instrument);
                let [x, y] = camera.to_robot(pick.point);
                // Its code's corners (in the code's own order) in the robot frame: what the
                // gripper camera looks for when `align` servos onto it.
                let target = super::target::Target {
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
                    code: f.code.corners.iter().map(|c| camera.to_robot(*c)).collect(),
                    code_text: f.code.text.clone(),
                    aligned: false,
                };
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
                let hidden: Vec<&str> = id
                    .instruments
                    .iter()
                    .filter(|f| f.touches_unknown)
                    .map(|f| f.id.as_str())
                    .collect();
                let unexplained = if id.unexplained_px == 0 {
                    String::new()
                } else if hidden.is_empty() {
                    "; part of the pile carries no readable code".to_string()
                } else {
                    format!(
                        "; instruments with hidden codes lie under or beside {}",
                        hidden.join(", ")
                    )
                };
                if seen.is_empty() && id.unexplained_px == 0 {
                    cx.fail(format!("{wanted}: nothing in the tray"))
                } else if seen.is_empty() {
                    cx.fail(format!("{wanted} in the tray (no code read){unexplained}"))
                } else {
                    cx.fail(format!(
                        "{wanted} in the tray (seen: {}){unexplained}",
                        seen.join(", ")
                    ))
                }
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
