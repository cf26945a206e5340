//! The demo instrument library, drawn by errand itself: elongated, mostly planar instruments
//! (scissors, clamps, needle holders, forceps, scalpels, retractors) built from signed-distance
//! primitives, shaded like brushed steel with dark bevelled rims, each side carrying a real
//! DataMatrix code on a flat label pad. Deterministic: the same library every time.

use std::path::Path;

use image::{GrayImage, Luma};

use super::datamatrix;

/// Pixels per DataMatrix module on a template.
pub const MODULE_PX: u32 = 5;
/// Quiet zone around a code, in modules.
pub const QUIET_MODULES: u32 = 1;
/// Margin of black around an instrument in its template, pixels.
const MARGIN: f64 = 6.0;

/// A shape primitive in the instrument's own frame: x along its length, y across, pixels.
#[derive(Debug, Clone, Copy)]
enum Prim {
    /// A segment with round ends.
    Capsule { a: [f64; 2], b: [f64; 2], r: f64 },
    /// A segment whose radius goes from `ra` to `rb`.
    Taper {
        a: [f64; 2],
        ra: f64,
        b: [f64; 2],
        rb: f64,
    },
    /// An annulus: a finger ring.
    Ring { c: [f64; 2], r: f64, t: f64 },
    /// A rounded rectangle centred at `c`: the label pad.
    Pad {
        c: [f64; 2],
        hw: f64,
        hh: f64,
        round: f64,
    },
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn len(a: [f64; 2]) -> f64 {
    dot(a, a).sqrt()
}

impl Prim {
    /// Signed distance from `p` (negative inside).
    fn sdf(&self, p: [f64; 2]) -> f64 {
        match *self {
            Prim::Capsule { a, b, r } => {
                let pa = sub(p, a);
                let ba = sub(b, a);
                let h = (dot(pa, ba) / dot(ba, ba).max(1e-9)).clamp(0.0, 1.0);
                len([pa[0] - ba[0] * h, pa[1] - ba[1] * h]) - r
            }
            Prim::Taper { a, ra, b, rb } => {
                let pa = sub(p, a);
                let ba = sub(b, a);
                let h = (dot(pa, ba) / dot(ba, ba).max(1e-9)).clamp(0.0, 1.0);
                len([pa[0] - ba[0] * h, pa[1] - ba[1] * h]) - (ra + (rb - ra) * h)
            }
            Prim::Ring { c, r, t } => (len(sub(p, c)) - r).abs() - t,
            Prim::Pad { c, hw, hh, round } => {
                let q = [
                    (p[0] - c[0]).abs() - hw + round,
                    (p[1] - c[1]).abs() - hh + round,
                ];
                len([q[0].max(0.0), q[1].max(0.0)]) + q[0].max(q[1]).min(0.0) - round
            }
        }
    }

    fn mirrored(&self) -> Prim {
        let m = |p: [f64; 2]| [p[0], -p[1]];
        match *self {
            Prim::Capsule { a, b, r } => Prim::Capsule {
                a: m(a),
                b: m(b),
                r,
            },
            Prim::Taper { a, ra, b, rb } => Prim::Taper {
                a: m(a),
                ra,
                b: m(b),
                rb,
            },
            Prim::Ring { c, r, t } => Prim::Ring { c: m(c), r, t },
            Prim::Pad { c, hw, hh, round } => Prim::Pad {
                c: m(c),
                hw,
                hh,
                round,
            },
        }
    }
}

/// One instrument of the demo library.
#[derive(Debug, Clone)]
pub struct Design {
    /// Library id.
    pub id: &'static str,
    /// Display name.
    pub name: &'static str,
    /// Sorting class.
    pub kind: &'static str,
    /// Code prefix: the front side's code is `{prefix}F`, the back's `{prefix}B`.
    pub code: &'static str,
    /// Steel brightness, 0–255.
    pub tone: f64,
    parts: Vec<Prim>,
    /// The label pad's centre, instrument frame.
    pad: [f64; 2],
    /// Overall length, pixels.
    length: f64,
}

/// The label pad's half size: room for a 12 × 12 code with its quiet zone.
const PAD_HALF: f64 = ((12 + 2 * QUIET_MODULES) * MODULE_PX) as f64 / 2.0 + 3.0;

/// Who an instrument is: id, name, kind, code prefix, steel brightness.
type Who = (&'static str, &'static str, &'static str, &'static str, f64);

fn ringed(
    (id, name, kind, code, tone): Who,
    length: f64,
    ring_r: f64,
    jaw: (f64, f64),
    bend: f64,
) -> Design {
    // Two finger rings side by side at x = 0…, shanks to the pad (the box lock), jaws or blades
    // from the pad to the tip, bent by `bend` pixels sideways at the tip.
    let t = 6.0;
    let ring_x = ring_r + t;
    let ring_y = ring_r + t * 0.6;
    let pad_x = ring_x + ring_r + 70.0 + PAD_HALF;
    let mut parts = vec![
        Prim::Ring {
            c: [ring_x, ring_y],
            r: ring_r,
            t,
        },
        Prim::Ring {
            c: [ring_x, -ring_y],
            r: ring_r,
            t,
        },
        Prim::Capsule {
            a: [ring_x + ring_r * 0.7, ring_y * 0.8],
            b: [pad_x, 4.0],
            r: 6.0,
        },
        Prim::Capsule {
            a: [ring_x + ring_r * 0.7, -ring_y * 0.8],
            b: [pad_x, -4.0],
            r: 6.0,
        },
        Prim::Pad {
            c: [pad_x, 0.0],
            hw: PAD_HALF,
            hh: PAD_HALF,
            round: 10.0,
        },
    ];
    // Ratchet teeth on clamps and needle holders.
    if kind != "scissors" {
        for k in 0..3 {
            let x = ring_x + ring_r + 12.0 + 9.0 * k as f64;
            parts.push(Prim::Capsule {
                a: [x, ring_y * 0.55],
                b: [x, ring_y * 0.55 + 7.0],
                r: 2.5,
            });
        }
    }
    // The jaws: a tapered, possibly curved blade in a few segments.
    let start = pad_x + PAD_HALF - 4.0;
    let segs = 6;
    let mut prev = [start, 0.0];
    for s in 1..=segs {
        let f = s as f64 / segs as f64;
        let x = start + (length - start) * f;
        let y = bend * f * f;
        let ra = jaw.0 + (jaw.1 - jaw.0) * (f - 1.0 / segs as f64);
        let rb = jaw.0 + (jaw.1 - jaw.0) * f;
        parts.push(Prim::Taper {
            a: prev,
            ra,
            b: [x, y],
            rb,
        });
        prev = [x, y];
    }
    Design {
        id,
        name,
        kind,
        code,
        tone,
        parts,
        pad: [pad_x, 0.0],
        length,
    }
}

fn forceps(
    id: &'static str,
    name: &'static str,
    code: &'static str,
    tone: f64,
    length: f64,
    back_w: f64,
) -> Design {
    // Two arms joined at the back, a label pad on the grip, tips together; a slit between the
    // arms from behind the pad to near the tip shows the tray through.
    let pad_x = length * 0.38;
    let gap = 3.0;
    let arm = back_w / 2.0 - gap;
    let mut parts = vec![
        Prim::Capsule {
            a: [back_w / 2.0, 0.0],
            b: [pad_x, 0.0],
            r: back_w / 2.0,
        },
        Prim::Pad {
            c: [pad_x, 0.0],
            hw: PAD_HALF,
            hh: PAD_HALF,
            round: 12.0,
        },
    ];
    let after = pad_x + PAD_HALF;
    for side in [1.0, -1.0] {
        parts.push(Prim::Taper {
            a: [after - 6.0, side * (gap + arm / 2.0)],
            ra: arm / 2.0,
            b: [length - 10.0, side * 2.5],
            rb: 2.5,
        });
    }
    parts.push(Prim::Capsule {
        a: [length - 14.0, 0.0],
        b: [length - 4.0, 0.0],
        r: 4.0,
    });
    Design {
        id,
        name,
        kind: "forceps",
        code,
        tone,
        parts,
        pad: [pad_x, 0.0],
        length,
    }
}

fn scalpel(
    id: &'static str,
    name: &'static str,
    code: &'static str,
    tone: f64,
    length: f64,
    width: f64,
) -> Design {
    // A flat handle, the label pad on it, a blade at the tip with a curved edge.
    let pad_x = length * 0.42;
    let blade_x = length - 75.0;
    let parts = vec![
        Prim::Capsule {
            a: [width / 2.0, 0.0],
            b: [blade_x, 0.0],
            r: width / 2.0,
        },
        Prim::Pad {
            c: [pad_x, 0.0],
            hw: PAD_HALF,
            hh: PAD_HALF,
            round: 8.0,
        },
        Prim::Taper {
            a: [blade_x - 5.0, 3.0],
            ra: width * 0.7,
            b: [length - 6.0, -width * 0.5],
            rb: 2.0,
        },
    ];
    Design {
        id,
        name,
        kind: "scalpel",
        code,
        tone,
        parts,
        pad: [pad_x, 0.0],
        length,
    }
}

fn retractor(
    id: &'static str,
    name: &'static str,
    code: &'static str,
    tone: f64,
    length: f64,
    rake: bool,
) -> Design {
    // A long flat bar with a label pad in the middle; one end a wide blade bent back, the other
    // a rake of three prongs (Senn) or a second, narrower blade (Army-Navy).
    let pad_x = length * 0.5;
    let w = 12.0;
    let mut parts = vec![
        Prim::Capsule {
            a: [40.0, 0.0],
            b: [length - 40.0, 0.0],
            r: w,
        },
        Prim::Pad {
            c: [pad_x, 0.0],
            hw: PAD_HALF,
            hh: PAD_HALF,
            round: 10.0,
        },
        Prim::Capsule {
            a: [length - 40.0, -34.0],
            b: [length - 40.0, 34.0],
            r: 14.0,
        },
        Prim::Capsule {
            a: [length - 40.0, 34.0],
            b: [length - 8.0, 40.0],
            r: 8.0,
        },
    ];
    if rake {
        for y in [-20.0, 0.0, 20.0] {
            parts.push(Prim::Taper {
                a: [40.0, y * 0.5],
                ra: 5.0,
                b: [8.0, y],
                rb: 2.5,
            });
        }
    } else {
        parts.push(Prim::Capsule {
            a: [40.0, -24.0],
            b: [40.0, 24.0],
            r: 11.0,
        });
        parts.push(Prim::Capsule {
            a: [40.0, 24.0],
            b: [12.0, 28.0],
            r: 6.0,
        });
    }
    Design {
        id,
        name,
        kind: "retractor",
        code,
        tone,
        parts,
        pad: [pad_x, 0.0],
        length,
    }
}

/// The demo library's instruments.
pub fn designs() -> Vec<Design> {
    vec![
        ringed(
            (
                "scissors-mayo",
                "Mayo scissors, curved",
                "scissors",
                "SCM01",
                175.0,
            ),
            420.0,
            24.0,
            (13.0, 4.0),
            26.0,
        ),
        ringed(
            (
                "scissors-mayo-straight",
                "Mayo scissors, straight",
                "scissors",
                "SCS02",
                165.0,
            ),
            410.0,
            24.0,
            (13.0, 5.0),
            0.0,
        ),
        ringed(
            (
                "scissors-metzenbaum",
                "Metzenbaum scissors",
                "scissors",
                "SCZ03",
                185.0,
            ),
            460.0,
            22.0,
            (10.0, 3.5),
            14.0,
        ),
        ringed(
            ("scissors-iris", "Iris scissors", "scissors", "SCI04", 190.0),
            330.0,
            19.0,
            (8.0, 2.5),
            0.0,
        ),
        ringed(
            ("clamp-kelly", "Kelly hemostat", "clamp", "CLK05", 170.0),
            400.0,
            22.0,
            (7.0, 3.5),
            18.0,
        ),
        ringed(
            (
                "clamp-mosquito",
                "Mosquito hemostat",
                "clamp",
                "CLM06",
                180.0,
            ),
            340.0,
            19.0,
            (6.0, 2.5),
            12.0,
        ),
        ringed(
            ("clamp-crile", "Crile hemostat", "clamp", "CLC07", 160.0),
            380.0,
            21.0,
            (7.0, 3.0),
            0.0,
        ),
        ringed(
            (
                "needle-holder-mayo-hegar",
                "Mayo-Hegar needle holder",
                "needle_holder",
                "NHM08",
                150.0,
            ),
            400.0,
            24.0,
            (14.0, 9.0),
            0.0,
        ),
        ringed(
            (
                "needle-holder-crile-wood",
                "Crile-Wood needle holder",
                "needle_holder",
                "NHC09",
                160.0,
            ),
            360.0,
            21.0,
            (11.0, 6.0),
            0.0,
        ),
        forceps(
            "forceps-adson",
            "Adson tissue forceps",
            "FAD10",
            185.0,
            330.0,
            30.0,
        ),
        forceps(
            "forceps-debakey",
            "DeBakey atraumatic forceps",
            "FDB11",
            170.0,
            440.0,
            26.0,
        ),
        forceps(
            "forceps-dressing",
            "Dressing forceps",
            "FDR12",
            195.0,
            380.0,
            28.0,
        ),
        scalpel(
            "scalpel-handle-3",
            "Scalpel handle no. 3, with blade",
            "SH313",
            180.0,
            330.0,
            20.0,
        ),
        scalpel(
            "scalpel-handle-4",
            "Scalpel handle no. 4, with blade",
            "SH414",
            165.0,
            360.0,
            24.0,
        ),
        retractor(
            "retractor-senn",
            "Senn retractor",
            "RSN15",
            175.0,
            400.0,
            true,
        ),
        retractor(
            "retractor-army-navy",
            "Army-Navy retractor",
            "RAN16",
            160.0,
            440.0,
            false,
        ),
    ]
}

/// A rendered side of an instrument.
pub struct Rendered {
    /// The instrument on black (0 = background).
    pub image: GrayImage,
    /// The code's own TL, TR, BR, BL corners, template pixels.
    pub corners: [[f64; 2]; 4],
    /// The label pad's centre, template pixels: the default grip point.
    pub grip: [f64; 2],
}

impl Design {
    /// Draws one side (`back`: the instrument turned over, so mirrored across its axis) with the
    /// code for `text` on its label pad.
    pub fn render(&self, back: bool, text: &str) -> Result<Rendered, String> {
        let parts: Vec<Prim> = if back {
            self.parts.iter().map(Prim::mirrored).collect()
        } else {
            self.parts.clone()
        };
        // Extent across the instrument.
        let half_w = (0..=self.length as usize)
            .step_by(2)
            .flat_map(|x| (0..=120).map(move |y| (x as f64, y as f64)))
            .filter(|&(x, y)| {
                parts
                    .iter()
                    .any(|p| p.sdf([x, y]) < 0.0 || p.sdf([x, -y]) < 0.0)
            })
            .map(|(_, y)| y)
            .fold(0.0f64, f64::max)
            + 2.0;
        let w = (self.length + 2.0 * MARGIN).ceil() as u32;
        let h = (2.0 * (half_w + MARGIN)).ceil() as u32;
        let oy = h as f64 / 2.0;
        let to_local = |x: u32, y: u32| [x as f64 + 0.5 - MARGIN, y as f64 + 0.5 - oy];
        let sym = datamatrix::encode(text)?;
        let side = (sym.cols as u32) * MODULE_PX;
        let label = (sym.cols as u32 + 2 * QUIET_MODULES) * MODULE_PX;
        let pad = [self.pad[0] + MARGIN, oy];
        let tone = if back { self.tone * 0.94 } else { self.tone };
        let mut img = GrayImage::from_fn(w, h, |x, y| {
            let p = to_local(x, y);
            let d = parts.iter().map(|q| q.sdf(p)).fold(f64::MAX, f64::min);
            let cover = (0.5 - d).clamp(0.0, 1.0);
            if cover <= 0.0 {
                return Luma([0]);
            }
            // Brushed steel: a dark bevel at the rim, a soft sheen along the length.
            let depth = (-d / 5.0).clamp(0.0, 1.0);
            let sheen = 1.0 + 0.06 * ((p[0] / 37.0).sin() + (p[1] / 9.0).cos() * 0.5);
            let v = tone * (0.55 + 0.45 * depth) * sheen * cover;
            Luma([v.round().clamp(1.0, 255.0) as u8])
        });
        // The label: white with dark modules, centred on the pad, along the instrument.
        let lx0 = (pad[0] - label as f64 / 2.0).round() as u32;
        let ly0 = (pad[1] - label as f64 / 2.0).round() as u32;
        let code = datamatrix::draw(&sym, MODULE_PX, QUIET_MODULES, 24, 236);
        image::imageops::replace(&mut img, &code, lx0 as i64, ly0 as i64);
        let cx0 = (lx0 + QUIET_MODULES * MODULE_PX) as f64;
        let cy0 = (ly0 + QUIET_MODULES * MODULE_PX) as f64;
        let s = side as f64;
        let corners = [
            [cx0, cy0],
            [cx0 + s, cy0],
            [cx0 + s, cy0 + s],
            [cx0, cy0 + s],
        ];
        Ok(Rendered {
            image: img,
            corners,
            grip: pad,
        })
    }

    /// Its weight, grams, from its area (steel about 5 mm thick on average).
    pub fn weight_g(&self, img: &GrayImage) -> f64 {
        let px = img.pixels().filter(|p| p.0[0] > 0).count() as f64;
        // 0.3 mm per pixel, 5 mm thick, 7.9 g/cm³.
        (px * 0.09 * 5.0 * 7.9 / 1000.0).round()
    }
}

/// Writes the demo library into `dir`: one PNG per side and `library.yaml`, whose first line
/// names the library's JSON Schema where a ward keeps it (`schemas/` beside `templates/`).
/// Returns the number of instruments.
pub fn generate(dir: &Path) -> Result<usize, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let mut yaml = String::from(
        "# yaml-language-server: $schema=../schemas/library.schema.json\n\
         # The demo instrument library, made by `errand templates generate`: each side of each\n\
         # instrument on black, its DataMatrix code's corners (TL, TR, BR, BL) and default grip\n\
         # point in template pixels, and the calibrated magnet current for picking it.\n\
         instruments:\n",
    );
    let designs = designs();
    for d in &designs {
        let mut sides = String::new();
        let mut weight = 0.0;
        for (back, side) in [(false, "front"), (true, "back")] {
            let text = format!("{}{}", d.code, if back { 'B' } else { 'F' });
            let r = d.render(back, &text)?;
            let file = format!("{}.{side}.png", d.id);
            r.image
                .save(dir.join(&file))
                .map_err(|e| format!("cannot write {}: {e}", dir.join(&file).display()))?;
            weight = d.weight_g(&r.image);
            let c = r.corners;
            sides.push_str(&format!(
                "      {side}:\n        barcode: {text}\n        image: {file}\n        \
                 barcode_corners: [[{}, {}], [{}, {}], [{}, {}], [{}, {}]]\n        grip: [{}, {}]\n",
                c[0][0], c[0][1], c[1][0], c[1][1], c[2][0], c[2][1], c[3][0], c[3][1], r.grip[0], r.grip[1]
            ));
        }
        // Heavier instruments need more current: 0.4 A plus 10 mA per gram, rounded to 0.05 A.
        let current = ((0.4 + 0.01 * weight) * 20.0).round() / 20.0;
        yaml.push_str(&format!(
            "  - id: {}\n    name: {}\n    kind: {}\n    weight_g: {weight}\n    magnet_current_a: {current}\n    sides:\n{sides}",
            d.id, d.name, d.kind
        ));
    }
    std::fs::write(dir.join("library.yaml"), yaml)
        .map_err(|e| format!("cannot write {}: {e}", dir.join("library.yaml").display()))?;
    Ok(designs.len())
}
