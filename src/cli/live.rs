//! The live view's terminal (`run --live`, `trace replay`): the screen errand draws on (stderr,
//! raw mode, the alternate screen, given back whatever happens), the keys, and the pacing of a
//! dry run a person watches.

use std::io::{self, Stderr};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use errand::session::Progress;
use errand::trace::Event;
use errand::view::{Backdrop, Footer, View};
use ratatui::Terminal;
use ratatui::backend::CrosstermBackend;
use ratatui::crossterm::event::{self, Event as TermEvent, KeyCode, KeyEventKind, KeyModifiers};
use ratatui::crossterm::{cursor, execute, terminal};

/// The speeds `+` and `-` step through (× real time); the last is as fast as the machine goes.
pub const SPEEDS: [f64; 11] = [
    0.25,
    0.5,
    1.0,
    2.0,
    5.0,
    10.0,
    20.0,
    50.0,
    100.0,
    1000.0,
    f64::INFINITY,
];

/// `--speed`: a factor above 0, or `max` (as fast as the machine goes).
/// The slowest and fastest pace a dry run is shown at, × real time (`max` aside).
pub const SPEED_MIN: f64 = 0.01;
/// See [`SPEED_MIN`].
pub const SPEED_MAX: f64 = 100_000.0;

/// `--speed`: a factor of real time, or `max`.
pub fn parse_speed(s: &str) -> Result<f64, String> {
    if s.eq_ignore_ascii_case("max") {
        return Ok(f64::INFINITY);
    }
    match s.parse::<f64>() {
        Ok(x) if (SPEED_MIN..=SPEED_MAX).contains(&x) => Ok(x),
        _ => Err(format!(
            "`{s}` is not a speed: give a factor from {SPEED_MIN} to {SPEED_MAX} (1 is real time) or `max`"
        )),
    }
}

/// The nearest of [`SPEEDS`] to `x`.
pub fn speed_index(x: f64) -> usize {
    if x.is_infinite() {
        return SPEEDS.len() - 1;
    }
    SPEEDS
        .iter()
        .enumerate()
        .min_by(|a, b| {
            let d = |s: f64| {
                if s.is_finite() {
                    (s.ln() - x.ln()).abs()
                } else {
                    f64::MAX
                }
            };
            d(*a.1).total_cmp(&d(*b.1))
        })
        .map_or(2, |(i, _)| i)
}

/// How a speed is shown.
pub fn pace_text(paused: bool, speed: f64) -> String {
    if paused {
        "PAUSED".into()
    } else if speed.is_finite() {
        format!("×{speed}")
    } else {
        "as fast as it goes".into()
    }
}

/// Whether a full-screen view can be shown: stderr and stdin are terminals.
pub fn available() -> bool {
    io::IsTerminal::is_terminal(&io::stderr()) && io::IsTerminal::is_terminal(&io::stdin())
}

/// The terminal in the view's hands: raw mode and the alternate screen until dropped.
pub struct Screen {
    terminal: Terminal<CrosstermBackend<Stderr>>,
}

impl Screen {
    /// Takes the terminal.
    pub fn open() -> io::Result<Screen> {
        terminal::enable_raw_mode()?;
        let mut err = io::stderr();
        if let Err(e) = execute!(err, terminal::EnterAlternateScreen, cursor::Hide) {
            let _ = terminal::disable_raw_mode();
            return Err(e);
        }
        let terminal = Terminal::new(CrosstermBackend::new(io::stderr()));
        match terminal {
            Ok(terminal) => Ok(Screen { terminal }),
            Err(e) => {
                restore();
                Err(e)
            }
        }
    }

    /// Draws the view.
    pub fn draw(&mut self, view: &View, backdrop: &Backdrop, footer: &Footer) {
        // A failed draw (the terminal gone) leaves the run going; the summary still comes.
        let _ = self
            .terminal
            .draw(|f| errand::view::draw(f, view, backdrop, footer));
    }
}

fn restore() {
    let _ = execute!(io::stderr(), terminal::LeaveAlternateScreen, cursor::Show);
    let _ = terminal::disable_raw_mode();
}

impl Drop for Screen {
    fn drop(&mut self) {
        restore();
    }
}

/// Whether the terminal is gone: a hung-up terminal polls as quiet or as readable with
/// nothing to read, never as an error, and the shell that ran errand in it has gone too (errand
/// is left to init). Nobody can press `q` any more.
fn orphaned() -> bool {
    std::os::unix::process::parent_id() == 1
        || !io::IsTerminal::is_terminal(&io::stdin())
        || terminal::size().is_err()
}

/// A key a person pressed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Key {
    /// Space: pause or resume.
    Pause,
    /// `s` or `.`: one tick (live) or one event (replay).
    Step,
    /// `+`: faster.
    Faster,
    /// `-`: slower.
    Slower,
    /// `q`, Esc or Ctrl-C: quit.
    Quit,
    /// Seek by this many seconds (←/→ 10 s, PgUp/PgDn 60 s).
    Seek(f64),
    /// Home: the start.
    Start,
    /// End: the end.
    End,
}

/// The next key within `wait`, if one is pressed.
///
/// Keys are read on a thread of their own and handed over here: crossterm's `poll` never
/// returns once the terminal has hung up, and a view that waits on it would spin for ever.
pub fn key(wait: Duration) -> Option<Key> {
    if orphaned() {
        return Some(Key::Quit);
    }
    static KEYS: std::sync::OnceLock<std::sync::Mutex<Receiver<Key>>> = std::sync::OnceLock::new();
    let keys = KEYS.get_or_init(|| {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            loop {
                let k = match event::read() {
                    Ok(TermEvent::Key(k)) => map_key(k),
                    Ok(_) => None,
                    Err(_) => Some(Key::Quit),
                };
                if let Some(k) = k
                    && (tx.send(k).is_err() || k == Key::Quit && orphaned())
                {
                    return;
                }
            }
        });
        std::sync::Mutex::new(rx)
    });
    let rx = keys.lock().ok()?;
    match rx.recv_timeout(wait) {
        Ok(k) => Some(k),
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => None,
        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => Some(Key::Quit),
    }
}

fn map_key(k: event::KeyEvent) -> Option<Key> {
    if k.kind != KeyEventKind::Press {
        return None;
    }
    Some(match k.code {
        KeyCode::Char(' ') | KeyCode::Char('p') => Key::Pause,
        KeyCode::Char('s') | KeyCode::Char('.') => Key::Step,
        KeyCode::Char('+') | KeyCode::Char('=') => Key::Faster,
        KeyCode::Char('-') | KeyCode::Char('_') => Key::Slower,
        KeyCode::Char('c') if k.modifiers.contains(KeyModifiers::CONTROL) => Key::Quit,
        KeyCode::Char('q') | KeyCode::Esc => Key::Quit,
        KeyCode::Left => Key::Seek(-10.0),
        KeyCode::Right => Key::Seek(10.0),
        KeyCode::PageUp => Key::Seek(-60.0),
        KeyCode::PageDown => Key::Seek(60.0),
        KeyCode::Home => Key::Start,
        KeyCode::End => Key::End,
        _ => return None,
    })
}

/// How often the screen is drawn at most.
const FRAME: Duration = Duration::from_millis(50);

/// A run a person watches: the view fed from the trace's channel after every tick, the keys,
/// and the dry run paced to the chosen speed.
pub struct Live {
    screen: Screen,
    /// What is shown.
    pub view: View,
    backdrop: Backdrop,
    events: Receiver<Event>,
    paused: bool,
    step: bool,
    speed: usize,
    anchor: (Instant, f64),
    drawn: Option<Instant>,
    quit: Arc<AtomicUsize>,
    quitting: bool,
    real_robot: bool,
}

impl Live {
    /// A live view of a run whose trace sends its events to `events`; quitting stores
    /// [`errand::session::QUIT`] in `quit`. A real robot keeps its own pace: no pausing.
    pub fn new(
        screen: Screen,
        backdrop: Backdrop,
        events: Receiver<Event>,
        speed: f64,
        quit: Arc<AtomicUsize>,
        real_robot: bool,
    ) -> Self {
        Live {
            screen,
            view: View::new(),
            backdrop,
            events,
            paused: false,
            step: false,
            speed: speed_index(speed),
            anchor: (Instant::now(), 0.0),
            drawn: None,
            quit,
            quitting: false,
            real_robot,
        }
    }

    fn footer(&self, done: bool) -> Footer {
        let keys = if done {
            "q leave (the summary follows)"
        } else if self.real_robot {
            "q stop the robot and quit"
        } else {
            "space pause/resume · s step one tick · +/- speed · q quit (halts the tree, stops the robot)"
        };
        Footer {
            mode: if self.real_robot { "robot" } else { "dry run" }.into(),
            keys: keys.into(),
            pace: if self.real_robot {
                "real time".into()
            } else {
                pace_text(self.paused, SPEEDS.get(self.speed).copied().unwrap_or(1.0))
            },
            position: None,
        }
    }

    fn drain(&mut self) {
        while let Ok(e) = self.events.try_recv() {
            self.view.apply(&e);
        }
    }

    fn redraw(&mut self, force: bool) {
        if force || self.drawn.is_none_or(|d| d.elapsed() >= FRAME) {
            let footer = self.footer(false);
            self.screen.draw(&self.view, &self.backdrop, &footer);
            self.drawn = Some(Instant::now());
        }
    }

    /// Handles a key; false when it asks to quit.
    fn handle(&mut self, k: Key, t: f64) -> bool {
        match k {
            Key::Quit => {
                self.quit.store(errand::session::QUIT, Ordering::Relaxed);
                self.quitting = true;
                return false;
            }
            _ if self.real_robot => {}
            Key::Pause => {
                self.paused = !self.paused;
                self.anchor = (Instant::now(), t);
            }
            Key::Step => {
                self.paused = false;
                self.step = true;
            }
            Key::Faster => {
                self.speed = (self.speed + 1).min(SPEEDS.len() - 1);
                self.anchor = (Instant::now(), t);
            }
            Key::Slower => {
                self.speed = self.speed.saturating_sub(1);
                self.anchor = (Instant::now(), t);
            }
            Key::Seek(_) | Key::Start | Key::End => {}
        }
        true
    }

    /// After each tick: the new events in, the keys, waiting while paused or ahead of the
    /// chosen speed, the screen drawn at most every [`FRAME`].
    pub fn tick(&mut self, p: &Progress) {
        self.drain();
        // Events come when something happens; the clock moves every tick.
        self.view.t = self.view.t.max(p.t);
        if self.quitting {
            // The tree is being halted: no more waiting.
            return;
        }
        if self.step {
            self.step = false;
            self.paused = true;
            self.redraw(true);
        }
        loop {
            if self.quit.load(Ordering::Relaxed) != 0 {
                // A signal (the terminal closed, SIGTERM): the run halts, no more waiting.
                self.quitting = true;
                return;
            }
            let speed = SPEEDS.get(self.speed).copied().unwrap_or(1.0);
            let wait = if self.paused {
                FRAME
            } else if self.real_robot || !speed.is_finite() {
                Duration::ZERO
            } else {
                let due = self.anchor.0 + errand::bt::seconds((p.t - self.anchor.1) / speed);
                due.saturating_duration_since(Instant::now()).min(FRAME)
            };
            self.redraw(false);
            if wait.is_zero() {
                if let Some(k) = key(Duration::ZERO)
                    && !self.handle(k, p.t)
                {
                    return;
                }
                if !self.paused {
                    return;
                }
                continue;
            }
            if let Some(k) = key(wait) {
                if !self.handle(k, p.t) {
                    return;
                }
                self.redraw(true);
            }
        }
    }

    /// The run is over: the last events in, the outcome shown until a key says leave.
    pub fn finish(&mut self, outcome: errand::view::Outcome) {
        self.drain();
        self.view.outcome = Some(outcome);
        if self.quitting {
            // Whoever quit has seen enough: straight to the summary.
            return;
        }
        let footer = self.footer(true);
        // Until `q`, or a signal (SIGHUP when the terminal closes), or ten minutes.
        let shown = Instant::now();
        while self.quit.load(Ordering::Relaxed) == 0 && shown.elapsed() < Duration::from_secs(600) {
            self.screen.draw(&self.view, &self.backdrop, &footer);
            if let Some(Key::Quit) = key(Duration::from_millis(250)) {
                return;
            }
        }
    }
}

/// The server a `serve --live` view shows.
pub struct Served<'a> {
    /// Its missions' trace events and its own `serve`/`queue` events.
    pub events: &'a Receiver<Event>,
    /// The pace its simulated missions keep.
    pub pace: &'a errand::link::server::Pace,
    /// Set to stop it.
    pub stop: &'a std::sync::atomic::AtomicBool,
    /// Set with `stop` when the view stops it.
    pub quit: &'a std::sync::atomic::AtomicBool,
    /// It runs a real robot: no pausing.
    pub real_robot: bool,
    /// What the title calls it.
    pub mode: String,
}

/// `serve --live`: the server's missions, request port and queue on the screen until the server
/// ends (`q`, a signal, or the server's own failure). `q` sets `stop`, as SIGTERM does: the
/// running mission is halted, the robot stopped, the request journaled as interrupted. A
/// real robot keeps real time: only `q` works.
pub fn serve(
    mut screen: Screen,
    backdrop: Backdrop,
    server: Served<'_>,
    ended: impl Fn() -> bool,
) -> Option<errand::view::Serving> {
    let Served {
        events,
        pace,
        stop,
        quit,
        real_robot,
        mode,
    } = server;
    let mut view = View::new();
    let (_, speed) = pace.get();
    let mut speed = speed_index(speed);
    let mut drawn: Option<Instant> = None;
    loop {
        let mut changed = false;
        while let Ok(e) = events.try_recv() {
            view.apply(&e);
            changed = true;
        }
        if ended() {
            // What the server said as it stopped.
            while let Ok(e) = events.try_recv() {
                view.apply(&e);
            }
            return view.serving;
        }
        // Events come when something happens; the clock moves every tick.
        if !view.rows.is_empty() && view.outcome.is_none() {
            view.t = view.t.max(pace.now());
        }
        let (paused, _) = pace.get();
        let stopping = stop.load(Ordering::Relaxed);
        let footer = Footer {
            mode: mode.clone(),
            keys: if stopping {
                "stopping: the running mission is halted, the robot stopped".into()
            } else if real_robot {
                "q stop the robot and the server".into()
            } else {
                "space pause/resume · s step one tick · +/- speed · q stop the server (halts the mission, stops the robot)".into()
            },
            pace: if real_robot {
                "real time".into()
            } else {
                pace_text(paused, SPEEDS.get(speed).copied().unwrap_or(1.0))
            },
            position: None,
        };
        let since = drawn.map_or(Duration::MAX, |d| d.elapsed());
        if changed && since >= FRAME || since >= FRAME * 10 {
            screen.draw(&view, &backdrop, &footer);
            drawn = Some(Instant::now());
        }
        let Some(k) = key(FRAME) else { continue };
        match k {
            Key::Quit => {
                quit.store(true, Ordering::Relaxed);
                stop.store(true, Ordering::Relaxed);
            }
            _ if real_robot || stopping => {}
            Key::Pause => pace.toggle_pause(),
            Key::Step => pace.step(),
            Key::Faster | Key::Slower => {
                speed = if k == Key::Faster {
                    (speed + 1).min(SPEEDS.len() - 1)
                } else {
                    speed.saturating_sub(1)
                };
                pace.set_speed(SPEEDS.get(speed).copied().unwrap_or(1.0));
            }
            Key::Seek(_) | Key::Start | Key::End => {}
        }
        // Drawn again at once with what the key changed.
        drawn = None;
    }
}
