//! A study's pictures: where the runs drove (a heat map over the ward with its locations
//! named), the mission-time distribution, the causes of failure, and the success rate against
//! each fault's magnitude. PNG, drawn with `image` and `render::text`.
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices come from loops bounded by the canvas's own width and height"
)]

use image::{Rgb, RgbImage};

use super::Study;
use super::stats::Effect;
use crate::render::{text, text_width};
use crate::world::Ward;

const INK: Rgb<u8> = Rgb([30, 30, 30]);
const GRID: Rgb<u8> = Rgb([225, 225, 225]);
const PAPER: Rgb<u8> = Rgb([255, 255, 255]);
const BAR: Rgb<u8> = Rgb([70, 110, 190]);
const FAIL: Rgb<u8> = Rgb([200, 60, 50]);
const OK: Rgb<u8> = Rgb([40, 150, 80]);

/// The heat colour of `f` in [0, 1]: pale yellow through orange to dark red.
fn heat_colour(f: f64) -> Rgb<u8> {
    let f = f.clamp(0.0, 1.0);
    let stops = [
        (0.0, [255.0, 240.0, 150.0]),
        (0.5, [245.0, 130.0, 30.0]),
        (1.0, [140.0, 0.0, 30.0]),
    ];
    let (a, b) = if f < 0.5 {
        (stops[0], stops[1])
    } else {
        (stops[1], stops[2])
    };
    let t = (f - a.0) / (b.0 - a.0);
    let c = |i: usize| (a.1[i] + (b.1[i] - a.1[i]) * t).round() as u8;
    Rgb([c(0), c(1), c(2)])
}

/// Every run's true trajectory over the map, as time spent per cell (logarithmic colour), with
/// the ward's locations marked and named.
pub fn heat_map(ward: &Ward, study: &Study) -> RgbImage {
    let map = &ward.map;
    let mut img = crate::render::map_picture(map, &ward.passable);
    let k = crate::render::scale_for(map.width, map.height);
    let most = study
        .heat
        .cells
        .iter()
        .map(|c| c[1])
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    for c in &study.heat.cells {
        let (cell, n) = (c[0], c[1]);
        let (col, row) = (
            (cell % u64::from(map.width)) as u32,
            (cell / u64::from(map.width)) as u32,
        );
        let colour = heat_colour((n as f64).ln_1p() / most.ln_1p());
        for y in row * k..(row + 1) * k {
            for x in col * k..(col + 1) * k {
                if x < img.width() && y < img.height() {
                    img.put_pixel(x, y, colour);
                }
            }
        }
    }
    let i = &study.inputs;
    let mut caption = crate::render::Caption::new(
        format!(
            "{}: where {} runs drove (time per cell, log scale)",
            i.mission, study.stats.runs
        ),
        ward,
    );
    caption.lines.push(format!(
        "{} of {} runs succeeded; seeds from {}",
        study.stats.successes, study.stats.runs, i.seed
    ));
    caption.legend = vec![
        (heat_colour(0.05), "driven through briefly".into()),
        (heat_colour(0.5), "longer".into()),
        (heat_colour(1.0), "most time".into()),
    ];
    crate::render::explain(&img, map, &caption)
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, c);
    }
}

fn fill_rect(img: &mut RgbImage, x: i64, y: i64, w: i64, h: i64, c: Rgb<u8>) {
    for yy in y..y + h {
        for xx in x..x + w {
            put(img, xx, yy, c);
        }
    }
}

/// `v` as a label on an axis whose ticks are `step` apart: as many decimals as tell the ticks
/// apart.
fn tick_at(v: f64, step: f64) -> String {
    if step >= 1.0 || !step.is_finite() || step <= 0.0 {
        return tick_label(v);
    }
    let decimals = (-step.log10()).ceil().clamp(0.0, 6.0) as usize;
    format!("{v:.decimals$}")
}

/// A number as an axis label: `1.2k`, `350`, `0.25`.
fn tick_label(v: f64) -> String {
    if v.abs() >= 10_000.0 {
        format!("{:.0}k", v / 1000.0)
    } else if v.abs() >= 100.0 || v == v.round() {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}

/// Axes: a frame from (x0, y0) to (x1, y1) with horizontal grid lines at `ys` (value, pixel).
fn frame(img: &mut RgbImage, (x0, y0, x1, y1): (i64, i64, i64, i64), ys: &[(String, i64)]) {
    for (label, y) in ys {
        fill_rect(img, x0, *y, x1 - x0, 1, GRID);
        text(img, x0 - text_width(label, 1) - 6, y - 4, label, INK, 1);
    }
    fill_rect(img, x0, y1, x1 - x0, 1, INK);
    fill_rect(img, x0, y0, 1, y1 - y0, INK);
}

/// The distribution of mission time: a histogram of successes and failures stacked, with the
/// median and p95 marked.
pub fn time_histogram(study: &Study) -> RgbImage {
    let (w, h) = (900i64, 480i64);
    let mut img = RgbImage::from_pixel(w as u32, h as u32, PAPER);
    let (x0, y0, x1, y1) = (80i64, 60i64, w - 30, h - 70);
    let times: Vec<(f64, bool)> = study.runs.iter().map(|r| (r.sim_time_s, r.ok)).collect();
    let lo = times.iter().map(|t| t.0).fold(f64::INFINITY, f64::min);
    let hi = times.iter().map(|t| t.0).fold(f64::NEG_INFINITY, f64::max);
    let bins = 30usize;
    let (lo, hi) = if times.is_empty() {
        (0.0, 1.0)
    } else if hi > lo {
        (lo, hi)
    } else {
        (lo - 1.0, hi + 1.0)
    };
    let mut ok = vec![0u64; bins];
    let mut bad = vec![0u64; bins];
    for (t, good) in &times {
        let i = (((t - lo) / (hi - lo)) * bins as f64).floor() as usize;
        let i = i.min(bins - 1);
        if *good {
            ok[i] += 1;
        } else {
            bad[i] += 1;
        }
    }
    let most = (0..bins).map(|i| ok[i] + bad[i]).max().unwrap_or(1).max(1);
    let step = nice_step(most as f64 / 5.0).max(1.0);
    let ys: Vec<(String, i64)> = (0..=((most as f64 / step).ceil() as i64))
        .map(|j| {
            let v = j as f64 * step;
            (
                tick_label(v),
                y1 - ((v / (most as f64).max(step)) * (y1 - y0) as f64) as i64,
            )
        })
        .filter(|(_, y)| *y >= y0)
        .collect();
    frame(&mut img, (x0, y0, x1, y1), &ys);
    let bw = (x1 - x0) as f64 / bins as f64;
    let scale = |n: u64| (n as f64 / (most as f64).max(step) * (y1 - y0) as f64) as i64;
    for i in 0..bins {
        let bx = x0 + (i as f64 * bw) as i64 + 1;
        let wpx = (bw as i64 - 2).max(1);
        let (hok, hbad) = (scale(ok[i]), scale(bad[i]));
        fill_rect(&mut img, bx, y1 - hok, wpx, hok, OK);
        fill_rect(&mut img, bx, y1 - hok - hbad, wpx, hbad, FAIL);
    }
    let s = &study.stats.mission_time_s;
    let step = (hi - lo) / 5.0;
    for (k, (name, v)) in [("median", s.median), ("p95", s.p95)]
        .into_iter()
        .enumerate()
    {
        let x = x0 + (((v - lo) / (hi - lo)) * (x1 - x0) as f64) as i64;
        for y in (y0..y1).step_by(4) {
            fill_rect(&mut img, x, y, 1, 2, INK);
        }
        let label = format!("{name} {} s", tick_at(v, step / 10.0));
        // Beside its line, inside the picture; the two labels on two rows.
        let lw = text_width(&label, 1);
        let lx = if x + 3 + lw > w - 4 {
            x - 3 - lw
        } else {
            x + 3
        };
        text(&mut img, lx, y0 - 24 + 12 * k as i64, &label, INK, 1);
    }
    for j in 0..=5 {
        let v = lo + (hi - lo) * f64::from(j) / 5.0;
        let x = x0 + ((x1 - x0) as f64 * f64::from(j) / 5.0) as i64;
        fill_rect(&mut img, x, y1, 1, 5, INK);
        let l = tick_at(v, step);
        text(&mut img, x - text_width(&l, 1) / 2, y1 + 10, &l, INK, 1);
    }
    text(&mut img, x0, h - 30, "mission time, s", INK, 2);
    let title = format!(
        "{}: mission time of {} runs",
        study.inputs.mission, study.stats.runs
    );
    text(&mut img, 16, 12, &title, INK, 2);
    let key = text(&mut img, x1 - 260, h - 28, "succeeded ", INK, 1);
    fill_rect(&mut img, key, h - 30, 12, 12, OK);
    let key = text(&mut img, key + 20, h - 28, "failed ", INK, 1);
    fill_rect(&mut img, key, h - 30, 12, 12, FAIL);
    img
}

/// A round step for axis ticks near `raw`: 1, 2 or 5 times a power of ten.
fn nice_step(raw: f64) -> f64 {
    if raw <= 0.0 || !raw.is_finite() {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    let f = raw / p;
    p * if f <= 1.0 {
        1.0
    } else if f <= 2.0 {
        2.0
    } else if f <= 5.0 {
        5.0
    } else {
        10.0
    }
}

/// The causes of failure as horizontal bars, the most frequent first (at most 12), each with
/// its count, its node and its reason.
pub fn failure_bars(study: &Study) -> RgbImage {
    let shown: Vec<_> = study.stats.failures.iter().take(12).collect();
    let row = 44i64;
    let w = 1100i64;
    let h = 90 + row * shown.len().max(1) as i64;
    let mut img = RgbImage::from_pixel(w as u32, h as u32, PAPER);
    let failed = study.stats.runs - study.stats.successes;
    let title = format!(
        "{}: why {failed} of {} runs failed",
        study.inputs.mission, study.stats.runs
    );
    text(&mut img, 16, 16, &title, INK, 2);
    if shown.is_empty() {
        text(&mut img, 16, 60, "no run failed", INK, 2);
        return img;
    }
    let most = shown.iter().map(|f| f.count).max().unwrap_or(1).max(1) as f64;
    let (x0, x1) = (70i64, w - 20);
    for (i, f) in shown.iter().enumerate() {
        let y = 56 + row * i as i64;
        let n = format!("{}", f.count);
        text(&mut img, x0 - text_width(&n, 2) - 8, y, &n, INK, 2);
        let len = ((f.count as f64 / most) * (x1 - x0) as f64 * 0.35).max(2.0) as i64;
        fill_rect(&mut img, x0, y, len, 16, FAIL);
        let reason = clip(&f.reason, ((x1 - x0 - len - 10) / 8).max(8) as usize);
        text(&mut img, x0 + len + 8, y + 4, &reason, INK, 1);
        let node = clip(&f.node, ((x1 - x0) / 8) as usize);
        text(&mut img, x0, y + 22, &node, Rgb([110, 110, 110]), 1);
    }
    img
}

fn clip(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        let mut t: String = s.chars().take(n.saturating_sub(3)).collect();
        t.push_str("...");
        t
    }
}

/// The success rate against each fault's magnitude: one panel a fault, a bar a slice of its
/// drawn range, with the runs in each slice.
pub fn fault_effects(study: &Study) -> RgbImage {
    let effects: Vec<&Effect> = study.stats.by_fault.iter().collect();
    let cols = 3i64;
    let (pw, ph) = (360i64, 230i64);
    let rows = ((effects.len() as i64) + cols - 1) / cols;
    let (w, h) = (cols * pw + 20, 60 + rows.max(1) * ph);
    let mut img = RgbImage::from_pixel(w as u32, h as u32, PAPER);
    let title = format!(
        "{}: success rate against each fault's magnitude",
        study.inputs.mission
    );
    text(&mut img, 16, 16, &title, INK, 2);
    if effects.is_empty() {
        text(
            &mut img,
            16,
            60,
            "no faults were drawn (no --faults profile)",
            INK,
            2,
        );
        return img;
    }
    for (i, e) in effects.iter().enumerate() {
        let (cx, cy) = (10 + (i as i64 % cols) * pw, 50 + (i as i64 / cols) * ph);
        let (x0, y0, x1, y1) = (cx + 50, cy + 44, cx + pw - 20, cy + ph - 40);
        text(&mut img, cx + 10, cy + 4, &e.fault, INK, 2);
        let ys: Vec<(String, i64)> = [0.0, 0.5, 1.0]
            .iter()
            .map(|v| {
                (
                    format!("{:.0}%", v * 100.0),
                    y1 - (v * (y1 - y0) as f64) as i64,
                )
            })
            .collect();
        frame(&mut img, (x0, y0, x1, y1), &ys);
        let n = e.bins.len().max(1) as i64;
        let bw = (x1 - x0) / n;
        for (j, b) in e.bins.iter().enumerate() {
            let bx = x0 + j as i64 * bw + 3;
            if b.runs > 0 {
                let rate = b.successes as f64 / b.runs as f64;
                let hh = (rate * (y1 - y0) as f64) as i64;
                fill_rect(&mut img, bx, y1 - hh, bw - 6, hh, BAR);
            }
            let runs = format!("n={}", b.runs);
            text(&mut img, bx, y0 - 10, &runs, Rgb([110, 110, 110]), 1);
            let label = if e.fault == "blocked_corridor" || e.fault == "person_crossing" {
                if j == 0 { "no" } else { "yes" }.to_string()
            } else {
                tick_at((b.low + b.high) / 2.0, b.high - b.low)
            };
            text(
                &mut img,
                bx + (bw - 6) / 2 - text_width(&label, 1) / 2,
                y1 + 8,
                &label,
                INK,
                1,
            );
        }
    }
    img
}

/// The values the mission reports (`report:`): a panel a value, a bar for each value the runs
/// gave with how many gave it, and the median and 5th–95th percentiles of a number. `None`
/// when the mission reports nothing.
pub fn reported(study: &Study) -> Option<RgbImage> {
    let metrics = &study.stats.report;
    if metrics.is_empty() {
        return None;
    }
    let row = 22i64;
    let heights: Vec<i64> = metrics
        .iter()
        .map(|m| 64 + row * m.distribution.len().max(1) as i64)
        .collect();
    let w = 900i64;
    let h = 56 + heights.iter().sum::<i64>();
    let mut img = RgbImage::from_pixel(w as u32, h as u32, PAPER);
    let title = format!(
        "{}: what the runs reported ({} runs)",
        study.inputs.mission, study.stats.runs
    );
    text(&mut img, 16, 16, &title, INK, 2);
    let mut y = 56i64;
    for (m, ph) in metrics.iter().zip(&heights) {
        let spread = m.summary.as_ref().map_or(String::new(), |s| {
            format!(
                ": median {}, p5 {}, p95 {}",
                tick_label(s.median),
                tick_label(s.p5),
                tick_label(s.p95)
            )
        });
        text(
            &mut img,
            16,
            y,
            &clip(&format!("{}{spread}", m.name), 100),
            INK,
            2,
        );
        let most = m.distribution.iter().map(|d| d.1).max().unwrap_or(1).max(1) as f64;
        let (x0, x1) = (200i64, w - 90);
        for (i, (v, n)) in m.distribution.iter().enumerate() {
            let yy = y + 30 + row * i as i64;
            let label = clip(v, 22);
            text(
                &mut img,
                x0 - text_width(&label, 1) - 10,
                yy + 4,
                &label,
                INK,
                1,
            );
            let len = ((*n as f64 / most) * (x1 - x0) as f64).max(2.0) as i64;
            fill_rect(&mut img, x0, yy, len, 14, BAR);
            text(&mut img, x0 + len + 6, yy + 4, &n.to_string(), INK, 1);
        }
        y += ph;
    }
    Some(img)
}
