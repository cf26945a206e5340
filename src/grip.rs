//! Gripping with the compliant electromagnetic gripper (the seed's section IV), as state machines
//! that a robot action steps once per control tick, against any [`Robot`]:
//!
//! - [`PickManoeuvre`]: move above the pick point at the approach height h (default 8 cm), descend
//!   along z until the contact force reaches F_c (the compliant joint lets the magnet settle flat
//!   on the instrument), energize with the instrument's calibrated current, lift, verify by load
//!   cell against the instrument's weight. A failed verification releases what hangs there with
//!   the demagnetizing waveform before it reports.
//! - [`Release`]: I = I0·e^(−t)·cos(ωt), ω = 20, for three seconds (5 % of I0 left), then 0:
//!   oscillating and decaying, so no residual magnetism holds the instrument.
//! - [`PlaceManoeuvre`]: over a bin, down to the drop height, release, check the load cell is
//!   empty.

use crate::robot::Robot;

/// Tunables of the gripper's manoeuvres.
#[derive(Debug, Clone)]
pub struct GripConfig {
    /// Height above the work surface to start the descent from, metres (the seed's h).
    pub approach_m: f64,
    /// Contact force that means full contact, newtons (the seed's F_c).
    pub contact_n: f64,
    /// Time the magnet is given to take hold before lifting, seconds.
    pub settle_s: f64,
    /// How far the load cell may be from the instrument's weight, as a fraction of it (at
    /// least 3 g): instruments of one pattern weigh alike to a few percent, and a neighbour
    /// the magnet took instead differs by more (58 g against 54 g took a wrong delivery).
    pub weight_tolerance: f64,
    /// The release waveform's length, seconds.
    pub release_s: f64,
    /// Its angular frequency, rad/s.
    pub omega: f64,
    /// The longest any one motion may take, seconds.
    pub motion_timeout_s: f64,
    /// Height a placed instrument is dropped from, metres.
    pub drop_m: f64,
    /// Releases a place makes before it gives up on an instrument stuck to the magnet: the
    /// seed's waveform, then each repeat stronger and over a shifted point (a small shake).
    pub releases: u32,
    /// How much stronger each repeat starts than the one before (×, up to the arm's maximum).
    pub release_boost: f64,
    /// How far each repeat shifts sideways over the bin, metres (alternating sides).
    pub shake_m: f64,
}

/// The seed's approach height h: above the pick point before the descent along z, metres.
pub const APPROACH_M: f64 = 0.08;
/// [`APPROACH_M`] as the actions' declared default (`pick`'s `approach`, `align`'s `height`).
pub const APPROACH: &str = "0.08";

/// The releases a place makes unless the mission says otherwise (`releases:`).
pub const RELEASES: u32 = 3;

impl Default for GripConfig {
    fn default() -> Self {
        GripConfig {
            approach_m: APPROACH_M,
            contact_n: 2.0,
            settle_s: 0.3,
            weight_tolerance: 0.05,
            release_s: 3.0,
            omega: 20.0,
            motion_timeout_s: 10.0,
            drop_m: 0.10,
            releases: RELEASES,
            release_boost: 1.25,
            shake_m: 0.004,
        }
    }
}

/// What a manoeuvre did this tick.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// Still moving.
    Running,
    /// Finished as asked.
    Done,
    /// Could not: why (the robot is safe: the magnet released).
    Failed(String),
}

/// The demagnetizing release: I = I0·e^(−t)·cos(ωt).
#[derive(Debug, Clone)]
pub struct Release {
    i0: f64,
    start: f64,
    duration: f64,
    omega: f64,
}

impl Release {
    /// A release from current `i0` starting at `now` (seconds).
    pub fn new(i0: f64, now: f64, cfg: &GripConfig) -> Self {
        Release {
            i0,
            start: now,
            duration: cfg.release_s,
            omega: cfg.omega,
        }
    }

    /// The waveform's current at `now`.
    pub fn current(&self, now: f64) -> f64 {
        let t = (now - self.start).max(0.0);
        if t >= self.duration {
            0.0
        } else {
            self.i0 * (-t).exp() * (self.omega * t).cos()
        }
    }

    /// Drives the magnet for this tick; true when the waveform has ended (current 0).
    pub fn step<R: Robot + ?Sized>(&self, robot: &mut R, now: f64) -> bool {
        let i = self.current(now);
        robot.set_magnet(i);
        now - self.start >= self.duration
    }
}

#[derive(Debug, Clone)]
enum Phase {
    Above,
    /// Above the point, waiting for [`PickManoeuvre::aim`] or [`PickManoeuvre::descend`] (a
    /// manoeuvre made [`PickManoeuvre::looking`]).
    Hover,
    Descend,
    Energize,
    Lift,
    Verify,
    /// Lifted and weighed right, waiting for the caller's look at what hangs under the magnet
    /// ([`PickManoeuvre::confirm`] or [`PickManoeuvre::reject`]; a manoeuvre made
    /// [`PickManoeuvre::checking`]).
    Seen,
    Confirmed,
    Releasing(Release, String),
}

/// One pick attempt at a point.
#[derive(Debug, Clone)]
pub struct PickManoeuvre {
    at: [f64; 2],
    current_a: f64,
    expected_g: f64,
    cfg: GripConfig,
    phase: Phase,
    since: f64,
    /// The other instruments that may lie under the magnet, with their weights: a reading
    /// nearer one of them than the target's weight means the magnet took that one.
    others_g: Vec<(String, f64)>,
    /// Whether to hover above the point for a look before descending.
    look: bool,
    /// For an instrument whose code could not be read: the weights it may have (grams), in
    /// place of one expected weight.
    between_g: Option<[f64; 2]>,
    /// Whether to wait, lifted, for the caller's look at what the magnet holds.
    check: bool,
}

fn near(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    (a[0] - b[0]).abs() < tol && (a[1] - b[1]).abs() < tol && (a[2] - b[2]).abs() < tol
}

impl PickManoeuvre {
    /// A pick at `at` (robot frame, metres) with `current_a`, expecting `expected_g` on the load
    /// cell, starting at `now`.
    pub fn new(at: [f64; 2], current_a: f64, expected_g: f64, cfg: GripConfig, now: f64) -> Self {
        PickManoeuvre {
            at,
            current_a,
            expected_g,
            cfg,
            phase: Phase::Above,
            since: now,
            others_g: Vec::new(),
            look: false,
            between_g: None,
            check: false,
        }
    }

    /// Lifted and weighed right, the manoeuvre waits ([`PickManoeuvre::seeing`]) for its
    /// caller to look at what hangs under the magnet: [`PickManoeuvre::confirm`], or
    /// [`PickManoeuvre::reject`] to put it back and fail.
    pub fn checking(mut self) -> Self {
        self.check = true;
        self
    }

    /// Whether it waits, lifted, for the caller's look at what it holds.
    pub fn seeing(&self) -> bool {
        matches!(self.phase, Phase::Seen)
    }

    /// What the magnet holds is the instrument meant: the pick is done.
    pub fn confirm(&mut self, now: f64) {
        self.to(Phase::Confirmed, now);
    }

    /// What the magnet holds is not the instrument meant: release it where it was taken (back
    /// onto the pile) and fail with `why`.
    pub fn reject(&mut self, why: String, now: f64) {
        self.release(why, now);
    }

    /// Weighed right: done, or the caller's look first.
    fn weighed(&mut self, now: f64) -> Step {
        if self.check {
            self.to(Phase::Seen, now);
            Step::Running
        } else {
            Step::Done
        }
    }

    /// An instrument of unknown weight: the load cell must read between `lo` and `hi` grams
    /// (the lightest and the heaviest the library knows, with the tolerance), else nothing or
    /// more than one instrument came up.
    pub fn weighing_between(mut self, lo: f64, hi: f64) -> Self {
        let tol = |w: f64| (self.cfg.weight_tolerance * w).max(3.0);
        self.between_g = Some([(lo - tol(lo)).max(3.0), hi + tol(hi)]);
        self
    }

    /// The manoeuvre stops above the point ([`PickManoeuvre::hovering`]) until its caller has
    /// looked (with the gripper camera) and said where to go: [`PickManoeuvre::aim`] or
    /// [`PickManoeuvre::descend`].
    pub fn looking(mut self) -> Self {
        self.look = true;
        self
    }

    /// Whether it waits above the point for the caller's look.
    pub fn hovering(&self) -> bool {
        matches!(self.phase, Phase::Hover)
    }

    /// The point it is aimed at (robot frame, metres).
    pub fn aimed_at(&self) -> [f64; 2] {
        self.at
    }

    /// Aims again at `at` (the look found the arm out of calibration): above it, then down
    /// without another look.
    pub fn aim(&mut self, at: [f64; 2], now: f64) {
        self.at = at;
        self.look = false;
        self.to(Phase::Above, now);
    }

    /// Goes down from where it hovers.
    pub fn descend(&mut self, now: f64) {
        self.look = false;
        self.to(Phase::Descend, now);
    }

    /// The other instruments vision saw in the tray, by name and weight (grams): the load cell
    /// check then also refuses a reading that fits one of them better than the target.
    pub fn with_others(mut self, others_g: Vec<(String, f64)>) -> Self {
        self.others_g = others_g;
        self
    }

    fn to(&mut self, phase: Phase, now: f64) {
        self.phase = phase;
        self.since = now;
    }

    fn release(&mut self, why: String, now: f64) {
        let r = Release::new(self.current_a, now, &self.cfg);
        self.to(Phase::Releasing(r, why), now);
    }

    /// Advances the manoeuvre by one control tick.
    pub fn step<R: Robot + ?Sized>(&mut self, robot: &mut R, now: f64) -> Step {
        let Some(pos) = robot.arm_position() else {
            return Step::Failed("this robot has no arm".into());
        };
        let [x, y] = self.at;
        let h = self.cfg.approach_m;
        let elapsed = now - self.since;
        let timed_out = elapsed > self.cfg.motion_timeout_s;
        match self.phase.clone() {
            Phase::Above => {
                let target = [x, y, h];
                if let Err(e) = robot.move_arm(target) {
                    return Step::Failed(e.to_string());
                }
                if near(pos, target, 0.003) {
                    let next = if self.look {
                        Phase::Hover
                    } else {
                        Phase::Descend
                    };
                    self.to(next, now);
                } else if timed_out {
                    return Step::Failed(format!(
                        "the arm did not reach ({x:.3}, {y:.3}) at {h:.2} m"
                    ));
                }
                Step::Running
            }
            Phase::Hover => {
                let _ = robot.move_arm([x, y, h]);
                if timed_out {
                    // The caller never looked: go down where the tray camera said.
                    self.descend(now);
                }
                Step::Running
            }
            Phase::Descend => {
                // Aim below the surface: the compliant joint stops the magnet on what is there.
                let _ = robot.move_arm([x, y, -0.02]);
                if robot.contact_force() >= self.cfg.contact_n {
                    let _ = robot.move_arm([x, y, pos[2]]);
                    robot.set_magnet(self.current_a);
                    self.to(Phase::Energize, now);
                } else if pos[2] <= -0.015 || timed_out {
                    let _ = robot.move_arm([x, y, h]);
                    return Step::Failed(format!(
                        "no contact: the gripper met nothing at ({x:.3}, {y:.3})"
                    ));
                }
                Step::Running
            }
            Phase::Energize => {
                robot.set_magnet(self.current_a);
                if elapsed >= self.cfg.settle_s {
                    let _ = robot.move_arm([x, y, h]);
                    self.to(Phase::Lift, now);
                }
                Step::Running
            }
            Phase::Lift => {
                let _ = robot.move_arm([x, y, h]);
                if pos[2] >= h - 0.003 {
                    self.to(Phase::Verify, now);
                } else if timed_out {
                    self.release("the arm could not lift".into(), now);
                }
                Step::Running
            }
            Phase::Verify => {
                let g = robot.load_cell();
                let g = if g.abs() < 0.5 { 0.0 } else { g };
                if let Some([lo, hi]) = self.between_g {
                    if (lo..=hi).contains(&g) {
                        return self.weighed(now);
                    }
                    let why = if g < lo {
                        format!(
                            "load cell read {g:.0} g (an instrument weighs {lo:.0} g or more): nothing held"
                        )
                    } else {
                        format!(
                            "load cell read {g:.0} g (an instrument weighs {hi:.0} g at most): more than one came along"
                        )
                    };
                    self.release(why, now);
                    return Step::Running;
                }
                let tol = self.cfg.weight_tolerance * self.expected_g;
                let off = (g - self.expected_g).abs();
                let nearer = self
                    .others_g
                    .iter()
                    .filter(|(_, w)| (g - w).abs() + 1.0 < off)
                    .min_by(|a, b| (g - a.1).abs().total_cmp(&(g - b.1).abs()));
                if let (true, Some((name, w))) = (off <= tol.max(3.0), nearer) {
                    // Within the tolerance, yet nearer another instrument's weight: the magnet
                    // took that one (beside or under the target). Put it back rather than
                    // deliver the wrong instrument.
                    let why = format!(
                        "load cell read {g:.0} g (expected {:.0} g): nearer {name}'s {w:.0} g, so the magnet took another instrument",
                        self.expected_g
                    );
                    self.release(why, now);
                    Step::Running
                } else if off <= tol.max(3.0) {
                    self.weighed(now)
                } else {
                    let why = if g < 3.0 {
                        format!(
                            "load cell read {g:.0} g (expected {:.0} g): nothing held",
                            self.expected_g
                        )
                    } else if g > self.expected_g {
                        format!(
                            "load cell read {g:.0} g (expected {:.0} g): another instrument came along",
                            self.expected_g
                        )
                    } else {
                        format!(
                            "load cell read {g:.0} g (expected {:.0} g)",
                            self.expected_g
                        )
                    };
                    self.release(why, now);
                    Step::Running
                }
            }
            Phase::Seen => {
                let _ = robot.move_arm([x, y, h]);
                if timed_out {
                    // The caller never looked: the load cell's word stands.
                    self.confirm(now);
                }
                Step::Running
            }
            Phase::Confirmed => Step::Done,
            Phase::Releasing(r, why) => {
                if r.step(robot, now) {
                    Step::Failed(why)
                } else {
                    Step::Running
                }
            }
        }
    }
}

#[derive(Debug, Clone)]
enum PlacePhase {
    Over,
    Down,
    Releasing(Release),
    Up,
}

/// Putting the held instrument down over a point (a bin, a staging table).
#[derive(Debug, Clone)]
pub struct PlaceManoeuvre {
    at: [f64; 2],
    current_a: f64,
    cfg: GripConfig,
    phase: PlacePhase,
    since: f64,
    /// Releases begun so far.
    released: u32,
}

impl PlaceManoeuvre {
    /// A place at `at` (robot frame, metres), the magnet at `current_a` now.
    pub fn new(at: [f64; 2], current_a: f64, cfg: GripConfig, now: f64) -> Self {
        PlaceManoeuvre {
            at,
            current_a,
            cfg,
            phase: PlacePhase::Over,
            since: now,
            released: 0,
        }
    }

    /// Releases begun so far: 1 when the first waveform freed the instrument.
    pub fn releases(&self) -> u32 {
        self.released
    }

    /// Whether the release over the bin has begun (halting now should let it finish).
    pub fn letting_go(&self) -> bool {
        matches!(self.phase, PlacePhase::Releasing(_) | PlacePhase::Up)
    }

    /// Advances the manoeuvre by one control tick.
    pub fn step<R: Robot + ?Sized>(&mut self, robot: &mut R, now: f64) -> Step {
        let Some(pos) = robot.arm_position() else {
            return Step::Failed("this robot has no arm".into());
        };
        let [x, y] = self.at;
        let high = self.cfg.approach_m + self.cfg.drop_m;
        let timed_out = now - self.since > self.cfg.motion_timeout_s;
        match self.phase.clone() {
            PlacePhase::Over => {
                let target = [x, y, high];
                if let Err(e) = robot.move_arm(target) {
                    return Step::Failed(e.to_string());
                }
                if near(pos, target, 0.003) {
                    self.phase = PlacePhase::Down;
                    self.since = now;
                } else if timed_out {
                    return Step::Failed("the arm did not reach the bin".into());
                }
                Step::Running
            }
            PlacePhase::Down => {
                // A repeat comes down beside the first point, on alternating sides: a shake.
                let side = match self.released {
                    0 => 0.0,
                    k if k % 2 == 1 => 1.0,
                    _ => -1.0,
                };
                let target = [x, y + side * self.cfg.shake_m, self.cfg.drop_m];
                let _ = robot.move_arm(target);
                if near(pos, target, 0.003) || timed_out {
                    let most = robot
                        .geometry()
                        .arm
                        .as_ref()
                        .map_or(f64::INFINITY, |a| a.max_current_a);
                    let i0 = (self.current_a * self.cfg.release_boost.powi(self.released as i32))
                        .min(most.max(self.current_a));
                    self.released += 1;
                    self.phase = PlacePhase::Releasing(Release::new(i0, now, &self.cfg));
                    self.since = now;
                }
                Step::Running
            }
            PlacePhase::Releasing(r) => {
                if r.step(robot, now) {
                    let _ = robot.move_arm([x, y, high]);
                    self.phase = PlacePhase::Up;
                    self.since = now;
                }
                Step::Running
            }
            PlacePhase::Up => {
                // Rise, then read the load cell: what still hangs there stuck to the magnet.
                let _ = robot.move_arm([x, y, high]);
                if (pos[2] >= high - 0.003 && now - self.since >= 0.5) || timed_out {
                    let g = robot.load_cell();
                    if g > 3.0 && self.released < self.cfg.releases.max(1) {
                        // Still there: down again and a stronger waveform.
                        self.phase = PlacePhase::Down;
                        self.since = now;
                        return Step::Running;
                    }
                    if g > 3.0 {
                        let n = self.released;
                        return Step::Failed(format!(
                            "the instrument stuck to the magnet ({g:.0} g after {})",
                            if n == 1 {
                                "the release".to_string()
                            } else {
                                format!("{n} releases")
                            }
                        ));
                    }
                    return Step::Done;
                }
                Step::Running
            }
        }
    }
}

/// What a run does with an instrument still held when it ends without having put it down
/// (Ctrl-C, SIGTERM, a cancelled request, `--max-time`, any failure): the mission's
/// `on_halt:`.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum OnHalt {
    /// Stop the wheels and keep the magnet on: the instrument stays held where the robot stands
    /// until a technician (or the next mission) puts it down. The default: nothing falls.
    #[default]
    Hold,
    /// Drive to this location and put it down there (its bin for the instrument's kind, or on
    /// its table); if that fails too, hold.
    CarryTo(String),
    /// Release it with the demagnetizing waveform wherever the robot is (errand's behaviour
    /// before `on_halt:`); where it went is reported.
    Release,
}

impl OnHalt {
    /// The policy as a mission file writes it, for `tree --format json`.
    pub fn json(&self) -> serde_json::Value {
        match self {
            OnHalt::Hold => serde_json::json!("hold"),
            OnHalt::Release => serde_json::json!("release"),
            OnHalt::CarryTo(to) => serde_json::json!({"carry_to": to}),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_approach_height_is_one_number() {
        assert_eq!(APPROACH.parse::<f64>(), Ok(APPROACH_M));
    }

    #[test]
    fn the_release_waveform_oscillates_decays_and_ends_at_zero() {
        let cfg = GripConfig::default();
        let r = Release::new(1.0, 10.0, &cfg);
        assert_eq!(r.current(10.0), 1.0);
        // Half a period later (π/20 s) the current has reversed.
        assert!(r.current(10.0 + std::f64::consts::PI / 20.0) < -0.8);
        // Decaying as e^-t.
        let t = std::f64::consts::TAU / 20.0 * 9.0;
        assert!((r.current(10.0 + t) - (-t).exp()).abs() < 1e-9);
        assert_eq!(r.current(13.0), 0.0);
        assert_eq!(r.current(20.0), 0.0);
    }
}

/// An instrument the gripper holds.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Held {
    /// Library id.
    pub id: String,
    /// Its name in the picture it was identified in (`clamp-kelly#2`).
    pub instance: String,
    /// Its kind (the bin it is sorted into).
    pub kind: String,
    /// Its weight, grams.
    pub weight_g: f64,
    /// The current holding it, amperes.
    pub current_a: f64,
    /// Where it was picked.
    pub from: String,
    /// How it hangs under the magnet, as the pick's look saw it (for `verify`): its side up,
    /// and the affine map (rows `[a, b, tx]`, `[c, d, ty]`) of magnet-relative robot-frame
    /// metres to its template's pixels. Not reported.
    #[serde(skip)]
    pub hangs: Option<(String, [[f64; 3]; 2])>,
}

/// One pick, as the summary reports it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PickRecord {
    /// The instrument (its name in the picture).
    pub id: String,
    /// Where.
    pub at: String,
    /// Attempts it took.
    pub attempts: u32,
    /// Whether it ended held.
    pub ok: bool,
    /// Why the last attempt failed, if it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// One instrument put down, as the summary reports it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Delivery {
    /// Library id.
    pub id: String,
    /// The location.
    pub to: String,
    /// The bin there (empty: set down on the table, or on the floor where `to` is empty).
    pub bin: String,
    /// Put down by the mission's `on_halt:` policy, not by a node that finished.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub on_halt: bool,
    /// Set aside in an exception bin (`set_aside`) for a person to look at: why.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub set_aside: Option<String>,
}

/// What gripping has done in a run, and what it holds now.
#[derive(Debug, Clone, Default)]
pub struct GripState {
    /// What hangs from the magnet.
    pub held: Option<Held>,
    /// The current last set, amperes.
    pub current_a: f64,
    /// A release still under way (after a halt): stepped every tick until done.
    pub pending_release: Option<Release>,
    /// Instruments given up on, by location: (location, library id, pixel where it was).
    pub failed: Vec<(String, String, [f64; 2])>,
    /// Every pick.
    pub picks: Vec<PickRecord>,
    /// Every instrument put down.
    pub deliveries: Vec<Delivery>,
    /// The instruments the last `identify` saw, with their weights (grams): what a pick's load
    /// cell check tells the target from.
    pub seen_g: Vec<(String, f64)>,
    /// The arm's calibration error as the gripper camera measured it before picks: where the
    /// gripper truly is minus where the arm reports (robot frame, metres), the mean of that
    /// many looks. Later picks aim corrected by it.
    pub arm_error: Option<([f64; 2], u32)>,
}

impl GripState {
    /// Whether `id` at pixel `px` of the tray at `location` was given up on.
    pub fn gave_up_on(&self, location: &str, id: &str, px: [f64; 2]) -> bool {
        self.failed
            .iter()
            .any(|(l, i, p)| l == location && i == id && (p[0] - px[0]).hypot(p[1] - px[1]) < 40.0)
    }

    /// The current a release should start from: what holds the instrument, or the last set
    /// (at least 0.5 A, enough to oscillate through zero).
    pub fn release_current(&self) -> f64 {
        self.held
            .as_ref()
            .map_or(0.0, |h| h.current_a)
            .max(self.current_a.abs())
            .max(0.5)
    }

    /// Whether the magnet may be on: something held, a current set, a release under way.
    pub fn magnet_may_be_on(&self) -> bool {
        self.held.is_some() || self.current_a.abs() > 0.0 || self.pending_release.is_some()
    }

    /// Starts a release that [`Self::service`] steps from now on (unless one is under way); what
    /// is held counts as let go.
    pub fn begin_release(&mut self, now: f64) {
        if self.pending_release.is_none() {
            let i0 = self.release_current();
            self.pending_release = Some(Release::new(i0, now, &GripConfig::default()));
        }
        self.held = None;
    }

    /// How many times picks gave up on `id` at pixel `px` of the tray at `location`.
    pub fn times_given_up(&self, location: &str, id: &str, px: [f64; 2]) -> usize {
        self.failed
            .iter()
            .filter(|(l, i, p)| {
                l == location && i == id && (p[0] - px[0]).hypot(p[1] - px[1]) < 40.0
            })
            .count()
    }

    /// Steps a pending release; true while one is under way.
    pub fn service<R: Robot + ?Sized>(&mut self, robot: &mut R, now: f64) -> bool {
        if let Some(r) = &self.pending_release {
            if r.step(robot, now) {
                self.pending_release = None;
                self.current_a = 0.0;
                return false;
            }
            return true;
        }
        false
    }
}
