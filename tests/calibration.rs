//! The projector's measured response, flat field and dithering, end to end: what is
//! emitted, what the image robots read back, and the report's gradient figure.

mod common;

use stmc::build::Built;
use stmc::projector::Response;
use stmc::verify::image_field::ImageField;

/// The synthetic bench of examples/calibration (tests run from the package root).
const BENCH: &str = r#"projector response "examples/calibration/gamma22.csv", flatfield "examples/calibration/flat.png""#;

/// A rally field (`I = r`) on a small frame; `projector` adds settings.
fn rally(projector: &str, robot: &str) -> String {
    format!(
        "use lenses\nfield f {{\n  frame 160 x 100 px\n  pixel 5 um\n  robot width 20 um, speed 20 um/s{robot}\n  {projector}\n  rally at (30 um, -20 um)\n}}\n"
    )
}

fn received(b: &Built, program_src: &str) -> Vec<f64> {
    let program = common::compile(program_src);
    let field = &program.fields[0];
    let img = ImageField::new(field, &b.images.gray8, &b.images.calibration);
    let (w, h) = (b.raster.width, b.raster.height);
    (0..w * h).map(|k| img.pixel(k % w, k / w)).collect()
}

/// The files of examples/calibration are the laws generate.py writes: the response
/// is 0.005 + 0.995 (g/255)^2.2 normalised, the flat field 1 - 0.25 (r/r_corner)^2.
#[test]
fn the_synthetic_bench_reads_as_its_laws() {
    let src = rally(&format!("{BENCH}, white 6"), "");
    let b = common::build_first(&src);
    let cal = &b.images.calibration;
    let Response::Table(t) = &cal.response else {
        panic!("a table")
    };
    for g in 0..256 {
        let want = 0.005 + 0.995 * (g as f64 / 255.0).powf(2.2);
        // six decimals of 1500 x light in the file
        assert!((t[g] - want).abs() < 1e-9, "{g}: {} vs {want}", t[g]);
    }
    // The flat field is stretched over the frame: at pixel (i, j) of 160 x 100 it is
    // exactly the generator's pixel (the same size), so the law holds to the 16-bit
    // quantisation of the PNG.
    let flat = cal.flat.as_ref().expect("a flat field");
    let (cx, cy) = (79.5, 49.5);
    for (i, j) in [(0usize, 0usize), (79, 49), (159, 99), (40, 70), (120, 10)] {
        let r2 = (i as f64 - cx).powi(2) + (j as f64 - cy).powi(2);
        let want = 1.0 - 0.25 * r2 / (cx * cx + cy * cy);
        let max = 1.0 - 0.25 * 0.5 / (cx * cx + cy * cy); // the brightest pixel, r^2 = 0.5
        let got = flat[j * 160 + i];
        assert!(
            (got - want / max).abs() < 2.0 / 65535.0,
            "({i}, {j}): {got} vs {want}"
        );
    }
}

/// Emit through a response and a flat field, read back through them: the design is
/// recovered within one gray level wherever it is not clipped (without dithering,
/// within half a level: the emitted level is the nearest to the design's).
#[test]
fn response_and_flat_field_round_trip() {
    for dither in ["none", "diffusion", "ordered"] {
        // White 1: the brightest r (0.47 mm, in units of the 1 mm scale) over the
        // dimmest flat field (0.75) stays below it, so nothing clips; the centre is
        // below the floor.
        let src = rally(&format!("{BENCH}, white 1, dither {dither}"), "");
        let b = common::build_first(&src);
        let cal = &b.images.calibration;
        let back = received(&b, &src);
        let design = &b.raster.values;
        let mut worst: f64 = 0.0;
        let mut clipped = 0;
        for (k, &g) in b.images.gray8.iter().enumerate() {
            let f = cal.flat_at(k);
            let t = design[k] / (cal.white * f);
            if t > 1.0 || t < cal.response.floor() {
                clipped += 1;
                continue;
            }
            // What the robots read is the light of the emitted level times the flat.
            let want = cal.white * cal.response.light(f64::from(g), 255.0) * f;
            assert!((back[k] - want).abs() <= 1e-12 * want.max(1.0), "{k}");
            // The design, recovered in gray levels through the inverse response.
            let recovered = cal.response.level(back[k] / (cal.white * f), 255.0);
            let designed = cal.response.level(t, 255.0);
            worst = worst.max((recovered - designed).abs());
        }
        // Plain rounding and the ordered mask emit one of the two levels around the
        // design; diffusion may go a little further (its carried error is bounded,
        // not zero), but its means over 8 x 8 pixels (the 40 um cell) follow the
        // design closely.
        let bound = match dither {
            "none" => 0.5 + 1e-9,
            "ordered" => 1.0 + 1e-9,
            _ => 2.0,
        };
        assert!(worst <= bound, "{dither}: {worst} gray levels");
        if dither == "diffusion" {
            let (w, h) = (b.raster.width, b.raster.height);
            let mut worst_block: f64 = 0.0;
            for bj in 0..h / 8 {
                for bi in 0..w / 8 {
                    let ks: Vec<usize> = (0..64)
                        .map(|t| (bj * 8 + t / 8) * w + bi * 8 + t % 8)
                        .collect();
                    if ks
                        .iter()
                        .any(|&k| design[k] / (cal.white * cal.flat_at(k)) < 0.05)
                    {
                        continue;
                    }
                    let got: f64 = ks.iter().map(|&k| back[k]).sum::<f64>() / 64.0;
                    let want: f64 = ks.iter().map(|&k| design[k]).sum::<f64>() / 64.0;
                    // in units of the local level step
                    let k = ks[27];
                    let f = cal.flat_at(k);
                    let g = cal.response.level(design[k] / (cal.white * f), 255.0);
                    let step = cal.white
                        * f
                        * (cal.response.light(g + 0.5, 255.0) - cal.response.light(g - 0.5, 255.0));
                    worst_block = worst_block.max((got - want).abs() / step);
                }
            }
            eprintln!(
                "diffusion: worst pixel {worst} levels, worst 8 x 8 mean {worst_block} levels"
            );
            assert!(worst_block <= 0.1, "{worst_block}");
        }
        assert!(worst > 0.1, "{dither}: quantisation must show ({worst})");
        // Only the few pixels around the rally's centre are below the floor.
        assert!(clipped < 10, "{dither}: {clipped}");
        assert_eq!(b.images.stats.flatfield_clipped_fraction, Some(0.0));
    }
}

/// Where the design asks more than the flat field lets through, the build clips,
/// reports the fraction and warns.
#[test]
fn a_design_the_flat_field_cannot_deliver_clips_and_warns() {
    let src = rally(&format!("{BENCH}, white max"), "");
    let b = common::build_first(&src);
    let f = b
        .images
        .stats
        .flatfield_clipped_fraction
        .expect("a flat field");
    // Count it independently: pixels at most white whose light asked exceeds 1.
    let cal = &b.images.calibration;
    let n = b
        .raster
        .values
        .iter()
        .enumerate()
        .filter(|&(k, &i)| i <= cal.white && i / (cal.white * cal.flat_at(k)) > 1.0 + 1e-12)
        .count();
    assert!(n > 0);
    assert_eq!(f, n as f64 / b.raster.values.len() as f64);
    let w: Vec<_> = b
        .warnings
        .iter()
        .filter(|d| d.code == Some(stmc::diagnostic::Code::FlatfieldClipped))
        .collect();
    assert_eq!(w.len(), 1, "{:?}", b.warnings);
    // As the terminal shows it.
    let mut sources = stmc::source::Sources::new();
    let out = stmc::resolve::resolve_bytes(
        &mut sources,
        "rally.stm",
        None,
        src.clone().into_bytes(),
        &stmc::resolve::SearchPath::default(),
    );
    let built = stmc::build::build_field(&out.program, &out.program.fields[0], &|| {}).unwrap();
    let clipped: Vec<_> = built
        .warnings
        .into_iter()
        .filter(|d| d.code == Some(stmc::diagnostic::Code::FlatfieldClipped))
        .collect();
    insta::assert_snapshot!(common::render(&clipped, &sources));
    assert!(
        b.report
            .to_json()
            .contains("\"flatfield_clipped_fraction\"")
    );
    // Those pixels show gray 255.
    for (k, &i) in b.raster.values.iter().enumerate() {
        if i <= cal.white && i / (cal.white * cal.flat_at(k)) > 1.0 + 1e-9 {
            assert_eq!(b.images.gray8[k], 255);
        }
    }
}

/// A constant field, dithered: the mean light delivered over its N pixels is the
/// design's to 1/(255 sqrt N) of white (diffusion); to 1/128 of the level step on
/// whole 8 x 8 tiles of the Bayer mask (ordered). Two builds give the same bytes.
#[test]
fn dithered_constant_fields_deliver_their_mean_and_are_deterministic() {
    // Whites that put the field about half-way between two levels.
    for (gamma, white) in [("gamma 1", "2.0158"), ("gamma 2.2, floor 0.01", "1.37")] {
        for dither in ["diffusion", "ordered"] {
            let src = format!(
                "field f {{\n  frame 64 x 48 px\n  pixel 5 um\n  background 1\n  projector {gamma}, white {white}, dither {dither}\n}}\n"
            );
            let b = common::build_first(&src);
            let again = common::build_first(&src);
            let field = &common::compile(&src).fields[0];
            assert_eq!(b.encode(field), again.encode(field), "{dither}");
            let cal = &b.images.calibration;
            let n = b.images.gray8.len() as f64;
            let q = 1.0 / cal.white;
            let mean = b
                .images
                .gray8
                .iter()
                .map(|&g| cal.response.light(f64::from(g), 255.0))
                .sum::<f64>()
                / n;
            let levels: std::collections::BTreeSet<u8> = b.images.gray8.iter().copied().collect();
            assert_eq!(levels.len(), 2, "{dither}: {levels:?}");
            let g0 = cal.response.level(q, 255.0).floor();
            let step = cal.response.light(g0 + 1.0, 255.0) - cal.response.light(g0, 255.0);
            let bound = match dither {
                "diffusion" => 1.0 / (255.0 * n.sqrt()),
                _ => step / 128.0,
            };
            assert!(
                (mean - q).abs() <= bound,
                "{gamma} {dither}: {} > {bound}",
                (mean - q).abs()
            );
            // Plain rounding misses by a good part of a level.
            let plain = cal
                .response
                .light(cal.response.level(q, 255.0).round(), 255.0);
            assert!((plain - q).abs() > 5.0 * bound, "{gamma}: {plain} vs {q}");
        }
    }
}

/// On a slowly varying field plain rounding bands: the gradient a 40 um cell reads
/// is a staircase. Diffusion spreads the steps as fine noise the cell averages out,
/// so the report's gradient error drops; ordered dithering too. And the figure is
/// made of the reading the robots use: finer pixels give a smaller error.
#[test]
fn dithering_lowers_the_gradient_error_on_a_slowly_varying_field() {
    let err = |dither: &str, pixel: &str, frame: &str| {
        let src = format!(
            "use lenses\nfield f {{\n  frame {frame} px\n  pixel {pixel}\n  robot width 20 um, speed 20 um/s, sensor 40 um\n  projector dither {dither}\n  rally at (0, 0)\n}}\n"
        );
        let b = common::build_first(&src);
        let r = &b.report.intensity;
        assert!(r.gradient_samples > 1000, "{}", r.gradient_samples);
        (
            r.gradient_rms_error.unwrap(),
            r.gradient_rms.unwrap(),
            b.images.calibration.white,
        )
    };
    let (none, design, white) = err("none", "5 um", "320 x 200");
    let (diffusion, _, _) = err("diffusion", "5 um", "320 x 200");
    let (ordered, _, _) = err("ordered", "5 um", "320 x 200");
    // The rally's |grad I| is the same everywhere (I = r / scale): the design figure
    // is |grad I| / white, less only near the centre, where the cell's mean of r
    // is not r.
    let model = common::field_model(
        "use lenses\nfield f {\n  frame 320 x 200 px\n  pixel 5 um\n  rally at (0, 0)\n}\n",
    );
    let (_, g) = model.intensity_grad([400.0, 100.0]);
    let exact = g[0].hypot(g[1]) / white * 1e3;
    assert!(
        design <= exact * (1.0 + 1e-9) && design > 0.99 * exact,
        "{design} vs {exact}"
    );
    eprintln!(
        "gradient error, white/mm: none {none}, diffusion {diffusion}, ordered {ordered}; design {design}"
    );
    assert!(diffusion < 0.75 * none, "{diffusion} vs {none}");
    assert!(ordered < none, "{ordered} vs {none}");
    // Finer pixels (same frame in mm) quantise the same field more finely.
    let (fine, _, _) = err("none", "2.5 um", "640 x 400");
    assert!(fine < none, "{fine} vs {none}");
}
