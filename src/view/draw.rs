//! The view drawn with ratatui: a title line; the tree (each node's status and the time in
//! it) over the blackboard on the left; the map on the right (walls, locations by name, the
//! planned path, both trajectories, the robot's estimated and true pose, sonar rays, marked and
//! scenario obstacles); the last identify result and the log below it; a footer with the keys.

use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Circle, Context, Line as Segment, Points, Rectangle};
use ratatui::widgets::{Block, Paragraph, Wrap};

use super::{Backdrop, View};
use crate::robot::truth::Shape;

/// What the footer says: the mode, the keys, the speed.
#[derive(Debug, Clone)]
pub struct Footer {
    /// `dry run`, `robot` or `replay`.
    pub mode: String,
    /// The keys that work here, as shown.
    pub keys: String,
    /// Paused, or the speed (`×1`, `×10`, `as fast as it goes`).
    pub pace: String,
    /// A replay's position: (now, end) in mission seconds.
    pub position: Option<(f64, f64)>,
}

/// Draws `view` over the whole frame.
pub fn draw(frame: &mut Frame<'_>, view: &View, backdrop: &Backdrop, footer: &Footer) {
    let [title, body, foot] = Layout::vertical([
        Constraint::Length(1),
        Constraint::Fill(1),
        Constraint::Length(1),
    ])
    .areas(frame.area());
    frame.render_widget(Paragraph::new(title_line(view, footer)), title);
    let [left, right] =
        Layout::horizontal([Constraint::Percentage(38), Constraint::Fill(1)]).areas(body);
    // A server's requests take the lower part of the left column.
    let (left, requests) = match &view.serving {
        Some(_) => {
            let [l, r] = Layout::vertical([Constraint::Fill(3), Constraint::Fill(2)]).areas(left);
            (l, Some(r))
        }
        None => (left, None),
    };
    // At most a third of the column; on a terminal of a few rows, what fits (clamp's bounds
    // would cross under 6 rows).
    let board_h = (view.blackboard.len() as u16)
        .saturating_add(2)
        .max(3)
        .min(left.height / 3 + 1);
    let [tree, board] =
        Layout::vertical([Constraint::Fill(1), Constraint::Length(board_h)]).areas(left);
    draw_tree(frame, view, tree);
    draw_board(frame, view, board);
    if let (Some(area), Some(serving)) = (requests, &view.serving) {
        draw_requests(frame, serving, area);
    }
    let [map, below] =
        Layout::vertical([Constraint::Percentage(62), Constraint::Fill(1)]).areas(right);
    draw_map(frame, view, backdrop, map);
    let [seen, log] =
        Layout::horizontal([Constraint::Percentage(45), Constraint::Fill(1)]).areas(below);
    draw_identify(frame, view, seen);
    draw_log(frame, view, log);
    frame.render_widget(
        Paragraph::new(Line::from(vec![
            Span::styled(
                format!(" {} ", footer.pace),
                Style::new().add_modifier(Modifier::REVERSED),
            ),
            Span::raw(format!(" {}", footer.keys)),
        ])),
        foot,
    );
}

fn title_line(view: &View, footer: &Footer) -> Line<'static> {
    let state = match &view.outcome {
        None if view.serving.is_some() && view.rows.is_empty() => {
            Span::styled("waiting for requests", Style::new().fg(Color::Gray))
        }
        // Paused (the footer's pace says so): the title says it too, not "running".
        None if footer.pace == "PAUSED" => Span::styled(
            "PAUSED",
            Style::new().fg(Color::Yellow).add_modifier(Modifier::BOLD),
        ),
        None => Span::styled("running", Style::new().fg(Color::Yellow)),
        Some(o) if o.status == "success" => Span::styled(
            "SUCCESS",
            Style::new().fg(Color::Green).add_modifier(Modifier::BOLD),
        ),
        Some(o) => Span::styled(
            match (&o.failure, &o.because) {
                (_, Some(chain)) => format!("FAILED because: {chain}"),
                (Some((path, reason)), None) => format!("FAILED at {path}: {reason}"),
                (None, None) => "FAILED".to_string(),
            },
            Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
        ),
    };
    let at = match footer.position {
        Some((now, end)) => format!("t {now:.2} / {end:.2} s"),
        None => format!("t {:.2} s", view.t),
    };
    Line::from(vec![
        Span::styled(
            format!(" errand · {} ", footer.mode),
            Style::new().add_modifier(Modifier::BOLD),
        ),
        Span::raw(format!("{} · {at} · ", view.mission)),
        state,
    ])
}

fn colour_of(status: &str) -> Color {
    match status {
        "running" => Color::Yellow,
        "success" => Color::Green,
        "failure" => Color::Red,
        "skipped" => Color::Blue,
        _ => Color::DarkGray,
    }
}

fn glyph(status: &str) -> &'static str {
    match status {
        "running" => "▶",
        "success" => "✔",
        "failure" => "✘",
        "skipped" => "↷",
        _ => "·",
    }
}

fn draw_tree(frame: &mut Frame<'_>, view: &View, area: Rect) {
    let inner = area.height.saturating_sub(2) as usize;
    // Keep the deepest running node in sight.
    let first = view
        .running_row()
        .map_or(0, |r| r.saturating_sub(inner / 2))
        .min(view.rows.len().saturating_sub(inner));
    let lines: Vec<Line<'_>> = view
        .rows
        .iter()
        .skip(first)
        .take(inner)
        .map(|r| {
            // Running: how long it has run; done: when it ended.
            let time = match r.status.as_str() {
                "idle" => String::new(),
                "running" => format!(" {:.1} s", (view.t - r.since).max(0.0)),
                _ => format!(" @{:.1}", r.since),
            };
            Line::from(vec![
                Span::raw("  ".repeat(r.depth.min(12))),
                Span::styled(
                    format!("{} {}", glyph(&r.status), r.label),
                    Style::new().fg(colour_of(&r.status)),
                ),
                Span::styled(time, Style::new().fg(Color::Gray)),
            ])
        })
        .collect();
    frame.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(" Tree ")),
        area,
    );
}

fn draw_board(frame: &mut Frame<'_>, view: &View, area: Rect) {
    let lines: Vec<Line<'_>> = view
        .blackboard
        .iter()
        .map(|(k, v)| {
            Line::from(vec![
                Span::styled(format!("{k} = "), Style::new().fg(Color::Cyan)),
                Span::raw(v.clone()),
            ])
        })
        .collect();
    frame.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(" Blackboard ")),
        area,
    );
}

/// A server's request port: the queue in the title, the request running, why requests wait,
/// then the lines heard
/// (`<`) and said (`>`), newest at the bottom.
fn draw_requests(frame: &mut Frame<'_>, serving: &super::Serving, area: Rect) {
    let title = format!(
        " Requests · {} waiting · {} done · {} failed ",
        serving.waiting, serving.done, serving.failed,
    );
    let mut lines: Vec<Line<'_>> = vec![match &serving.running {
        Some(r) => Line::styled(format!("running {r}"), Style::new().fg(Color::Yellow)),
        None => Line::styled("idle", Style::new().fg(Color::Gray)),
    }];
    if let Some(why) = &serving.blocked {
        lines.push(Line::styled(
            format!("waiting: {why}"),
            Style::new().fg(Color::Red),
        ));
    }
    let room = (area.height.saturating_sub(2) as usize).saturating_sub(lines.len());
    lines.extend(
        serving
            .lines
            .iter()
            .skip(serving.lines.len().saturating_sub(room))
            .map(|(clock, dir, text)| {
                let colour = if *dir == '<' {
                    Color::Cyan
                } else if text.starts_with("FAILED") || text.starts_with("ERR") {
                    Color::Red
                } else if text.starts_with("DONE") {
                    Color::Green
                } else {
                    Color::Reset
                };
                Line::from(vec![
                    Span::styled(format!("{clock} {dir} "), Style::new().fg(Color::Gray)),
                    Span::styled(text.clone(), Style::new().fg(colour)),
                ])
            }),
    );
    frame.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(title)),
        area,
    );
}

/// Bounds that keep metres square on the terminal: a braille dot is half a cell wide and a
/// quarter of a cell high, and a cell about twice as high as wide.
fn square_bounds(b: ([f64; 2], [f64; 2]), area: Rect) -> ([f64; 2], [f64; 2]) {
    let (w, h) = (
        f64::from(area.width.saturating_sub(2).max(1)),
        f64::from(area.height.saturating_sub(2).max(1)),
    );
    // Metres per cell column if the map's width fills the panel, and if its height does (a
    // cell is ~2 columns high).
    let (mw, mh) = (b.0[1] - b.0[0], b.1[1] - b.1[0]);
    let per_col = (mw / w).max(mh / (2.0 * h)).max(1e-9);
    let (cx, cy) = ((b.0[0] + b.0[1]) / 2.0, (b.1[0] + b.1[1]) / 2.0);
    let (hw, hh) = (per_col * w / 2.0, per_col * 2.0 * h / 2.0);
    ([cx - hw, cx + hw], [cy - hh, cy + hh])
}

fn draw_map(frame: &mut Frame<'_>, view: &View, backdrop: &Backdrop, area: Rect) {
    let (xb, yb) = square_bounds(backdrop.bounds, area);
    let canvas = Canvas::default()
        .block(Block::bordered().title(Line::from(vec![
            Span::raw(" Map  "),
            Span::styled("est ", Style::new().fg(Color::Yellow)),
            Span::styled("true ", Style::new().fg(Color::LightBlue)),
            Span::styled("plan ", Style::new().fg(Color::Magenta)),
            Span::styled("sonar ", Style::new().fg(Color::Cyan)),
            Span::styled("marked ", Style::new().fg(Color::LightRed)),
        ])))
        .marker(Marker::Braille)
        .x_bounds(xb)
        .y_bounds(yb)
        .paint(|ctx| paint_map(ctx, view, backdrop));
    frame.render_widget(canvas, area);
}

fn paint_map(ctx: &mut Context<'_>, view: &View, backdrop: &Backdrop) {
    ctx.draw(&Points {
        coords: &backdrop.walls,
        color: Color::Gray,
    });
    for o in &view.obstacles {
        match *o {
            Shape::Circle { x, y, r } => ctx.draw(&Circle {
                x,
                y,
                radius: r,
                color: Color::Rgb(200, 140, 60),
            }),
            Shape::Rect { x0, y0, x1, y1 } => ctx.draw(&Rectangle {
                x: x0.min(x1),
                y: y0.min(y1),
                width: (x1 - x0).abs(),
                height: (y1 - y0).abs(),
                color: Color::Rgb(200, 140, 60),
            }),
        }
    }
    ctx.layer();
    for w in view.plan.windows(2) {
        if let [a, b] = w {
            ctx.draw(&Segment {
                x1: a.0,
                y1: a.1,
                x2: b.0,
                y2: b.1,
                color: Color::Magenta,
            });
        }
    }
    ctx.draw(&Points {
        coords: &view.true_trail,
        color: Color::LightBlue,
    });
    ctx.draw(&Points {
        coords: &view.estimate_trail,
        color: Color::Yellow,
    });
    ctx.draw(&Points {
        coords: &view.hits,
        color: Color::LightRed,
    });
    ctx.layer();
    if let Some(p) = view.estimate {
        for (angle, range) in view.sonar_angles.iter().zip(&view.sonar) {
            let Some(r) = range else { continue };
            let a = p[2] + angle;
            ctx.draw(&Segment {
                x1: p[0],
                y1: p[1],
                x2: p[0] + r * a.cos(),
                y2: p[1] + r * a.sin(),
                color: Color::Cyan,
            });
        }
    }
    for (pose, colour) in [
        (view.truth, Color::LightBlue),
        (view.estimate, Color::Yellow),
    ] {
        let Some(p) = pose else { continue };
        ctx.draw(&Circle {
            x: p[0],
            y: p[1],
            radius: view.radius_m,
            color: colour,
        });
        ctx.draw(&Segment {
            x1: p[0],
            y1: p[1],
            x2: p[0] + view.radius_m * 1.6 * p[2].cos(),
            y2: p[1] + view.radius_m * 1.6 * p[2].sin(),
            color: colour,
        });
    }
    for (name, x, y) in &backdrop.locations {
        ctx.print(
            *x,
            *y,
            Span::styled(format!("•{name}"), Style::new().fg(Color::Green)),
        );
    }
}

fn draw_identify(frame: &mut Frame<'_>, view: &View, area: Rect) {
    let mut lines: Vec<Line<'_>> = Vec::new();
    if let Some(d) = &view.identify {
        let list = |k: &str| {
            d.get(k)
                .and_then(|v| v.as_array())
                .cloned()
                .unwrap_or_default()
        };
        let seen: Vec<String> = list("instruments")
            .iter()
            .filter_map(|i| i.get("instance")?.as_str().map(str::to_string))
            .collect();
        lines.push(Line::from(vec![
            Span::styled("seen ", Style::new().fg(Color::Cyan)),
            Span::raw(if seen.is_empty() {
                "nothing".to_string()
            } else {
                seen.join(", ")
            }),
        ]));
        let on: Vec<String> = list("on")
            .iter()
            .filter_map(|p| {
                Some(format!(
                    "{} on {}",
                    p.get(0)?.as_str()?,
                    p.get(1)?.as_str()?
                ))
            })
            .collect();
        if !on.is_empty() {
            lines.push(Line::from(vec![
                Span::styled("lying ", Style::new().fg(Color::Cyan)),
                Span::raw(on.join(", ")),
            ]));
        }
        for c in list("cycles") {
            if let Some(c) = c.as_str() {
                lines.push(Line::from(format!("cycle {c}")));
            }
        }
        if d.get("unexplained_px")
            .and_then(|v| v.as_u64())
            .unwrap_or(0)
            > 0
        {
            lines.push(Line::from("part of the pile carries no readable code"));
        }
        match d.get("pick") {
            Some(p) if !p.is_null() => {
                let num = |k: &str| p.get(k).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
                lines.push(Line::from(vec![
                    Span::styled("pick ", Style::new().fg(Color::Green)),
                    Span::raw(format!(
                        "{} at pixel ({:.0}, {:.0}) = {:.3} m ahead, {:.3} m left",
                        p.get("instance").and_then(|v| v.as_str()).unwrap_or("?"),
                        num("u"),
                        num("v"),
                        num("x"),
                        num("y")
                    )),
                ]));
            }
            _ => lines.push(Line::from(Span::styled(
                "no pick",
                Style::new().fg(Color::Red),
            ))),
        }
    } else {
        lines.push(Line::from(Span::styled(
            "no picture taken yet",
            Style::new().fg(Color::DarkGray),
        )));
    }
    frame.render_widget(
        Paragraph::new(lines)
            .wrap(Wrap { trim: true })
            .block(Block::bordered().title(" Identify ")),
        area,
    );
}

fn draw_log(frame: &mut Frame<'_>, view: &View, area: Rect) {
    let inner = area.height.saturating_sub(2) as usize;
    let lines: Vec<Line<'_>> = view
        .log
        .iter()
        .skip(view.log.len().saturating_sub(inner))
        .map(|(t, _, text)| {
            Line::from(vec![
                Span::styled(format!("{t:>7.1} "), Style::new().fg(Color::Gray)),
                Span::raw(text.clone()),
            ])
        })
        .collect();
    frame.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(" Log ")),
        area,
    );
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, reason = "tests")]
    use super::*;

    /// #33 (8): a terminal under 8 rows panicked the live view (`clamp` with its bounds
    /// crossed), in `run --live`, `trace replay` and `serve --live`.
    #[test]
    fn the_view_draws_on_terminals_of_any_size() {
        let ward = crate::world::Ward::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("locations.yaml"),
        )
        .unwrap();
        let backdrop = Backdrop::of(&ward);
        let mut view = View::new();
        view.blackboard
            .push(("item".into(), "scissors-mayo".into()));
        let footer = Footer {
            mode: "dry run".into(),
            keys: "space pause".into(),
            pace: "×1".into(),
            position: None,
        };
        for (w, h) in [
            (80, 1),
            (80, 2),
            (80, 3),
            (80, 5),
            (80, 7),
            (1, 30),
            (0, 0),
            (200, 60),
        ] {
            let mut t = ratatui::Terminal::new(ratatui::backend::TestBackend::new(w, h)).unwrap();
            t.draw(|f| draw(f, &view, &backdrop, &footer)).unwrap();
        }
    }
}
