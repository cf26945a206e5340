//! Maps and the ward against real data: nav2's map_server conformance map, every ROS map in the
//! shared data, the demo ward, and broken location libraries as data (`tests/ward_cases/`).

use std::path::{Path, PathBuf};

mod support;

use errand::world::{self, Ward, ros};

fn shared() -> PathBuf {
    support::shared_data("")
}

fn expected_grid(shared: &Path) -> Vec<i8> {
    let text = std::fs::read_to_string(
        shared.join("ros_maps/nav2_map_server_test/testmap.expected_occupancy_grid.txt"),
    )
    .unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .flat_map(|l| {
            l.split_whitespace()
                .map(|v| v.parse::<i8>().unwrap())
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn nav2_test_map_reads_as_map_server_reads_it_in_every_format() {
    let shared = shared();
    let dir = shared.join("ros_maps/nav2_map_server_test");
    let expected = expected_grid(&shared);
    assert_eq!(expected.len(), 100);
    let grid = world::load_map(&dir.join("testmap.yaml")).unwrap();
    assert_eq!((grid.width, grid.height), (10, 10));
    assert_eq!(grid.resolution, 0.1);
    assert_eq!(grid.origin, [2.0, 3.0, 1.0]);
    assert_eq!(grid.ros_data(), expected, "testmap.png");
    // The same parameters with the PGM and BMP images.
    let (_, params, _) = ros::load_params(&dir.join("testmap.yaml")).unwrap();
    for image in ["testmap.pgm", "testmap.bmp"] {
        let p = ros::MapParams {
            image: dir.join(image),
            ..params.clone()
        };
        let g = ros::load_image(&p).unwrap();
        assert_eq!(g.ros_data(), expected, "{image}");
    }
}

#[test]
fn an_invalid_image_is_rejected_with_a_diagnostic_at_the_image_line() {
    let shared = shared();
    let path = shared.join("ros_maps/nav2_map_server_test/invalid_image.yaml");
    let err = world::load_map(&path).unwrap_err();
    assert_eq!(err.len(), 1);
    assert_eq!(err[0].line_col(), Some((1, 8)));
    assert!(err[0].message.contains("invalid.png"), "{}", err[0].message);
}

#[test]
fn map_server_modes_and_negate() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    // Shades 0, 64, 128, 191, 255 in one row, with an alpha channel on the last pixel.
    let mut img = image::RgbaImage::new(5, 1);
    for (i, v) in [0u8, 64, 128, 191, 255].iter().enumerate() {
        img.put_pixel(i as u32, 0, image::Rgba([*v, *v, *v, 255]));
    }
    img.put_pixel(4, 0, image::Rgba([255, 255, 255, 0]));
    img.save(dir.join("m.png")).unwrap();
    let params = |mode: ros::MapMode, negate: bool| ros::MapParams {
        image: dir.join("m.png"),
        resolution: 1.0,
        origin: [0.0; 3],
        negate,
        occupied_thresh: 0.65,
        free_thresh: 0.196,
        mode,
    };
    let trinary = ros::load_image(&params(ros::MapMode::Trinary, false)).unwrap();
    // Trinary averages alpha in with R, G, B (nav2 keeps this for old maps): shades 0.25, 0.44,
    // 0.63, 0.81 and (transparent white) 0.75; occ = 1 − shade.
    assert_eq!(trinary.ros_data(), vec![100, -1, -1, 0, -1]);
    let negated = ros::load_image(&params(ros::MapMode::Trinary, true)).unwrap();
    assert_eq!(negated.ros_data(), vec![-1, -1, -1, 100, 100]);
    let scale = ros::load_image(&params(ros::MapMode::Scale, false)).unwrap();
    // 128: occ = 0.498 → rint((0.498 - 0.196) / (0.65 - 0.196) * 100) = 67; 191: occ 0.251 → 12.
    assert_eq!(scale.ros_data(), vec![100, 100, 67, 12, -1]);
    let raw = ros::load_image(&params(ros::MapMode::Raw, false)).unwrap();
    assert_eq!(raw.ros_data(), vec![0, 64, -1, -1, -1]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn every_ros_map_in_the_shared_data_loads() {
    let shared = shared();
    let mut n = 0;
    for dir in std::fs::read_dir(shared.join("ros_maps")).unwrap() {
        for f in std::fs::read_dir(dir.unwrap().path()).unwrap() {
            let p = f.unwrap().path();
            if p.extension().is_none_or(|e| e != "yaml") || p.ends_with("invalid_image.yaml") {
                continue;
            }
            match world::load_map(&p) {
                Ok(g) => {
                    assert!(g.width > 0 && g.height > 0);
                    n += 1;
                }
                // nav2's own empty_room.yaml names an image that is not in its directory: that is
                // an error with its place, not a crash.
                Err(e) => {
                    assert!(
                        p.ends_with("nav2_system_tests/empty_room.yaml"),
                        "{}: {}",
                        p.display(),
                        e[0].message
                    );
                    assert!(
                        e[0].message.contains("cannot read the map image"),
                        "{}",
                        e[0].message
                    );
                    assert_eq!(e[0].line_col(), Some((1, 8)));
                }
            }
        }
    }
    assert!(n >= 10, "{n} maps");
}

#[test]
fn the_demo_ward_loads_and_every_location_is_usable() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let ward = Ward::load(&root.join("locations.yaml")).unwrap();
    assert!(ward.problems.is_empty(), "{:?}", ward.problems);
    for name in [
        "dock",
        "central_supply",
        "or_1",
        "or_2",
        "or_3",
        "sorting",
        "staging",
    ] {
        let l = ward.location(name).unwrap_or_else(|| panic!("{name}"));
        assert!(ward.reachable(l.cell), "{name}");
    }
}

#[test]
fn the_shipped_ward_map_is_what_its_drawing_makes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let drawing = std::fs::read_to_string(root.join("maps/ward.txt")).unwrap();
    let grid = world::textmap::parse(&drawing, 0.5, 0.05).unwrap();
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    std::fs::create_dir_all(&dir).unwrap();
    world::textmap::write_ros(&grid, &dir.join("ward.yaml")).unwrap();
    for f in ["ward.pgm", "ward.yaml"] {
        assert_eq!(
            std::fs::read(dir.join(f)).unwrap(),
            std::fs::read(root.join("maps").join(f)).unwrap(),
            "maps/{f} differs from `errand map from-text maps/ward.txt --out maps/ward.yaml`"
        );
    }
    assert_eq!(world::load_map(&root.join("maps/ward.yaml")).unwrap(), grid);
    std::fs::remove_dir_all(&dir).ok();
}

/// Broken location libraries as data: `tests/ward_cases/NAME.yaml` with `NAME.expect` lines of
/// `LINE:COL text` (the message contains `text`).
#[test]
fn every_broken_location_library_gives_its_diagnostics() {
    // The cases share the demo ward's map (`../../maps/ward.yaml`), outside their directory:
    // as `errand --allow-outside`. (No test in this file relies on paths being refused.)
    errand::diag::allow_paths_outside(true);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ward_cases");
    let mut cases: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "expect"))
        .collect();
    cases.sort();
    assert!(cases.len() >= 8);
    let mut failures = Vec::new();
    for expect in cases {
        let lib = expect.with_extension("yaml");
        let diags = match Ward::load(&lib) {
            Ok(w) => w.problems,
            Err(d) => d,
        };
        let got: Vec<(usize, usize, String)> = diags
            .iter()
            .filter(|d| {
                d.file.as_ref().is_some_and(|f| {
                    f.name()
                        .ends_with(lib.file_name().unwrap().to_str().unwrap())
                })
            })
            .map(|d| {
                let (l, c) = d.line_col().unwrap_or((0, 0));
                (l, c, d.message.clone())
            })
            .collect();
        let text = std::fs::read_to_string(&expect).unwrap();
        let want: Vec<(usize, usize, String)> = text
            .lines()
            .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
            .map(|l| {
                let (place, msg) = l.split_once(' ').unwrap();
                let (a, b) = place.split_once(':').unwrap();
                (a.parse().unwrap(), b.parse().unwrap(), msg.to_string())
            })
            .collect();
        let name = lib.file_name().unwrap().to_string_lossy().to_string();
        if got.len() != want.len() {
            failures.push(format!(
                "{name}: expected {} problems, got {got:?}",
                want.len()
            ));
            continue;
        }
        for w in &want {
            if !got
                .iter()
                .any(|g| g.0 == w.0 && g.1 == w.1 && g.2.contains(&w.2))
            {
                failures.push(format!(
                    "{name}: missing {}:{} {:?}; got {got:?}",
                    w.0, w.1, w.2
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A ward in a temp directory with the demo map, and `robot:` as given.
fn ward_with_robot(
    robot: &str,
    camera_info: Option<&str>,
) -> (tempfile::TempDir, Result<Ward, String>) {
    let dir = tempfile::Builder::new()
        .prefix("errand-world-camera-")
        .tempdir()
        .unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::create_dir(dir.path().join("maps")).unwrap();
    for f in ["ward.yaml", "ward.pgm"] {
        std::fs::copy(root.join("maps").join(f), dir.path().join("maps").join(f)).unwrap();
    }
    if let Some(text) = camera_info {
        std::fs::write(dir.path().join("tray_camera.yaml"), text).unwrap();
    }
    std::fs::write(
        dir.path().join("locations.yaml"),
        format!("map: maps/ward.yaml\nrobot:\n{robot}\nlocations:\n  dock: {{ pose: [1.75, 2.75, 1.5708], kind: dock }}\n"),
    )
    .unwrap();
    // The calibration is checked against the camera of the robot it is used with: here the
    // simulator's, as a dry run does (`session::sim_robot`).
    let cam = errand::robot::Geometry::default().camera.unwrap();
    let w = Ward::load(&dir.path().join("locations.yaml")).and_then(|w| {
        match w.tray_camera_problem(cam.width, cam.height, cam.mm_per_px) {
            Some(d) => Err(vec![d]),
            None => Ok(w),
        }
    });
    let w = w.map_err(|d| {
        d.iter()
            .map(|x| {
                let mut out = String::new();
                miette::GraphicalReportHandler::new_themed(
                    miette::GraphicalTheme::unicode_nocolor(),
                )
                .with_width(400)
                .render_report(&mut out, x)
                .unwrap();
                out
            })
            .collect::<Vec<_>>()
            .join("\n")
    });
    (dir, w)
}

/// What ROS's camera_calibration writes, for a 1600×1200 camera.
fn camera_info(model: &str, fx: f64, dist: &str) -> String {
    format!(
        "image_width: 1600\nimage_height: 1200\ncamera_name: tray\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [{fx}, 0, 812, 0, {fx}, 590, 0, 0, 1]\ndistortion_model: {model}\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [{dist}]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\nprojection_matrix:\n  rows: 3\n  cols: 4\n  data: [{fx}, 0, 812, 0, 0, {fx}, 590, 0, 0, 0, 1, 0]\n"
    )
}

#[test]
fn the_tray_camera_calibration_is_read_as_ros_writes_it_and_its_mistakes_are_placed() {
    let robot = "  tray_camera: { calibration: tray_camera.yaml, height_m: 0.4, tilt_deg: 6 }";
    let fx = 400.0 / (0.3 * 6f64.to_radians().cos());
    let (_d, w) = ward_with_robot(
        robot,
        Some(&camera_info(
            "plumb_bob",
            fx,
            "-0.1, 0.02, 0.0008, -0.0005, 0",
        )),
    );
    let lens = w.unwrap().tray_lens.expect("the lens");
    assert_eq!((lens.fx, lens.cx, lens.cy), (fx, 812.0, 590.0));
    assert_eq!(lens.dist, [-0.1, 0.02, 0.0008, -0.0005, 0.0]);
    assert!((lens.tilt - 6f64.to_radians()).abs() < 1e-12 && lens.height_m == 0.4);
    // Each mistake, where it is.
    for (robot, info, want) in [
        (
            robot,
            camera_info("equidistant", fx, "0, 0, 0, 0"),
            vec!["not `equidistant`", "tray_camera.yaml:8:19"],
        ),
        (
            robot,
            camera_info("plumb_bob", fx, "0, 0, 0"),
            vec!["holds 3 numbers, not the 5", "tray_camera.yaml:"],
        ),
        (
            robot,
            camera_info("plumb_bob", fx, "0, 0, 0, 0, 0")
                .replace("image_width: 1600", "image_width: 1920"),
            vec![
                "the calibration is of a 1920×1200 image, but the tray camera takes 1600×1200",
                "locations.yaml:",
            ],
        ),
        (
            robot,
            camera_info("plumb_bob", 900.0, "0, 0, 0, 0, 0"),
            vec![
                "sees 0.447 mm a pixel, not the 0.3 mm",
                "mount it at 0.269 m",
            ],
        ),
        (
            "  tray_camera: { calibration: tray_camera.yaml, hieght_m: 0.4 }",
            camera_info("plumb_bob", fx, "0, 0, 0, 0, 0"),
            vec![
                "did you mean `height_m`?",
                "`tray_camera` has no `height_m`",
            ],
        ),
        (
            "  tray_camera: { calibration: nowhere.yaml, height_m: 0.4 }",
            camera_info("plumb_bob", fx, "0, 0, 0, 0, 0"),
            vec!["nowhere.yaml"],
        ),
        // #33 (14): absurd calibrations passed `check`, and the run blamed the tray.
        (
            robot,
            camera_info("plumb_bob", fx, "0, 0, 0, 0, 0").replacen(
                &format!("0, {fx}, 590"),
                "0, 13, 590",
                1,
            ),
            vec![
                "fy 13 px is no lens of a 1600×1200 camera",
                "tray_camera.yaml:",
            ],
        ),
        (
            robot,
            camera_info("plumb_bob", fx, "0, 0, 0, 0, 0").replacen(
                &format!("0, {fx}, 590"),
                "0, 1e300, 590",
                1,
            ),
            vec!["is no lens of a 1600×1200 camera"],
        ),
        (
            robot,
            camera_info("plumb_bob", fx, "0, 0, 0, 0, 0").replacen(
                &format!("0, {fx}, 590"),
                &format!("0, {}, 590", fx * 2.5),
                1,
            ),
            vec!["times as tall as wide"],
        ),
        (
            robot,
            camera_info("plumb_bob", fx, "-10, 0, 0, 0, 0"),
            vec!["the distortion folds back", "cannot be undone"],
        ),
    ] {
        let (_d, w) = ward_with_robot(robot, Some(&info));
        let e = w.map(|_| ()).unwrap_err();
        for s in want {
            assert!(e.contains(s), "{s:?} in:\n{e}");
        }
    }
}

/// Uniform draws in [0, 1) from a xorshift generator seeded with `seed`.
fn uniform_from(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The march `OccupancyGrid::ray` is defined by: from the start, step by the clearance (less
/// one and a half cells, at least half a cell) until a sample falls on a cell that is not free.
fn marched(
    g: &world::OccupancyGrid,
    clearance: &world::Clearance,
    x: f64,
    y: f64,
    a: f64,
    max: f64,
) -> f64 {
    let (s, c) = a.sin_cos();
    let res = g.resolution;
    let mut d = 0.0;
    while d < max {
        let Some(cell) = g.cell_at(x + c * d, y + s * d) else {
            return d;
        };
        let k = g.clearance_of(clearance, cell);
        if k == 0 {
            return d;
        }
        d += ((k as f64 - 1.5) * res).max(res * 0.5);
    }
    max
}

#[test]
fn a_ray_ranges_as_the_plain_march_does_even_on_cell_boundaries_and_off_the_map() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut g = world::load_map(&dir.join("maps/ward.yaml")).expect("the demo ward's map");
    let (wm, hm) = g.size_m();
    let mut uniform = uniform_from(0x9e37_79b9_7f4a_7c15);
    // A map whose origin sits off zero too: the cells' edges fall on other values.
    for origin in [g.origin, [-3.7, 1.15, 0.0]] {
        g.origin = origin;
        let clearance = g.clearance();
        let res = g.resolution;
        let mut checked = 0;
        for i in 0..60_000 {
            let (mut x, mut y) = (
                origin[0] - 1.0 + uniform() * (wm + 2.0),
                origin[1] - 1.0 + uniform() * (hm + 2.0),
            );
            // A third of the starts exactly on a cell boundary, as a multiple of the resolution.
            if i % 3 == 0 {
                x = origin[0] + (((x - origin[0]) / res) as i64) as f64 * res;
                y = origin[1] + (((y - origin[1]) / res) as i64) as f64 * res;
            }
            // Some rays straight along the grid's axes.
            let a = if i % 5 == 0 {
                (i % 4) as f64 * std::f64::consts::FRAC_PI_2
            } else {
                uniform() * std::f64::consts::TAU
            };
            let max = 0.5 + 3.0 * uniform();
            let want = marched(&g, &clearance, x, y, a, max);
            let got = g.ray(&clearance, x, y, a, max);
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "ray from ({x}, {y}) at {a} rad, up to {max} m, origin {origin:?}: {got} != {want}"
            );
            checked += usize::from(want > 0.0);
        }
        assert!(checked > 20_000, "most rays start on free cells: {checked}");
    }
}

#[test]
fn the_clearance_field_is_the_chessboard_distance_to_the_nearest_cell_not_free_or_off_the_map() {
    let mut uniform = uniform_from(0x2545_f491_4f6c_dd1d);
    for (w, h, blocked) in [
        (1, 1, 0.0),
        (1, 9, 0.0),
        (9, 1, 0.2),
        (37, 23, 0.0),
        (37, 23, 0.02),
        (40, 31, 0.1),
        (23, 37, 0.4),
        (16, 16, 1.0),
    ] {
        // Free (0), occupied (100), unknown (-1) and the uncertain values between.
        let cells: Vec<i8> = (0..w * h)
            .map(|_| {
                if uniform() >= blocked {
                    (uniform() * 50.0) as i8
                } else if uniform() < 0.5 {
                    -1
                } else {
                    50 + (uniform() * 51.0) as i8
                }
            })
            .collect();
        let g = world::OccupancyGrid::new(w, h, 0.05, [0.0, 0.0, 0.0], cells.clone());
        let clearance = g.clearance();
        for r in 0..h as i64 {
            for c in 0..w as i64 {
                // To the ring of cells just off the map, then to every cell that is not free.
                let mut want = (c + 1).min(r + 1).min(w as i64 - c).min(h as i64 - r);
                for (i, &v) in cells.iter().enumerate() {
                    if !(0..50).contains(&v) {
                        let (oc, or) = ((i % w as usize) as i64, (i / w as usize) as i64);
                        want = want.min((oc - c).abs().max((or - r).abs()));
                    }
                }
                assert_eq!(
                    i64::from(g.clearance_of(&clearance, (c as u32, r as u32))),
                    want,
                    "cell ({c}, {r}) of {w}×{h}, {blocked} blocked"
                );
            }
        }
    }
}
