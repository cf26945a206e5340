//! The simulated cameras: the tray camera shows the tray the robot stands at — drawn once per
//! state of the tray (its contents and light), fresh sensor noise on each picture — and the
//! gripper camera warps the same clean picture.

use super::{SimRobot, TRAY_VIEW};
use crate::rng::Rng;
use crate::robot::RobotError;

impl SimRobot {
    /// What the tray camera sees now.
    pub(super) fn tray_picture(&mut self) -> Result<image::GrayImage, RobotError> {
        let Some(lib) = self.library.clone() else {
            return Err(RobotError::Fault(
                "the simulator has no template library to draw trays with".into(),
            ));
        };
        // The same test as the arm's reach: the tray the robot stands at.
        let Some(t) = self.tray_here() else {
            let near = self
                .trays
                .iter()
                .map(|t| ((t.pose[0] - self.x).hypot(t.pose[1] - self.y), t))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let Some((d, tray)) = near else {
                return Err(RobotError::Fault(
                    "there is no tray anywhere in this ward".into(),
                ));
            };
            let turn = crate::geom::angle_diff(self.theta, tray.pose[2]).abs();
            return Err(RobotError::Fault(format!(
                "no tray in view: the nearest is at {}, {d:.2} m away{}",
                tray.location,
                if d <= TRAY_VIEW.0 {
                    format!(", and the robot faces {:.0}° off it", turn.to_degrees())
                } else {
                    String::new()
                }
            )));
        };
        // A new picture each time: the same tray and light, fresh sensor noise.
        self.captures += 1;
        let sigma = self.trays.get(t).map_or(0.0, |t| t.tray.lighting.noise);
        let seed = picture_seed(self.captures);
        // Drawn while the robot drove here, when it is this very picture.
        if let Some(picture) = self.picture_ahead(t, seed) {
            return Ok(picture);
        }
        let view = self.clean_view(&lib, t)?;
        Ok(view.picture(sigma, seed))
    }

    /// With a calibrated tray camera: where each of its pixels' rays lands on the flat picture
    /// of the surface (worked out the first time); `None` for a camera without a lens.
    fn lens(&mut self) -> Option<Lens> {
        let cam = self.geometry.camera.clone()?;
        cam.lens.as_ref()?;
        if self.lens.is_none() {
            let mut m = Vec::with_capacity((cam.width * cam.height) as usize);
            for v in 0..cam.height {
                for u in 0..cam.width {
                    let p = cam.to_robot([f64::from(u) + 0.5, f64::from(v) + 0.5]);
                    let q = self.pixel_of(p).unwrap_or([-1e6, -1e6]);
                    m.push([q[0] as f32, q[1] as f32]);
                }
            }
            self.lens = Some(Lens {
                w: cam.width as usize,
                h: cam.height as usize,
                map: std::sync::Arc::new(m),
            });
        }
        self.lens.clone()
    }

    /// The clean picture of tray `t` as it is now, drawn when the tray changed since the last.
    fn clean_view(
        &mut self,
        lib: &crate::vision::library::Library,
        t: usize,
    ) -> Result<&View, RobotError> {
        self.settle();
        let Some(tray) = self.trays.get(t).map(|t| &t.tray) else {
            return Err(RobotError::Fault("the simulator lost its tray".into()));
        };
        if self.view.as_ref().is_none_or(|v| !v.shows(t, tray)) {
            let tray = tray.clone();
            let lens = self.lens();
            let old = self.view.take();
            self.view =
                Some(View::of(lib, t, &tray, old, lens.as_ref()).map_err(RobotError::Fault)?);
        }
        match &self.view {
            Some(v) => Ok(v),
            None => Err(RobotError::Fault("the simulator lost its tray".into())),
        }
    }

    /// While the robot drives, the tray camera's next picture of the tray it last looked at is
    /// drawn on a spare core, as the tray is now: the robot most often drives back to look at
    /// it again, and the picture is then ready. The picture drawn ahead is the one drawn at the
    /// time, bit for bit (the same clean view, brought up to date the same way, and the same
    /// noise); it is used only when the tray, the light and the capture are still those it was
    /// drawn for. Nothing is drawn ahead without a spare core (`errand sim` runs a mission a
    /// core).
    pub(super) fn look_ahead(&mut self) {
        if self.cmd == (0.0, 0.0) || !self.ahead_on.unwrap_or_else(crate::vision::threads::spare) {
            return;
        }
        let seed = picture_seed(self.captures + 1);
        if let Some(a) = self.ahead.as_mut() {
            let now = self.trays.get(a.tray_index).map(|t| &t.tray);
            if now.is_some_and(|now| a.is_for(now, seed)) || !a.finished() {
                return;
            }
            // Done but of a tray since changed, or for another capture: its view is still a
            // start for the next.
            self.settle();
        }
        let (Some(lib), Some(t)) = (
            self.library.clone(),
            self.view.as_ref().map(|v| v.tray_index),
        ) else {
            return;
        };
        let Some(tray) = self.trays.get(t).map(|t| t.tray.clone()) else {
            return;
        };
        let lens = self.lens();
        let old = self.view.take();
        let (sigma, drawn_for) = (tray.lighting.noise, tray.clone());
        let (tx, done) = std::sync::mpsc::channel();
        crate::vision::threads::in_background(move || {
            let view = View::of(&lib, t, &tray, old, lens.as_ref());
            let picture = view.as_ref().ok().map(|v| v.picture(sigma, seed));
            // The robot may be gone (a mission cut short): nothing waits for it then.
            let _ = tx.send(Drawn { view, picture });
        });
        self.ahead = Some(Ahead {
            tray_index: t,
            tray: drawn_for,
            seed,
            done,
            drawn: None,
        });
    }

    /// Waits for the picture being drawn ahead, if one is: its view becomes the view, and the
    /// picture is handed back with the seed it was drawn with.
    fn settle(&mut self) -> Option<(Ahead, image::GrayImage)> {
        let mut ahead = self.ahead.take()?;
        let drawn = ahead.drawn.take().or_else(|| ahead.done.recv().ok());
        // A view that could not be drawn: the next is drawn anew (and meets the same error).
        let Drawn { view, picture } = drawn?;
        self.view = view.ok();
        picture.map(|p| (ahead, p))
    }

    /// The picture drawn ahead when it is capture `seed`'s picture of tray `t` as it is now.
    fn picture_ahead(&mut self, t: usize, seed: u64) -> Option<image::GrayImage> {
        let (ahead, picture) = self.settle()?;
        let now = &self.trays.get(t)?.tray;
        (ahead.tray_index == t && ahead.is_for(now, seed)).then(|| {
            self.pictures_ahead += 1;
            picture
        })
    }

    /// What the gripper camera sees now.
    pub(super) fn gripper_picture(&mut self) -> Result<image::GrayImage, RobotError> {
        let Some(cam) = self.geometry.arm.as_ref().and_then(|a| a.camera.clone()) else {
            return Err(RobotError::Fault(
                "this robot has no camera in its gripper".into(),
            ));
        };
        let Some(lib) = self.library.clone() else {
            return Err(RobotError::Fault(
                "the simulator has no template library to draw trays with".into(),
            ));
        };
        let tray = self.tray_here();
        if tray.is_none() && self.gripper.held.is_empty() {
            return Err(RobotError::Fault(
                "the gripper's camera sees no tray: the robot is not at one".into(),
            ));
        }
        // The tray as the tray camera would see it, clean (rendered once per state of the tray),
        // looked at from the gripper: the surface is parallel to the image, so the view is a
        // scale and a shift of that picture; then fresh sensor noise. Away from a tray, a dark
        // floor far below.
        let (tw, th) = match tray {
            Some(t) => {
                let v = self.clean_view(&lib, t)?;
                (v.plane.w, v.plane.h)
            }
            None => (0, 0),
        };
        let mut view = if tray.is_some() {
            self.view.take()
        } else {
            None
        };
        // What the gripper camera samples: the clean picture as grey levels (made the first
        // time the gripper camera looks at this state of the tray).
        if let Some(v) = view.as_mut().filter(|v| v.grey.is_none()) {
            v.grey = Some(
                v.plane
                    .px
                    .iter()
                    .map(|&g| f32::from(crate::vision::raster::round_u8(g)))
                    .collect(),
            );
        }
        let top_px: &[f32] = view.as_ref().and_then(|v| v.grey.as_deref()).unwrap_or(&[]);
        let tip = self.tip_at(self.gripper.pos);
        let depth = (self.gripper.pos[2] + cam.lens_m).max(0.01);
        self.captures += 1;
        let mut rng = Rng::new(self.captures.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xa2c);
        // What hangs under the magnet, at the magnet's face (the lens's own distance), in front
        // of the tray: drawn from its template as it lay when the magnet took it.
        let held = self.held_footprints();
        let took_at = self.gripper.took_at;
        let mut raw = Vec::with_capacity((cam.width * cam.height) as usize);
        for v in 0..cam.height {
            for u in 0..cam.width {
                let x = cam.normalised([u as f64 + 0.5, v as f64 + 0.5]);
                let near = (!held.is_empty())
                    .then(|| {
                        let off = cam.to_robot_offset(x, cam.lens_m);
                        let q = self.pixel_of([took_at[0] + off[0], took_at[1] + off[1]])?;
                        held_grey(&held, q)
                    })
                    .flatten();
                let g = match near {
                    Some(g) => g,
                    None => {
                        let off = cam.to_robot_offset(x, depth);
                        let p = [tip[0] + off[0], tip[1] + off[1]];
                        self.pixel_of(p)
                            .and_then(|q| crate::vision::raster::sample(top_px, tw, th, q[0], q[1]))
                            .unwrap_or(40.0) as f64
                    }
                };
                raw.push((g + 2.0 * rng.normal()).round().clamp(0.0, 255.0) as u8);
            }
        }
        drop(held);
        if tray.is_some() {
            self.view = view;
        }
        #[allow(clippy::expect_used)] // `raw` has exactly one value per pixel.
        Ok(image::GrayImage::from_raw(cam.width, cam.height, raw).expect("w*h pixels"))
    }
}

/// The grey level of the topmost held instrument at tray pixel `q` (as it lay), if any covers
/// it: its template's own level there, bilinear.
fn held_grey(held: &[super::gripper::Footprint<'_>], q: [f64; 2]) -> Option<f64> {
    let k = *super::gripper::covering_in(held, q).last()?;
    let f = held.iter().find(|f| f.index == k)?;
    let t = f.inv.apply(q);
    let img = f.image;
    let (w, h) = (img.width() as f64, img.height() as f64);
    if t[0] < 0.0 || t[1] < 0.0 || t[0] >= w || t[1] >= h {
        return None;
    }
    Some(f64::from(img.get_pixel(t[0] as u32, t[1] as u32).0[0]))
}

/// A tray's clean picture (before sensor noise), for the state of the tray it holds.
pub(super) struct View {
    /// Which of the simulator's trays, as it was.
    tray_index: usize,
    /// The tray as drawn, without sensor noise.
    tray: crate::vision::scene::Tray,
    plane: crate::vision::raster::Plane,
    /// `plane` as a calibrated tray camera sees it (distorted, tilted), when it is calibrated.
    lensed: Option<crate::vision::raster::Plane>,
    /// `plane` rounded to grey levels: what the gripper camera's view is warped from (made
    /// when it first looks).
    grey: Option<Vec<f32>>,
}

impl View {
    /// Whether it shows tray `t` as `tray` is (sensor noise aside: it has none).
    fn shows(&self, t: usize, tray: &crate::vision::scene::Tray) -> bool {
        self.tray_index == t && same_drawing(&self.tray, tray)
    }

    /// The clean view of tray `t` as `tray` is: `old` itself when it shows that already, else
    /// `old` drawn again around what changed (when it was of this tray), else drawn anew.
    fn of(
        lib: &crate::vision::library::Library,
        t: usize,
        tray: &crate::vision::scene::Tray,
        old: Option<View>,
        lens: Option<&Lens>,
    ) -> Result<View, String> {
        let old = match old {
            Some(v) if v.shows(t, tray) => return Ok(v),
            other => other,
        };
        let mut clean = tray.clone();
        clean.lighting.noise = 0.0;
        let mut updated = None;
        if let Some(mut v) = old.filter(|v| v.tray_index == t)
            && crate::vision::scene::update_plane(lib, &v.tray, &mut v.plane, &clean)?
        {
            updated = Some(v.plane);
        }
        let plane = match updated {
            Some(p) => p,
            None => crate::vision::scene::clean_plane(lib, &clean)?,
        };
        let lensed = lens.map(|l| l.through(&plane));
        Ok(View {
            tray_index: t,
            tray: clean,
            plane,
            lensed,
            grey: None,
        })
    }

    /// The tray camera's picture of it: through the lens when the camera is calibrated, else
    /// the flat picture itself; with sensor noise of `sigma` grey levels drawn from `seed`.
    fn picture(&self, sigma: f64, seed: u64) -> image::GrayImage {
        let plane = self.lensed.as_ref().unwrap_or(&self.plane);
        if sigma > 0.0 {
            crate::vision::scene::with_noise(plane, sigma, seed)
        } else {
            plane.to_gray()
        }
    }
}

/// Whether two trays are drawn the same (the sensor noise aside: it is not in a clean view).
fn same_drawing(a: &crate::vision::scene::Tray, b: &crate::vision::scene::Tray) -> bool {
    (a.width, a.height) == (b.width, b.height)
        && a.placed == b.placed
        && a.lighting
            == crate::vision::scene::Lighting {
                noise: a.lighting.noise,
                ..b.lighting.clone()
            }
}

/// The seed of capture `n`'s sensor noise.
fn picture_seed(n: u64) -> u64 {
    n.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x7a1
}

/// A calibrated tray camera's lens: for each of its pixels, where on the flat picture of the
/// surface its ray lands.
#[derive(Clone)]
pub(super) struct Lens {
    w: usize,
    h: usize,
    map: std::sync::Arc<Vec<[f32; 2]>>,
}

impl Lens {
    /// The flat picture `flat` as the camera sees it; beyond it lies more of the same tray
    /// surface: its nearest edge.
    fn through(&self, flat: &crate::vision::raster::Plane) -> crate::vision::raster::Plane {
        let edge = |q: f32, n: usize| f64::from(q).clamp(0.5, n as f64 - 0.5);
        let px = self
            .map
            .iter()
            .map(|q| {
                flat.sample(edge(q[0], flat.w), edge(q[1], flat.h))
                    .unwrap_or(0.0)
            })
            .collect();
        crate::vision::raster::Plane {
            w: self.w,
            h: self.h,
            px,
        }
    }
}

/// A picture being drawn, or drawn, ahead of its capture.
pub(super) struct Ahead {
    /// Of which tray, and the tray as it was drawn (its sensor noise too).
    tray_index: usize,
    tray: crate::vision::scene::Tray,
    /// The noise's seed: which capture it is for.
    seed: u64,
    done: std::sync::mpsc::Receiver<Drawn>,
    /// What `done` brought, when asked whether it was done.
    drawn: Option<Drawn>,
}

impl Ahead {
    /// Whether it is the picture of `now` (the tray it is of, as that is now) with noise `seed`.
    fn is_for(&self, now: &crate::vision::scene::Tray, seed: u64) -> bool {
        self.seed == seed && self.tray == *now
    }

    /// Whether the drawing is done (without waiting for it).
    fn finished(&mut self) -> bool {
        if self.drawn.is_none() {
            match self.done.try_recv() {
                Ok(d) => self.drawn = Some(d),
                Err(std::sync::mpsc::TryRecvError::Empty) => return false,
                // The drawing is gone (it cannot be): as good as done, with nothing.
                Err(std::sync::mpsc::TryRecvError::Disconnected) => {}
            }
        }
        true
    }
}

/// What a drawing ahead leaves: the view brought up to date, and the picture.
struct Drawn {
    view: Result<View, String>,
    picture: Option<image::GrayImage>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Robot;
    use std::time::Duration;

    /// A robot at the central supply of the demo ward, its tray piled as a dry run piles it;
    /// pictures drawn ahead as `ahead` says; through a lens when `lens`.
    fn robot(ahead: bool, lens: bool) -> SimRobot {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let ward = crate::world::Ward::load(&root.join("locations.yaml")).unwrap();
        let sc = crate::sim::Scenario::default();
        let trays = crate::sim::trays_for(&ward, &sc, 3).unwrap();
        let start = ward.location("central_supply").unwrap().pose;
        let lens = lens.then(|| crate::robot::Lens {
            fx: 400.0 / 0.3,
            fy: 400.0 / 0.3,
            cx: 800.0,
            cy: 600.0,
            dist: [-0.05, 0.01, 0.0, 0.0, 0.0],
            height_m: 0.4,
            tilt: 0.05,
        });
        let mut r = SimRobot::new(ward.map.clone(), start, sc, 3)
            .with_trays(ward.library.clone().unwrap(), trays)
            .with_tray_lens(lens);
        r.ahead_on = Some(ahead);
        r
    }

    /// Turns on the spot for `ticks` control periods (left with `way` 1, right with −1), then
    /// stops.
    fn spin(r: &mut SimRobot, ticks: usize, way: f64) {
        r.set_wheels(-0.05 * way, 0.05 * way);
        for _ in 0..ticks {
            r.advance(Duration::from_millis(50));
        }
        r.set_wheels(0.0, 0.0);
        r.advance(Duration::from_millis(50));
    }

    /// Turns away from the tray.
    fn turn(r: &mut SimRobot, ticks: usize) {
        spin(r, ticks, 1.0);
    }

    /// Back to where it faces the tray: turned as far the other way.
    fn turn_back(r: &mut SimRobot, ticks: usize) {
        spin(r, ticks, -1.0);
    }

    /// The pictures of a morning at the tray: looked at, an instrument taken out, driving away
    /// and back, looked at twice, driving away and back; then, while pictures are being drawn
    /// ahead (they may be stale by the time they are done, or not: that is up to the threads),
    /// one instrument taken out and put back, and the light changed.
    fn pictures(r: &mut SimRobot) -> Vec<image::GrayImage> {
        let t = r.tray_here().unwrap();
        let mut out = vec![r.capture().unwrap()];
        r.trays[t].tray.placed.remove(0);
        turn(r, 4);
        turn_back(r, 4);
        out.push(r.capture().unwrap());
        out.push(r.capture().unwrap());
        turn(r, 2);
        turn_back(r, 2);
        out.push(r.capture().unwrap());
        turn(r, 1);
        let back = r.trays[t].tray.placed.remove(1);
        turn(r, 3);
        r.trays[t].tray.placed.push(back);
        turn_back(r, 4);
        out.push(r.capture().unwrap());
        turn(r, 2);
        r.trays[t].tray.lighting.gain *= 0.9;
        turn_back(r, 2);
        out.push(r.capture().unwrap());
        out
    }

    #[test]
    fn an_instrument_turned_over_in_place_is_drawn_turned_over() {
        // Same place, same height: only its side changes (a hash of poses and ids missed it).
        let mut r = robot(false, false);
        let t = r.tray_here().unwrap();
        let before = r.capture().unwrap();
        let p = &mut r.trays[t].tray.placed[0];
        p.side = if p.side == "front" { "back" } else { "front" }.into();
        let after = r.capture().unwrap();
        // Drawn anew from the turned tray: the same picture, but for its noise's capture number.
        let mut fresh = robot(false, false);
        fresh.trays[t].tray.placed[0].side = r.trays[t].tray.placed[0].side.clone();
        fresh.captures = 1;
        assert_eq!(fresh.capture().unwrap().as_raw(), after.as_raw());
        assert_ne!(before.as_raw(), after.as_raw());
    }

    #[test]
    fn pictures_drawn_ahead_are_the_pictures_drawn_at_the_time() {
        for lens in [false, true] {
            let mut now = robot(false, lens);
            let mut ahead = robot(true, lens);
            let (a, b) = (pictures(&mut now), pictures(&mut ahead));
            assert_eq!(now.pictures_ahead, 0);
            assert!(
                ahead.pictures_ahead >= 2,
                "drawn ahead and taken: {}",
                ahead.pictures_ahead
            );
            for (i, (a, b)) in a.iter().zip(&b).enumerate() {
                let differ = a.as_raw().iter().zip(b.as_raw()).filter(|(p, q)| p != q);
                assert_eq!(differ.count(), 0, "picture {i}, lens {lens}");
            }
            // And the gripper camera, from the view the last drawing ahead left.
            assert_eq!(
                now.gripper_picture().unwrap().as_raw(),
                ahead.gripper_picture().unwrap().as_raw()
            );
        }
    }
}
