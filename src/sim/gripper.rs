//! The simulator's arm and compliant electromagnetic gripper, over the trays and bins of the
//! ward.
//!
//! - The gripper moves at the arm's speed; where it meets the pile (instruments are 4 mm thick,
//!   stacked as the tray's heights say) or the tray floor, the compliant joint gives and the
//!   contact force grows with how far below the surface it is sent.
//! - Energized in contact, the magnet takes the instrument on top under it when the current is
//!   at least 80 % of that instrument's calibrated current — unless something heavier lies on it
//!   (it is held back; lighter ones slide off) or a random slip loses it. Over 160 % of the calibrated current it also drags the
//!   instrument beneath along (the load cell shows the extra weight).
//! - With chance `neighbour` (a fault profile's), the magnet takes an instrument beside the one
//!   under it instead: one whose outline comes within [`NEIGHBOUR_REACH_M`] of the magnet,
//!   pulled over to it (nearest point first) — what the load cell alone cannot tell when the two
//!   weigh alike, and what the gripper camera's check is for.
//! - When the current falls to zero, what hangs there drops — if the current oscillated through
//!   zero several times on the way (the demagnetizing waveform). Cut abruptly, residual
//!   magnetism keeps an instrument stuck with probability `stick_abrupt`. After the waveform it
//!   stays stuck with probability `stick`; once it has, a repeated waveform frees it only half
//!   the time ([`REPEAT_STICK`]: the cause that kept it is assumed to persist).
//! - A dropped instrument lands in the bin under the gripper at a location with bins, back in
//!   the tray at a tray, on the table at any other location, else on the floor.
#![allow(
    clippy::indexing_slicing,
    reason = "tray indices come from `tray_here` and instrument indices from searches over the same tray's `placed`, both within the simulator's own vectors"
)]

use super::SimRobot;
use crate::rng::Rng;
use crate::robot::truth::Landing;
use crate::vision::geometry::{Affine, Pose4};
use crate::vision::scene::Placed;

/// The chance, at least, that an instrument which stayed stuck after a waveform stays stuck
/// after another: errand's own conservative assumption (the seed gives no figure for a repeat;
/// docs/files.md), so that a mission's repeated releases are not credited with more than a
/// coin toss each.
pub const REPEAT_STICK: f64 = 0.5;

/// How far from the magnet an instrument it takes instead of the one under it may lie, metres.
pub const NEIGHBOUR_REACH_M: f64 = 0.02;

/// Thickness of an instrument, metres.
pub const THICKNESS_M: f64 = 0.004;
/// Contact stiffness of the compliant joint, N/m.
const STIFFNESS: f64 = 500.0;

/// A place the robot can stand at with the gripper: its name, pose and bins.
#[derive(Debug, Clone)]
pub struct Station {
    /// Location name.
    pub name: String,
    /// Its pose.
    pub pose: [f64; 3],
    /// Its bins, by instrument kind.
    pub bins: Vec<String>,
}

/// How often the gripper goes wrong on its own.
#[derive(Debug, Clone, PartialEq)]
pub struct GripFaults {
    /// Chance that a pick which should hold slips off anyway.
    pub slip: f64,
    /// Chance that an instrument stays stuck when the current is cut without the waveform.
    pub stick_abrupt: f64,
    /// Chance that an instrument stays stuck even after the waveform.
    pub stick: f64,
    /// The arm's calibration error: where the gripper truly is, relative to where it reports
    /// being (robot frame, metres).
    pub arm_offset: [f64; 2],
    /// Chance that the magnet takes an instrument beside the one under it instead.
    pub neighbour: f64,
}

impl Default for GripFaults {
    fn default() -> Self {
        GripFaults {
            slip: 0.03,
            stick_abrupt: 0.6,
            stick: 0.0,
            arm_offset: [0.0, 0.0],
            neighbour: 0.0,
        }
    }
}

/// The gripper's state in the simulator.
#[derive(Debug, Clone)]
pub struct Gripper {
    pub(super) pos: [f64; 3],
    pub(super) target: [f64; 3],
    pub(super) force: f64,
    pub(super) current: f64,
    /// Sign changes of the current since it was last strong.
    reversals: u32,
    last_sign: f64,
    /// Whether this energizing already tried to take hold.
    tried: bool,
    /// Whether the magnet is on (energized and not yet released).
    on: bool,
    /// How long the current has been (nearly) zero while on, seconds.
    off_for: f64,
    /// Whether what is held stayed stuck after a waveform already.
    stuck_before: bool,
    pub(super) held: Vec<Placed>,
    /// Where the magnet truly was when it took what it holds (robot frame, metres): what is
    /// held hangs under the magnet as it lay around that point.
    pub(super) took_at: [f64; 2],
    pub(super) drops: Vec<Landing>,
    pub(super) faults: GripFaults,
    pub(super) stations: Vec<Station>,
    rng: Rng,
}

impl Gripper {
    pub(super) fn new(rest: [f64; 3], seed: u64) -> Self {
        Gripper {
            pos: rest,
            target: rest,
            force: 0.0,
            current: 0.0,
            reversals: 0,
            last_sign: 0.0,
            tried: false,
            on: false,
            off_for: 0.0,
            stuck_before: false,
            held: Vec::new(),
            took_at: [0.0, 0.0],
            drops: Vec::new(),
            faults: GripFaults::default(),
            stations: Vec::new(),
            rng: Rng::new(seed ^ 0x6121_7e55),
        }
    }
}

impl SimRobot {
    /// Where things dropped from the gripper went, in order.
    pub fn drops(&self) -> &[Landing] {
        &self.gripper.drops
    }

    /// The magnet's current now, amperes.
    pub fn magnet_current(&self) -> f64 {
        self.gripper.current
    }

    /// What hangs from the magnet (library ids).
    pub fn holding(&self) -> Vec<String> {
        self.gripper.held.iter().map(|p| p.id.clone()).collect()
    }

    /// Sets the gripper's fault rates.
    pub fn with_grip_faults(mut self, faults: GripFaults) -> Self {
        self.gripper.faults = faults;
        self
    }

    /// The places with bins or tables the gripper can put things on.
    pub fn with_stations(mut self, stations: Vec<Station>) -> Self {
        self.gripper.stations = stations;
        self
    }

    /// The station the robot stands at (within 0.35 m and 30° of its pose), if any.
    fn station_here(&self) -> Option<&Station> {
        self.gripper.stations.iter().find(|s| {
            (s.pose[0] - self.x).hypot(s.pose[1] - self.y) <= super::TRAY_VIEW.0
                && crate::geom::angle_diff(self.theta, s.pose[2]).abs() <= super::TRAY_VIEW.1
        })
    }

    /// The tray in view of the camera (and reach of the arm), if any.
    pub(super) fn tray_here(&self) -> Option<usize> {
        self.trays.iter().position(|t| {
            (t.pose[0] - self.x).hypot(t.pose[1] - self.y) <= super::TRAY_VIEW.0
                && crate::geom::angle_diff(self.theta, t.pose[2]).abs() <= super::TRAY_VIEW.1
        })
    }

    /// Where the gripper truly is over the surface when it reports `pos` (robot frame, x and y).
    pub(super) fn tip_at(&self, pos: [f64; 3]) -> [f64; 2] {
        let o = self.gripper.faults.arm_offset;
        [pos[0] + o[0], pos[1] + o[1]]
    }

    /// The camera pixel under a robot-frame point.
    pub(super) fn pixel_of(&self, p: [f64; 2]) -> Option<[f64; 2]> {
        let cam = self.geometry.camera.as_ref()?;
        let m = cam.mm_per_px / 1000.0;
        let (cx, cy) = (cam.width as f64 / 2.0, cam.height as f64 / 2.0);
        Some([cx - p[1] / m, cy - (p[0] - cam.ahead_m) / m])
    }

    /// Indices of the tray's instruments covering pixel `px`, lowest first.
    fn covering(&self, tray: usize, px: [f64; 2]) -> Vec<usize> {
        covering_in(&self.footprints(tray), px)
    }

    /// Each of the tray's instruments as [`covering_in`] looks at it: worked out once for a
    /// caller that asks about many pixels.
    fn footprints(&self, tray: usize) -> Vec<Footprint<'_>> {
        match (&self.library, self.trays.get(tray)) {
            (Some(lib), Some(t)) => footprints_of(lib, &t.tray.placed),
            _ => Vec::new(),
        }
    }

    /// Whether instrument `b` lies on instrument `a` anywhere (sampled along `a`'s template).
    fn lies_on(&self, tray: usize, a: usize, b: usize) -> bool {
        let Some(lib) = &self.library else {
            return false;
        };
        let placed = &self.trays[tray].tray.placed;
        let pa = &placed[a];
        let Some(side) = lib
            .instrument(&pa.id)
            .and_then(|i| i.sides.iter().find(|s| s.name == pa.side))
        else {
            return false;
        };
        let fwd = Affine::from_pose(&pa.pose, side.center());
        let (w, h) = (side.image.width(), side.image.height());
        let footprints = self.footprints(tray);
        for ty in (0..h).step_by(4) {
            for tx in (0..w).step_by(4) {
                if side.image.get_pixel(tx, ty).0[0] == 0 {
                    continue;
                }
                let px = fwd.apply([tx as f64 + 0.5, ty as f64 + 0.5]);
                let c = covering_in(&footprints, px);
                let (ia, ib) = (
                    c.iter().position(|&k| k == a),
                    c.iter().position(|&k| k == b),
                );
                if let (Some(ia), Some(ib)) = (ia, ib)
                    && ib > ia
                {
                    return true;
                }
            }
        }
        false
    }

    /// The height of what lies under the gripper at robot-frame (x, y), metres above the work
    /// surface.
    fn surface_at(&self, p: [f64; 2]) -> f64 {
        match (self.tray_here(), self.pixel_of(p)) {
            (Some(t), Some(px)) => self.covering(t, px).len() as f64 * THICKNESS_M,
            _ => 0.0,
        }
    }

    /// Moves the gripper for `dt` seconds.
    pub(super) fn step_arm(&mut self, dt: f64) {
        let Some(arm) = self.geometry.arm.clone() else {
            return;
        };
        let g = &self.gripper;
        let d = [
            g.target[0] - g.pos[0],
            g.target[1] - g.pos[1],
            g.target[2] - g.pos[2],
        ];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let step = arm.speed_mps * dt;
        let mut next = if len <= step {
            g.target
        } else {
            [
                g.pos[0] + d[0] / len * step,
                g.pos[1] + d[1] / len * step,
                g.pos[2] + d[2] / len * step,
            ]
        };
        // The pile (or the floor, or what hangs from the magnet) stops the gripper; the joint
        // gives and pushes back.
        let hanging = self.gripper.held.len() as f64 * THICKNESS_M;
        let tip = self.tip_at(next);
        let surface = self.surface_at(tip) + hanging;
        let mut force = 0.0;
        if next[2] <= surface {
            force = (STIFFNESS * (surface - self.gripper.target[2])).clamp(0.0, 30.0);
            next[2] = surface;
        }
        self.gripper.pos = next;
        self.gripper.force = force;
        if self.gripper.on && self.gripper.current.abs() < 0.02 {
            self.gripper.off_for += dt;
            if self.gripper.off_for >= 0.2 {
                self.released();
            }
        } else {
            self.gripper.off_for = 0.0;
        }
        if force > 0.0 && self.gripper.current.abs() >= 0.1 && !self.gripper.tried {
            self.take_hold();
        }
    }

    /// The magnet, energized in contact: what it takes.
    fn take_hold(&mut self) {
        self.gripper.tried = true;
        let (Some(t), Some(px), Some(lib)) = (
            self.tray_here(),
            self.pixel_of(self.tip_at(self.gripper.pos)),
            self.library.clone(),
        ) else {
            return;
        };
        let under = self.covering(t, px);
        let Some(&top) = under.last() else { return };
        let placed = &self.trays[t].tray.placed;
        let cal = lib
            .instrument(&placed[top].id)
            .map_or(1.0, |i| i.magnet_current_a);
        let i = self.gripper.current.abs();
        if i < 0.8 * cal {
            return;
        }
        if self.gripper.rng.uniform() < self.gripper.faults.slip {
            return;
        }
        // Held down by anything heavier lying on it; lighter ones slide off as it rises.
        let weight = |k: usize| lib.instrument(&placed[k].id).map_or(0.0, |i| i.weight_g);
        let pinned = (0..placed.len())
            .any(|b| b != top && weight(b) > weight(top) && self.lies_on(t, top, b));
        if pinned {
            return;
        }
        // (Drawn only where the fault is on, so that a profile without it draws as before.)
        if self.gripper.faults.neighbour > 0.0
            && self.gripper.rng.uniform() < self.gripper.faults.neighbour
            && let Some((k, shift)) = self.neighbour_of(t, top, px)
        {
            let mut p = self.trays[t].tray.placed.remove(k);
            p.pose.x += shift[0];
            p.pose.y += shift[1];
            self.gripper.took_at = self.tip_at(self.gripper.pos);
            self.gripper.held.push(p);
            return;
        }
        let mut take = vec![top];
        if i > 1.6 * cal && under.len() >= 2 {
            take.push(under[under.len() - 2]);
        }
        take.sort_unstable_by(|a, b| b.cmp(a));
        self.gripper.took_at = self.tip_at(self.gripper.pos);
        for k in take {
            let p = self.trays[t].tray.placed.remove(k);
            self.gripper.held.push(p);
        }
    }

    /// An instrument other than `top` whose outline comes within [`NEIGHBOUR_REACH_M`] of pixel
    /// `px` and that nothing heavier holds down, the nearest; with the shift (pixels) that
    /// brings its nearest point under the magnet.
    fn neighbour_of(&self, t: usize, top: usize, px: [f64; 2]) -> Option<(usize, [f64; 2])> {
        let lib = self.library.as_ref()?;
        let m = self.geometry.camera.as_ref()?.mm_per_px / 1000.0;
        let reach = NEIGHBOUR_REACH_M / m;
        let placed = &self.trays[t].tray.placed;
        let weight = |k: usize| lib.instrument(&placed[k].id).map_or(0.0, |i| i.weight_g);
        let mut best: Option<(f64, usize, [f64; 2])> = None;
        for f in self.footprints(t) {
            let k = f.index;
            if k == top || placed[k].id == placed[top].id {
                continue;
            }
            let fwd = f.inv.inverse()?;
            let (w, h) = (f.image.width(), f.image.height());
            for y in (0..h).step_by(3) {
                for x in (0..w).step_by(3) {
                    if f.image.get_pixel(x, y).0[0] == 0 {
                        continue;
                    }
                    let q = fwd.apply([x as f64 + 0.5, y as f64 + 0.5]);
                    let d = (q[0] - px[0]).hypot(q[1] - px[1]);
                    if d <= reach && best.is_none_or(|b| d < b.0) {
                        best = Some((d, k, [px[0] - q[0], px[1] - q[1]]));
                    }
                }
            }
        }
        let (_, k, shift) = best?;
        let pinned =
            (0..placed.len()).any(|b| b != k && weight(b) > weight(k) && self.lies_on(t, k, b));
        (!pinned).then_some((k, shift))
    }

    /// What hangs under the magnet, as it lay: each held instrument's footprint in the tray
    /// picture of the moment it was taken (see [`Gripper::took_at`]).
    pub(super) fn held_footprints(&self) -> Vec<Footprint<'_>> {
        match &self.library {
            Some(lib) => footprints_of(lib, &self.gripper.held),
            None => Vec::new(),
        }
    }

    /// The load cell: grams hanging from the magnet.
    pub(super) fn held_grams(&self) -> f64 {
        let Some(lib) = &self.library else { return 0.0 };
        let g: f64 = self
            .gripper
            .held
            .iter()
            .map(|p| lib.instrument(&p.id).map_or(0.0, |i| i.weight_g))
            .sum();
        g
    }

    /// Sets the magnet current. Switching it on in contact takes hold; what hangs there drops
    /// once the current has stayed at zero for 0.2 s (see [`Self::step_arm`]).
    pub(super) fn magnet(&mut self, current: f64) {
        self.gripper.current = current;
        if current.abs() >= 0.05 {
            let sign = current.signum();
            if self.gripper.last_sign != 0.0 && sign != self.gripper.last_sign {
                self.gripper.reversals += 1;
            }
            self.gripper.last_sign = sign;
        }
        if !self.gripper.on && current.abs() >= 0.1 {
            self.gripper.on = true;
            self.gripper.tried = false;
            self.gripper.reversals = 0;
            self.gripper.off_for = 0.0;
            if self.gripper.force > 0.0 {
                self.take_hold();
            }
        }
    }

    /// The current has stayed at zero: what hangs there drops — or sticks, by residual
    /// magnetism, unless the current oscillated down (the demagnetizing waveform).
    fn released(&mut self) {
        let waveform = self.gripper.reversals >= 3;
        let held = std::mem::take(&mut self.gripper.held);
        let again = self.gripper.stuck_before;
        for p in held {
            let stick = match (waveform, again) {
                (true, false) => self.gripper.faults.stick,
                (true, true) => self.gripper.faults.stick.max(REPEAT_STICK),
                (false, _) => self.gripper.faults.stick_abrupt,
            };
            if self.gripper.rng.uniform() < stick {
                self.gripper.held.push(p);
            } else {
                self.drop_here(p);
            }
        }
        self.gripper.stuck_before = waveform && !self.gripper.held.is_empty();
        self.gripper.on = false;
        self.gripper.reversals = 0;
        self.gripper.last_sign = 0.0;
        self.gripper.off_for = 0.0;
    }

    fn drop_here(&mut self, mut p: Placed) {
        let at = [self.gripper.pos[0], self.gripper.pos[1]];
        if let Some(t) = self.tray_here()
            && let Some(px) = self.pixel_of(at)
        {
            // Back into the tray, on top, where the gripper is.
            let top = self.trays[t]
                .tray
                .placed
                .iter()
                .map(|q| q.z)
                .fold(0.0, f64::max);
            p.pose = Pose4 {
                x: px[0],
                y: px[1],
                angle: p.pose.angle,
                scale: p.pose.scale,
            };
            p.z = top + 1.0;
            p.tilt = [0.0, 0.0];
            self.trays[t].tray.placed.push(p);
            return;
        }
        let arm = self.geometry.arm.clone();
        let (location, bin) = match (self.station_here(), arm) {
            (Some(s), Some(arm)) => {
                let n = s.bins.len();
                let bin = (0..n)
                    .find(|&i| {
                        let b = arm.bin_position(i, n);
                        (b[0] - at[0]).abs() < arm.bin_pitch_m / 2.0
                            && (b[1] - at[1]).abs() < arm.bin_pitch_m / 2.0
                    })
                    .map(|i| s.bins[i].clone())
                    .unwrap_or_default();
                (s.name.clone(), bin)
            }
            _ => (String::new(), String::new()),
        };
        self.gripper.drops.push(Landing {
            id: p.id,
            location,
            bin,
        });
    }
}

/// One instrument of a tray, for [`covering_in`]: its index, where it lies, image → template.
pub(super) struct Footprint<'a> {
    pub(super) index: usize,
    pub(super) placed: &'a crate::vision::scene::Placed,
    pub(super) inv: Affine,
    pub(super) image: &'a image::GrayImage,
}

/// Each of `placed` as [`covering_in`] looks at it (its template side and where it lies).
fn footprints_of<'a>(
    lib: &'a crate::vision::library::Library,
    placed: &'a [Placed],
) -> Vec<Footprint<'a>> {
    placed
        .iter()
        .enumerate()
        .filter_map(|(k, p)| {
            let side = lib
                .instrument(&p.id)
                .and_then(|i| i.sides.iter().find(|s| s.name == p.side))?;
            let inv = Affine::from_pose(&p.pose, side.center()).inverse()?;
            Some(Footprint {
                index: k,
                placed: p,
                inv,
                image: &side.image,
            })
        })
        .collect()
}

/// Indices of the instruments covering pixel `px`, lowest first.
pub(super) fn covering_in(footprints: &[Footprint<'_>], px: [f64; 2]) -> Vec<usize> {
    let mut out: Vec<(f64, usize)> = Vec::new();
    for f in footprints {
        let p = f.placed;
        let q = f.inv.apply(px);
        let (qx, qy) = (q[0].floor(), q[1].floor());
        if qx < 0.0 || qy < 0.0 || qx >= f.image.width() as f64 || qy >= f.image.height() as f64 {
            continue;
        }
        if f.image.get_pixel(qx as u32, qy as u32).0[0] > 0 {
            out.push((
                p.z + p.tilt[0] * (px[0] - p.pose.x) + p.tilt[1] * (px[1] - p.pose.y),
                f.index,
            ));
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out.into_iter().map(|(_, k)| k).collect()
}
