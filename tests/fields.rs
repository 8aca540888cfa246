//! Fields and images: profiles read back from the 16-bit image match the lens
//! formulas, gradients are exact, adjacency is enforced, outputs are deterministic.

mod common;

use stmc::build::{Built, build_field};
use stmc::png::{self, Pixels};

fn build(src: &str) -> Built {
    common::build_first(src)
}

/// Decode the emitted 16-bit PNG back to gray levels.
fn decode16(b: &Built) -> Vec<u16> {
    let bytes = png::encode(
        b.raster.width,
        b.raster.height,
        Pixels::Gray16(&b.images.gray16),
    );
    image::load_from_memory(&bytes)
        .unwrap()
        .to_luma16()
        .into_raw()
}

/// Index read back from the 16-bit image at pixel (i, j), with its quantisation bound.
fn index_from_image(b: &Built, g16: &[u16], i: usize, j: usize, background: f64) -> (f64, f64) {
    let g = f64::from(g16[j * b.raster.width + i]);
    let cal = &b.images.calibration;
    let intensity = cal.intensity(g, 65535.0);
    let n = background / intensity;
    // Half a gray step in intensity, as a bound on n (dn = n dI / I), plus rounding slack.
    let di = 0.5 * cal.white / 65535.0;
    (n, n * di / intensity * 1.0001 + 1e-12)
}

/// Independent closed forms of the library's metrics (docs/physics.md §4).
fn eaton_closed(r: f64) -> f64 {
    (2.0 / r - 1.0).sqrt()
}

struct Case {
    name: &'static str,
    placement: &'static str,
    /// Index at lens-local (x, y) in units of the radius.
    n: fn(f64, f64) -> f64,
    lens: bool,
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "fisheye",
            placement: "orbit at (0, 0) scale 1 mm",
            n: |x, y| 2.0 / (1.0 + x * x + y * y),
            lens: false,
        },
        Case {
            name: "grin",
            placement: "oscillate with gradient 0.5 at (0, 0) scale 1 mm",
            n: |_, y| 1.0 - 0.5 * y * y / 2.0,
            lens: false,
        },
        Case {
            name: "proportional",
            placement: "rally at (0, 0) scale 1 mm",
            n: |x, y| 1.0 / (x * x + y * y).sqrt(),
            lens: false,
        },
        Case {
            name: "kim",
            placement: "lens l: turn 90 deg in kim lens at (0, 0) radius 1 mm",
            n: |x, y| {
                let r = (x * x + y * y).sqrt();
                if r >= 1.0 {
                    1.0
                } else {
                    (2.0 / r - 1.0).powf(
                        0.5 * std::f64::consts::PI
                            / (0.5 * std::f64::consts::PI + std::f64::consts::PI),
                    )
                }
            },
            lens: true,
        },
        Case {
            name: "retroreflector",
            placement: "lens l: retroreflect in lens at (0, 0) radius 1 mm",
            n: |x, y| {
                let r = (x * x + y * y).sqrt();
                if r >= 1.0 { 1.0 } else { eaton_closed(r) }
            },
            lens: true,
        },
        Case {
            name: "eaton 180",
            placement: "lens l: turn 180 deg in lens at (0, 0) radius 1 mm",
            n: |x, y| {
                let r = (x * x + y * y).sqrt();
                if r >= 1.0 { 1.0 } else { eaton_closed(r) }
            },
            lens: true,
        },
        Case {
            name: "eaton 90",
            placement: "lens l: turn 90 deg in lens at (0, 0) radius 1 mm",
            n: |x, y| {
                // n^4 r = 2 n - r n^4 ... solve r = 2 n / (1 + n^4) for n >= 1 by bisection.
                let r = (x * x + y * y).sqrt();
                if r >= 1.0 {
                    return 1.0;
                }
                let (mut lo, mut hi) = (1.0f64, 1e6f64);
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if 2.0 * mid / (1.0 + mid.powi(4)) > r {
                        lo = mid
                    } else {
                        hi = mid
                    }
                }
                0.5 * (lo + hi)
            },
            lens: true,
        },
        Case {
            name: "luneburg",
            placement: "lens l: focus in lens at (0, 0) radius 1 mm",
            n: |x, y| {
                let r2 = x * x + y * y;
                if r2 >= 1.0 { 1.0 } else { (2.0 - r2).sqrt() }
            },
            lens: true,
        },
    ]
}

#[test]
fn profiles_read_back_from_16_bit_images_match_the_formulas() {
    for c in cases() {
        // Pixel 10 um, 300 x 300 px: the frame spans +-1.5 mm, centred on the origin.
        let src = format!(
            "use lenses\nfield f {{\n frame 300 x 300 px\n pixel 10 um\n {}\n}}\n",
            c.placement
        );
        let b = build(&src);
        let g16 = decode16(&b);
        let mut checked = 0;
        for j in (0..300).step_by(7) {
            for i in (0..300).step_by(3) {
                let x = (-1500.0 + (i as f64 + 0.5) * 10.0) / 1000.0;
                let y = (1500.0 - (j as f64 + 0.5) * 10.0) / 1000.0;
                let want = (c.n)(x, y);
                // Stay off the rim, where a pixel centre may sit on either side of r = 1.
                let r = (x * x + y * y).sqrt();
                if c.lens && (r - 1.0).abs() < 0.02 {
                    continue;
                }
                let (got, tol) = index_from_image(&b, &g16, i, j, 1.0);
                assert!(
                    (got - want).abs() <= tol,
                    "{}: at ({x}, {y}) n = {got}, formula {want}, tolerance {tol}",
                    c.name
                );
                checked += 1;
            }
        }
        assert!(checked > 3000, "{}: {checked}", c.name);
    }
}

#[test]
fn gradients_are_exact_on_every_library_metric() {
    for c in cases() {
        let src = format!(
            "use lenses\nfield f {{\n frame 100 x 100 px\n pixel 30 um\n {}\n}}\n",
            c.placement
        );
        let b = build(&src);
        let mut checked = 0;
        for k in 0..400 {
            // Points spread over the lens, away from its centre and rim.
            let a = k as f64 * 2.399963;
            let rho = 0.05 + 0.9 * ((k as f64 + 0.5) / 400.0);
            let p = [1000.0 * rho * a.cos(), 1000.0 * rho * a.sin()];
            if c.name == "grin" && (p[1] / 1000.0).abs() > 1.5 {
                continue;
            }
            let (i0, g) = b.model.intensity_grad(p);
            assert!((i0 - b.model.intensity(p)).abs() <= 1e-14 * i0.abs().max(1.0));
            for axis in 0..2 {
                let h = 1e-3; // µm; the fields vary on mm scales
                let mut a = p;
                let mut z = p;
                a[axis] += h;
                z[axis] -= h;
                let fd = (b.model.intensity(a) - b.model.intensity(z)) / (2.0 * h);
                let scale = g[0].abs().max(g[1].abs()).max(1e-6);
                assert!(
                    (g[axis] - fd).abs() <= 1e-7 * scale,
                    "{}: at {p:?} d/d{axis} = {}, central difference {fd}",
                    c.name,
                    g[axis]
                );
            }
            checked += 1;
        }
        assert!(checked > 300);
    }
}

#[test]
fn joined_lenses_of_turn180_meet_seamlessly() {
    let src = std::fs::read_to_string("examples/turn180.stm").unwrap();
    let b = build(&src);
    assert_eq!(b.joints.len(), 3, "{:?}", b.joints);
    let pair = b
        .joints
        .iter()
        .find(|j| j.a == "a" && j.b == "b")
        .expect("a touches b");
    assert!(pair.max_mismatch <= 1e-12, "{pair:?}");
    for j in &b.joints {
        assert!(j.max_mismatch <= 1e-12, "{j:?}");
    }
}

#[test]
fn build_failures_have_diagnostics() {
    insta::glob!("build_ui/*.stm", |path| {
        let rel = common::relative(path);
        let (out, sources) = common::resolve(rel);
        assert!(
            !out.has_errors(),
            "{}",
            common::render(&out.diagnostics, &sources)
        );
        let errors = build_field(&out.program, &out.program.fields[0], &|| {})
            .err()
            .expect("the build must fail");
        insta::assert_snapshot!(common::render(&errors, &sources));
    });
}

/// A volume's build errors (joints, the box) are snapshots, and `check_volume`
/// (what `stmc check` runs) finds exactly them.
#[test]
fn volume_build_errors_are_snapshots() {
    insta::glob!("build_ui_volume/*.stm", |path| {
        let rel = common::relative(path);
        let (out, sources) = common::resolve(rel);
        assert!(
            !out.has_errors(),
            "{}",
            common::render(&out.diagnostics, &sources)
        );
        let v = &out.program.volumes[0];
        let errors = stmc::build::volume::build_volume(&out.program, v)
            .err()
            .expect("the build must fail");
        let checked = stmc::build::volume::check_volume(&out.program, v);
        let text = common::render(&errors, &sources);
        assert_eq!(common::render(&checked, &sources), text);
        insta::assert_snapshot!(text);
    });
}

/// `check_field` (what `stmc check` runs) stops on exactly the errors `build_field` does.
#[test]
fn check_field_finds_what_build_finds() {
    insta::glob!("build_ui/*.stm", |path| {
        let rel = common::relative(path);
        let (out, sources) = common::resolve(rel);
        let field = &out.program.fields[0];
        let built = build_field(&out.program, field, &|| {})
            .err()
            .expect("the build must fail");
        let checked = stmc::build::check_field(&out.program, field);
        assert_eq!(
            common::render(&checked, &sources),
            common::render(&built, &sources),
            "{}",
            rel.display()
        );
    });
}

/// FNV-1a over the decoded pixels: a change of one gray level shows.
fn hash(data: impl IntoIterator<Item = u8>) -> u64 {
    data.into_iter().fold(0xcbf29ce484222325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x100000001b3)
    })
}

/// The examples whose outputs are compared between 1 and 4 threads (in
/// `example_images_are_snapshots`).
const THREAD_CHECKED: [&str; 2] = ["maze.stm", "sorter.stm"];

#[test]
fn example_images_are_snapshots() {
    insta::glob!(
        concat!(env!("CARGO_MANIFEST_DIR"), "/examples"),
        "*.stm",
        |path| {
            let rel = common::relative(path);
            let (out, _) = common::resolve(rel);
            let mut text = String::new();
            // Robots run in parallel, each with its own starting guesses for the
            // regions' inverse maps (`verify::scene::Tracked`) and one shared lazily
            // built table (`verify::tabulated`): every output must be the same bytes
            // on 1 thread and on 4. Maze and sorter (fields through conformal maps)
            // are built both ways here, rather than once more in a test of their own.
            let name = rel.file_name().and_then(|n| n.to_str()).unwrap_or("");
            let threads: &[usize] = if THREAD_CHECKED.contains(&name) {
                &[1, 4]
            } else {
                &[0]
            };
            for field in &out.program.fields {
                let builds: Vec<Built> = threads
                    .iter()
                    .map(|&n| {
                        rayon::ThreadPoolBuilder::new()
                            .num_threads(n)
                            .build()
                            .unwrap()
                            .install(|| {
                                assert!(n == 0 || rayon::current_num_threads() == n);
                                build_field(&out.program, field, &|| {})
                                    .unwrap_or_else(|_| panic!("{} builds", rel.display()))
                            })
                    })
                    .collect();
                let b = &builds[0];
                if let [one, four] = builds.as_slice() {
                    let names = ["png", "16.png", "report.json", "report.md", "paths.png"];
                    for ((x, y), ext) in one.encode(field).iter().zip(four.encode(field)).zip(names)
                    {
                        assert!(!x.is_empty(), "{name}: {}.{ext} is empty", field.name);
                        assert!(
                            *x == y,
                            "{name}: {}.{ext} differs between 1 and 4 threads",
                            field.name
                        );
                    }
                }
                let g8 = png::encode(
                    b.raster.width,
                    b.raster.height,
                    Pixels::Gray8(&b.images.gray8),
                );
                let g16 = png::encode(
                    b.raster.width,
                    b.raster.height,
                    Pixels::Gray16(&b.images.gray16),
                );
                let d8 = image::load_from_memory(&g8).unwrap().to_luma8().into_raw();
                let d16 = image::load_from_memory(&g16)
                    .unwrap()
                    .to_luma16()
                    .into_raw();
                let mut hist = [0usize; 8];
                for g in &d8 {
                    hist[(*g / 32) as usize] += 1;
                }
                // The examples state the paper's claims: every one must hold.
                for e in &b.verification.expectations {
                    assert!(
                        e.passed,
                        "{}: field {}: `{}` fails: {}",
                        rel.display(),
                        field.name,
                        e.text,
                        e.detail
                    );
                }
                let files = b.encode(field);
                let paths = image::load_from_memory(&files[4])
                    .unwrap()
                    .to_rgb8()
                    .into_raw();
                text += &format!(
                    "field {}\n8-bit pixels fnv1a {:016x}\n16-bit pixels fnv1a {:016x}\npaths picture pixels fnv1a {:016x}\nhistogram by 32 levels {:?}\n{}\n{}",
                    field.name,
                    hash(d8.iter().copied()),
                    hash(d16.iter().flat_map(|v| v.to_le_bytes())),
                    hash(paths),
                    hist,
                    b.report.to_json(),
                    String::from_utf8_lossy(&files[3])
                );
                // A field in time: every frame as written, and the sequence's index.
                if let Some(seq) = &b.sequence {
                    let frames = |deep: bool| -> u64 {
                        hash(seq.distinct.image_of.iter().flat_map(|&k| {
                            let png = if deep {
                                seq.frames.png16(k)
                            } else {
                                seq.frames.png8(k)
                            };
                            let img = image::load_from_memory(&png).unwrap();
                            if deep {
                                img.to_luma16()
                                    .into_raw()
                                    .into_iter()
                                    .flat_map(|v| v.to_le_bytes())
                                    .collect::<Vec<u8>>()
                            } else {
                                img.to_luma8().into_raw()
                            }
                        }))
                    };
                    text += &format!(
                        "{} frames ({} distinct images)\n8-bit frames fnv1a {:016x}\n16-bit frames fnv1a {:016x}\n{}",
                        seq.specs.len(),
                        seq.frames.len(),
                        frames(false),
                        frames(true),
                        seq.index.to_json()
                    );
                }
            }
            for vol in &out.program.volumes {
                let b = stmc::build::volume::build_volume(&out.program, vol)
                    .unwrap_or_else(|_| panic!("{} builds", rel.display()));
                // The examples state the paper's claims: every one must hold.
                for e in &b.report.expectations {
                    assert!(
                        e.passed,
                        "{}: volume {}: `{}` fails: {}",
                        rel.display(),
                        vol.name,
                        e.text,
                        e.detail
                    );
                }
                let (files, folders) = b.encode(vol);
                let slices: Vec<u16> = folders[0]
                    .1
                    .iter()
                    .flat_map(|(_, png)| {
                        image::load_from_memory(png).unwrap().to_luma16().into_raw()
                    })
                    .collect();
                assert_eq!(
                    slices.len(),
                    vol.size_vox.iter().map(|&n| n as usize).product::<usize>()
                );
                let paths = image::load_from_memory(&files[3].1)
                    .unwrap()
                    .to_rgb8()
                    .into_raw();
                text += &format!(
                    "volume {}\n{} slices, 16-bit voxels fnv1a {:016x}\npaths picture pixels fnv1a {:016x}\n{}\n{}\n{}",
                    vol.name,
                    folders[0].1.len(),
                    hash(slices.iter().flat_map(|v| v.to_le_bytes())),
                    hash(paths),
                    String::from_utf8_lossy(&files[0].1),
                    String::from_utf8_lossy(&files[1].1),
                    String::from_utf8_lossy(&files[2].1)
                );
            }
            insta::assert_snapshot!(&text);
        }
    );
}

#[test]
fn building_twice_gives_identical_bytes() {
    let dir = std::env::temp_dir().join(format!("stmc-determinism-{}", std::process::id()));
    let src = std::fs::read_to_string("examples/eaton_vs_kim.stm").unwrap();
    let program = common::compile(&src);
    let field = &program.fields[0];
    let first = build(&src).write(field, &dir.join("1")).unwrap();
    let second = build(&src).write(field, &dir.join("2")).unwrap();
    for (a, b) in first.iter().zip(&second) {
        assert_eq!(
            std::fs::read(a).unwrap(),
            std::fs::read(b).unwrap(),
            "{}",
            a.display()
        );
    }
    // No temporary files are left behind.
    for d in ["1", "2"] {
        let names: Vec<_> = std::fs::read_dir(dir.join(d))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 5, "{names:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn robots_leave_a_region_through_its_open_side() {
    let src = "field f {
  frame 300 x 200 px
  pixel 10 um
  origin bottom left
  region box {
    boundary polygon (0.5, 0.5) (2.5, 0.5) (2.5, 1.5) (0.5, 1.5) mm
    exit east: side 1
  }
  verify out {
    robot at (1 mm, 1 mm) heading 0 deg for 2000 s
    expect leaves by east
  }
  verify wall {
    robot at (1 mm, 1 mm) heading 180 deg for 2000 s
    expect none leaves by east
    expect no wall contact
  }
}";
    let b = build(src);
    let e = &b.verification.expectations;
    assert!(e[0].passed, "{e:?}");
    assert!(e[1].passed, "{e:?}");
    assert!(
        !e[2].passed,
        "the robot heading west must touch the west wall: {e:?}"
    );
    let out = &b.verification.robots[0];
    assert_eq!(stmc::verify::run::outcome_name(out.field.outcome), "exited");
    assert!(
        (out.field.end.x - 2500.0).abs() < 1e-3 && (out.field.end.y - 1000.0).abs() < 1e-3,
        "{:?}",
        out.field.end
    );
    let west = &b.verification.robots[1];
    assert_eq!(stmc::verify::run::outcome_name(west.field.outcome), "wall");
}

/// `arrive` without `of` when the rally sits at a `virtual` point of a region: the
/// target is that point carried through the region's map, `f(w)`, and the robots
/// arrive there. Robots started at it are refused (they would arrive at t = 0).
#[test]
fn arrive_at_a_virtual_rally_targets_its_mapped_point() {
    let src = |start: &str| {
        format!(
            "use lenses
field f {{
  frame 500 x 500 px
  pixel 5 um
  robot width 20 um, speed 20 um/s
  region r {{
    boundary polygon (-1, -1) (1.2, -0.8) (0.9, 1) (-0.6, 1.1) mm
    rally at virtual (0.2, -0.1)
  }}
  verify {{
    robots 3 at {start} heading -30 deg spread 20 deg for 2000 s
    expect all arrive within 50 um
  }}
}}"
        )
    };
    let program = common::compile(&src("(-0.5, 0.5) mm"));
    let field = &program.fields[0];
    let e = &field.verifies[0].expects[0];
    assert_eq!(e.virtual_target, Some((0, [0.2, -0.1])));
    let b = build_field(&program, field, &|| {}).expect("builds");
    let mapped = stmc::place::targets::mapped(field, &b.model);
    let stmc::resolve::program::ExpectKind::Arrive { target, .. } =
        mapped.verifies[0].expects[0].kind
    else {
        panic!("an arrive expectation");
    };
    // Independently of the forward map: the inverse map takes the target back to w.
    let w = b.model.regions[0]
        .map
        .inverse(num_complex::Complex64::new(target[0], target[1]))
        .expect("the target is inside the region");
    assert!(
        (w.re - 0.2).abs() < 1e-9 && (w.im + 0.1).abs() < 1e-9,
        "w({target:?}) = {w}"
    );
    assert!(
        b.verification.expectations[0].passed,
        "{:?}",
        b.verification.expectations
    );
    assert_eq!(b.verification.robots.len(), 3);
    for r in &b.verification.robots {
        assert_eq!(stmc::verify::run::outcome_name(r.field.outcome), "arrived");
        let d = (r.field.end.x - target[0]).hypot(r.field.end.y - target[1]);
        assert!(
            d <= 50.0 + 1e-6,
            "robot {} ends {d} um from the target",
            r.id
        );
    }
    // Started at the mapped target: refused, as a frame target would be.
    let at = format!("({}, {}) um", target[0], target[1]);
    let program = common::compile(&src(&at));
    let errors = build_field(&program, &program.fields[0], &|| {})
        .err()
        .expect("robots at the target are refused");
    assert!(
        errors
            .iter()
            .any(|d| d.code == Some(stmc::diagnostic::Code::ArrivedAtStart)),
        "{errors:?}"
    );
    let checked = stmc::build::check_field(&program, &program.fields[0]);
    assert_eq!(checked.len(), errors.len());
}
