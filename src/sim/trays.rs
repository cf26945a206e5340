//! The trays of a dry run: the scenario's fixed trays, and at every other source one of every
//! library instrument piled and lit at random by the seed and the location's name.

use super::*;

/// Smudges codes at the scenario's rate (a separate draw per instrument, made only when the rate
/// is not zero, so trays without faults stay as they were).
fn smudge(placed: &mut [crate::vision::scene::Placed], rate: f64, rng: &mut Rng) {
    if rate <= 0.0 {
        return;
    }
    for p in placed {
        p.smudged = rng.uniform() < rate;
    }
}

/// A tray at `loc` holding `placed`, under random light.
fn lit_tray(
    loc: &crate::world::Location,
    placed: Vec<crate::vision::scene::Placed>,
    (width, height): (usize, usize),
    rng: &mut Rng,
) -> SimTray {
    let lighting = crate::vision::scene::Lighting::random(rng);
    SimTray {
        location: loc.name.clone(),
        pose: loc.pose,
        tray: crate::vision::scene::Tray {
            width,
            height,
            placed,
            lighting,
        },
    }
}

/// The trays of a dry run: the scenario's fixed trays where it gives them, and at every other
/// source location one of every instrument in the ward's library, piled at random (by `seed`
/// and the location's name) and lit at random. No trays when the ward has no library.
pub fn trays_for(
    ward: &crate::world::Ward,
    scenario: &Scenario,
    seed: u64,
) -> Result<Vec<SimTray>, Vec<crate::diag::Diagnostic>> {
    use crate::diag::{Diagnostic, did_you_mean};
    use crate::vision::scene;
    let Some(lib) = &ward.library else {
        return Ok(Vec::new());
    };
    #[allow(clippy::expect_used)] // `Geometry::default()` is errand's own robot, camera and all.
    let camera = Geometry::default()
        .camera
        .expect("the default robot has a camera");
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut d = Vec::new();
    let mut out = Vec::new();
    let name_seed = |name: &str| {
        name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
        })
    };
    for spec in &scenario.trays {
        let Some(loc) = ward.location(&spec.location) else {
            let mut diag = Diagnostic::at(
                "scenario::tray",
                &spec.file,
                spec.span,
                format!("a tray at `{}`, which is not a location", spec.location),
                "unknown location",
            );
            if let Some(s) = did_you_mean(&spec.location, ward.names()) {
                diag = diag.with_help(format!("did you mean `{s}`?"));
            }
            d.push(diag);
            continue;
        };
        let mut members = Vec::new();
        let mut rng = Rng::new(seed ^ name_seed(&spec.location));
        for item in &spec.items {
            let Some(inst) = lib.instrument(&item.id) else {
                let mut diag = Diagnostic::at(
                    "scenario::tray",
                    &spec.file,
                    item.span,
                    format!("unknown instrument `{}`", item.id),
                    "not in the template library",
                );
                if let Some(s) = lib.suggest(&item.id) {
                    diag = diag.with_help(format!("did you mean `{s}`?"));
                }
                d.push(diag);
                continue;
            };
            let side = match &item.side {
                Some(s) if inst.sides.iter().any(|x| &x.name == s) => s.clone(),
                Some(s) => {
                    let names: Vec<&str> = inst.sides.iter().map(|x| x.name.as_str()).collect();
                    d.push(
                        Diagnostic::at(
                            "scenario::tray",
                            &spec.file,
                            item.span,
                            format!("`{}` has no side `{s}`", item.id),
                            "unknown side",
                        )
                        .with_help(format!("its sides: {}", names.join(", "))),
                    );
                    continue;
                }
                None => any_side(inst, &mut rng),
            };
            members.push((inst.id.clone(), side));
        }
        if !d.is_empty() {
            continue;
        }
        let mut placed = scene::pile(lib, &members, w, h, false, &mut rng).map_err(|e| {
            vec![Diagnostic::at(
                "scenario::tray",
                &spec.file,
                spec.span,
                e,
                "this tray",
            )]
        })?;
        for (p, item) in placed.iter_mut().zip(&spec.items) {
            if let Some([x, y, a]) = item.at {
                p.pose = crate::vision::geometry::Pose4 {
                    x,
                    y,
                    angle: a,
                    scale: 1.0,
                };
            }
            if let Some(z) = item.z {
                p.z = z;
            }
        }
        smudge(&mut placed, scenario.faults.smudge, &mut rng);
        out.push(lit_tray(loc, placed, (w, h), &mut rng));
    }
    if !d.is_empty() {
        return Err(d);
    }
    for loc in &ward.locations {
        if loc.kind != crate::world::LocationKind::Source
            || out.iter().any(|t| t.location == loc.name)
        {
            continue;
        }
        let mut rng = Rng::new(seed ^ name_seed(&loc.name));
        let members: Vec<(String, String)> = lib
            .instruments
            .iter()
            .map(|i| (i.id.clone(), any_side(i, &mut rng)))
            .collect();
        let mut placed = scene::pile(lib, &members, w, h, false, &mut rng)
            .map_err(|e| vec![Diagnostic::new("sim::tray", e)])?;
        smudge(&mut placed, scenario.faults.smudge, &mut rng);
        out.push(lit_tray(loc, placed, (w, h), &mut rng));
    }
    for t in &mut out {
        t.tray.lighting.gain *= scenario.faults.lighting_gain;
    }
    Ok(out)
}

/// A side of `inst` drawn at random (a library instrument has at least one; none gives "").
fn any_side(inst: &crate::vision::library::Instrument, rng: &mut Rng) -> String {
    let n = inst.sides.len().max(1) as u64;
    inst.sides
        .get((rng.next_u64() % n) as usize)
        .map_or_else(String::new, |s| s.name.clone())
}
