//! `errand identify --eval DIR`: the pipeline measured against generated scenes' ground truth.
#![allow(
    clippy::indexing_slicing,
    reason = "pixel indices come from loops bounded by the picture's own width and height, and every table is sized from them; `fuzz/` drives arbitrary pictures through this code (the `barcodes` and `identify` targets)"
)]

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use super::identify::{self, Identification, Options};
use super::library::Library;
use super::scene::Truth;
use crate::geom::angle_diff;

/// One scene's image and truth.
pub struct Case {
    /// The picture's path.
    pub image: PathBuf,
    /// Its ground truth.
    pub truth: Truth,
}

/// The scenes (`*.json` with their `image`) in a directory, sorted by name.
pub fn cases(dir: &Path) -> Result<Vec<Case>, String> {
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| format!("cannot read {}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    names.sort();
    let mut out = Vec::new();
    for p in names {
        let text = crate::diag::read_text(&p, &p.display().to_string(), "eval::read", "the scene")
            .map_err(|d| d.message)?;
        let text = text.text();
        let doc: serde_json::Value =
            serde_json::from_str(text).map_err(|e| format!("{}: {e}", p.display()))?;
        let image = doc
            .get("image")
            .and_then(|v| v.as_str())
            .ok_or_else(|| format!("{}: no `image`", p.display()))?;
        let truth: Truth = serde_json::from_value(doc.get("truth").cloned().unwrap_or_default())
            .map_err(|e| format!("{}: `truth`: {e}", p.display()))?;
        out.push(Case {
            image: dir.join(image),
            truth,
        });
    }
    if out.is_empty() {
        return Err(format!("no scenes (*.json) in {}", dir.display()));
    }
    Ok(out)
}

/// The figures over a set of scenes.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Report {
    /// Scenes evaluated.
    pub scenes: usize,
    /// Instruments in them.
    pub instruments: usize,
    /// Codes nothing covers.
    pub visible_codes: usize,
    /// Of those, read.
    pub visible_codes_read: usize,
    /// Codes read in all (some partly covered ones too).
    pub codes_read: usize,
    /// Codes read where no code is, or with the wrong text.
    pub false_codes: usize,
    /// Barcode recall of visible codes.
    pub barcode_recall: f64,
    /// Median pose error: centre, pixels.
    pub pose_error_px_median: f64,
    /// 90th percentile pose error, pixels.
    pub pose_error_px_p90: f64,
    /// Median angle error, degrees.
    pub angle_error_deg_median: f64,
    /// 90th percentile angle error, degrees.
    pub angle_error_deg_p90: f64,
    /// Overlapping pairs where both instruments were found.
    pub pairs: usize,
    /// Of those, decided the right way round.
    pub pairs_correct: usize,
    /// Pairwise occlusion accuracy.
    pub occlusion_accuracy: f64,
    /// Scenes where an instrument was chosen.
    pub picks: usize,
    /// Of those, the instrument truly has nothing on it.
    pub picks_correct: usize,
    /// Top-pick correctness.
    pub top_pick_correctness: f64,
    /// Scenes with an occlusion cycle, and of those, where a cycle was reported.
    pub cycle_scenes: usize,
    /// Scenes with a cycle where errand reported one.
    pub cycles_reported: usize,
    /// Median time per image, whole pipeline (decoded picture in, choice out), ms.
    pub time_ms_median: f64,
    /// 90th percentile time per image, ms.
    pub time_ms_p90: f64,
    /// Median time reading codes, ms.
    pub codes_ms_median: f64,
    /// Instruments whose code could not be read but which show (at least 2000 pixels): what
    /// identify by shape is for.
    pub codeless_visible: usize,
    /// Instruments identified by shape, and of those, where the same instrument truly lies
    /// (centre within 30 px, any side) and where it does not (a wrong name).
    pub by_shape: usize,
    /// See `by_shape`.
    pub by_shape_right: usize,
    /// See `by_shape`.
    pub by_shape_wrong: usize,
    /// Each instrument identified by shape: its confidence, and whether it was right.
    pub by_shape_confidence: Vec<(f64, bool)>,
    /// Scenes where the chosen instrument lay under another (file names), for looking at.
    pub wrong_picks: Vec<String>,
    /// Pairs decided the wrong way round or not at all: scene, the true upper and lower ids,
    /// their overlap in pixels (0: not decided).
    pub wrong_pairs: Vec<(String, String, String, usize)>,
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Matches found instruments to true ones: same instrument and side, nearest centre within
/// 30 px. `m[t]` is the found index of true instrument `t`.
pub fn matching(id: &Identification, truth: &Truth) -> Vec<Option<usize>> {
    let mut m = vec![None; truth.instruments.len()];
    let mut taken = vec![false; id.instruments.len()];
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (t, ti) in truth.instruments.iter().enumerate() {
        for (f, fi) in id.instruments.iter().enumerate() {
            if fi.instrument == ti.id && fi.side == ti.side {
                let d = (fi.pose.x - ti.pose.x).hypot(fi.pose.y - ti.pose.y);
                if d < 30.0 {
                    pairs.push((d, t, f));
                }
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (_, t, f) in pairs {
        if m[t].is_none() && !taken[f] {
            m[t] = Some(f);
            taken[f] = true;
        }
    }
    m
}

/// Runs the pipeline on every case and measures it.
pub fn evaluate(lib: &Library, cases: &[Case], opt: &Options) -> Result<Report, String> {
    evaluate_with(lib, cases, opt, &|case: &Case| {
        Ok(
            super::picture::open(&case.image, "the picture", super::picture::max_pixels())?
                .to_luma8(),
        )
    })
}

/// [`evaluate`] on the pictures `load` makes of each case (its file re-encoded, say).
pub fn evaluate_with(
    lib: &Library,
    cases: &[Case],
    opt: &Options,
    load: &dyn Fn(&Case) -> Result<image::GrayImage, String>,
) -> Result<Report, String> {
    let mut r = Report::default();
    let (mut pos_err, mut ang_err, mut times, mut code_times) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for case in cases {
        let img = load(case)?;
        let t0 = Instant::now();
        let id = identify::identify(&img, lib, opt);
        times.push(t0.elapsed().as_secs_f64() * 1000.0);
        code_times.push(id.timing.0 * 1000.0);
        let truth = &case.truth;
        r.scenes += 1;
        r.instruments += truth.instruments.len();
        // Codes.
        let mut code_hit = vec![false; truth.instruments.len()];
        let mut read = id.unknown_codes.len();
        r.false_codes += id.unknown_codes.len();
        for f in &id.instruments {
            let Some(code) = &f.code else {
                r.by_shape += 1;
                let right = truth.instruments.iter().any(|ti| {
                    ti.id == f.instrument
                        && (ti.pose.x - f.pose.x).hypot(ti.pose.y - f.pose.y) < 30.0
                });
                r.by_shape_confidence
                    .push(((f.confidence * 1000.0).round() / 1000.0, right));
                if right {
                    r.by_shape_right += 1;
                } else {
                    r.by_shape_wrong += 1;
                }
                continue;
            };
            read += 1;
            let c = code.center();
            let hit = truth.instruments.iter().enumerate().find(|(_, ti)| {
                let tc = centre(&ti.code);
                (tc[0] - c[0]).hypot(tc[1] - c[1]) < 0.4 * code.size()
                    && ti.id == f.instrument
                    && ti.side == f.side
            });
            match hit {
                Some((t, _)) => code_hit[t] = true,
                None => r.false_codes += 1,
            }
        }
        r.codeless_visible += truth
            .instruments
            .iter()
            .enumerate()
            .filter(|(t, ti)| !code_hit[*t] && ti.visible_px >= 2000)
            .count();
        r.codes_read += read;
        for (t, ti) in truth.instruments.iter().enumerate() {
            if ti.code_visible {
                r.visible_codes += 1;
                if code_hit[t] {
                    r.visible_codes_read += 1;
                }
            }
        }
        // Poses.
        let m = matching(&id, truth);
        for (t, f) in m.iter().enumerate() {
            if let Some(f) = *f {
                let (p, q) = (&id.instruments[f].pose, &truth.instruments[t].pose);
                pos_err.push((p.x - q.x).hypot(p.y - q.y));
                ang_err.push(angle_diff(p.angle, q.angle).abs().to_degrees());
            }
        }
        // Pairs.
        for &[a, b] in &truth.above {
            if let (Some(fa), Some(fb)) = (m[a], m[b]) {
                r.pairs += 1;
                if id.occlusions.iter().any(|o| o.upper == fa && o.lower == fb) {
                    r.pairs_correct += 1;
                } else {
                    let px = id
                        .occlusions
                        .iter()
                        .find(|o| o.upper == fb && o.lower == fa)
                        .map_or(0, |o| o.overlap_px);
                    let name = case
                        .image
                        .file_name()
                        .map(|f| f.to_string_lossy().to_string())
                        .unwrap_or_default();
                    r.wrong_pairs.push((
                        name,
                        id.instruments[fa].id.clone(),
                        id.instruments[fb].id.clone(),
                        px,
                    ));
                }
            }
        }
        // The pick.
        if let Some(pick) = &id.next {
            r.picks += 1;
            let t = m.iter().position(|f| *f == Some(pick.index));
            let ok = t.is_some_and(|t| !truth.above.iter().any(|&[_, b]| b == t));
            if ok {
                r.picks_correct += 1;
            } else {
                r.wrong_picks.push(
                    case.image
                        .file_name()
                        .map(|f| f.to_string_lossy().to_string())
                        .unwrap_or_default(),
                );
            }
        } else if !truth.instruments.is_empty() {
            r.wrong_picks.push(
                case.image
                    .file_name()
                    .map(|f| f.to_string_lossy().to_string())
                    .unwrap_or_default(),
            );
        }
        if !truth.cycles.is_empty() {
            r.cycle_scenes += 1;
            if !id.cycles.is_empty() {
                r.cycles_reported += 1;
            }
        }
    }
    let ratio = |a: usize, b: usize| if b == 0 { 1.0 } else { a as f64 / b as f64 };
    r.barcode_recall = ratio(r.visible_codes_read, r.visible_codes);
    r.occlusion_accuracy = ratio(r.pairs_correct, r.pairs);
    r.top_pick_correctness = ratio(r.picks_correct, r.scenes);
    r.pose_error_px_median = percentile(&mut pos_err, 0.5);
    r.pose_error_px_p90 = percentile(&mut pos_err, 0.9);
    r.angle_error_deg_median = percentile(&mut ang_err, 0.5);
    r.angle_error_deg_p90 = percentile(&mut ang_err, 0.9);
    r.time_ms_median = percentile(&mut times, 0.5);
    r.time_ms_p90 = percentile(&mut times, 0.9);
    r.codes_ms_median = percentile(&mut code_times, 0.5);
    Ok(r)
}

fn centre(q: &[[f64; 2]; 4]) -> [f64; 2] {
    [
        q.iter().map(|p| p[0]).sum::<f64>() / 4.0,
        q.iter().map(|p| p[1]).sum::<f64>() / 4.0,
    ]
}

impl Report {
    /// The figures as a short table.
    pub fn table(&self) -> String {
        format!(
            "scenes                 {}\ninstruments            {}\nbarcode recall         {:.2}% ({} of {} visible codes; {} read in all, {} false)\n\
             pose error             median {:.2} px, p90 {:.2} px\nangle error            median {:.2}°, p90 {:.2}°\n\
             occlusion accuracy     {:.2}% ({} of {} overlapping pairs)\ntop-pick correctness   {:.2}% ({} of {} scenes)\n\
             cycles reported        {} of {} scenes with a cycle\ntime per image          median {:.1} ms, p90 {:.1} ms (codes: median {:.1} ms)\n\
             by shape               {} identified: {} right, {} wrong ({} instruments showed with no code read)\n",
            self.scenes,
            self.instruments,
            100.0 * self.barcode_recall,
            self.visible_codes_read,
            self.visible_codes,
            self.codes_read,
            self.false_codes,
            self.pose_error_px_median,
            self.pose_error_px_p90,
            self.angle_error_deg_median,
            self.angle_error_deg_p90,
            100.0 * self.occlusion_accuracy,
            self.pairs_correct,
            self.pairs,
            100.0 * self.top_pick_correctness,
            self.picks_correct,
            self.scenes,
            self.cycles_reported,
            self.cycle_scenes,
            self.time_ms_median,
            self.time_ms_p90,
            self.codes_ms_median,
            self.by_shape,
            self.by_shape_right,
            self.by_shape_wrong,
            self.codeless_visible,
        )
    }
}
