//! `NAME.report.md`: the report for people, short enough to read in CI logs.

use std::fmt::Write;

use super::Report;

/// Rows of the robots table shown before eliding.
const ROBOT_ROWS: usize = 40;

/// The `## Laws` section's heading and table, a field's or a volume's.
pub(crate) fn laws_table(s: &mut String, laws: &[crate::verify::Law]) {
    let _ = writeln!(
        s,
        "## Laws\n\n| law | robot | predicted | simulated | rel. error |\n|---|---|---|---|---|"
    );
    for l in laws {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.1e} |",
            l.law,
            l.robot,
            num(l.predicted),
            num(l.simulated),
            l.rel_err
        );
    }
}

pub(crate) fn num(v: f64) -> String {
    if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        format!("{}", (v * 1e4).round() / 1e4)
    } else {
        format!("{v:.3e}")
    }
}

pub fn render(r: &Report) -> String {
    let [head, tail] = frame(r);
    let rows: Vec<(&str, bool, &str)> = r
        .expectations
        .iter()
        .map(|e| (e.text.as_str(), e.passed, e.detail.as_str()))
        .collect();
    head + &expectations(&rows) + &tail
}

/// The expectations section from (text, passed, detail) rows; empty without rows.
/// The only part of the Markdown that samples decide, so `stmc merge` renders it
/// between a partial report's [`frame`].
pub fn expectations(rows: &[(&str, bool, &str)]) -> String {
    let mut s = String::new();
    if !rows.is_empty() {
        let passed = rows.iter().filter(|e| e.1).count();
        let _ = writeln!(s, "## Expectations: {passed} of {} hold\n", rows.len());
        let _ = writeln!(s, "| | expectation | detail |\n|---|---|---|");
        for (text, passed, detail) in rows {
            let _ = writeln!(
                s,
                "| {} | `{text}` | {detail} |",
                if *passed { "pass" } else { "**FAIL**" },
            );
        }
        s.push('\n');
    }
    s
}

/// The Markdown before and after the expectations section.
pub fn frame(r: &Report) -> [String; 2] {
    let mut s = String::new();
    let f = &r.frame;
    let _ = writeln!(s, "# Field `{}`\n", r.field);
    let _ = writeln!(
        s,
        "{} × {} px of {} µm ({} × {} mm). Robots {} µm wide, {} µm/s at white.\n",
        f.width_px,
        f.height_px,
        f.pixel_um,
        num((f.extent_um[1] - f.extent_um[0]) / 1000.0),
        num((f.extent_um[3] - f.extent_um[2]) / 1000.0),
        r.robot.width_um,
        r.robot.speed_um_per_s
    );
    // The bench model, when the program gives one.
    let mut bench = Vec::new();
    if let (Some(size), Some(shape)) = (r.robot.sensor_um, r.robot.sensor_shape) {
        bench.push(format!(
            "each motor sees the mean light over a {shape} of {} µm",
            num(size)
        ));
    }
    if let Some(blur) = r.projector.blur_um {
        bench.push(format!(
            "the projector blurs by a Gaussian of σ = {} µm",
            num(blur)
        ));
    }
    if let Some(path) = &r.projector.response {
        bench.push(format!("the projector's measured response is `{path}`"));
    }
    if let Some(path) = &r.projector.flatfield {
        bench.push(format!("its measured flat field `{path}` is compensated"));
    }
    if r.projector.dither != "none" {
        bench.push(format!("gray levels are dithered ({})", r.projector.dither));
    }
    if !bench.is_empty() {
        let _ = writeln!(s, "Bench model: {}.\n", bench.join("; "));
    }
    let i = &r.intensity.stats;
    let _ = writeln!(
        s,
        "Intensity {} … {} (white = {}), {} gray levels, {} clipped, {} below the floor.\n",
        num(i.min),
        num(i.max),
        num(i.white),
        i.gray_levels_used,
        crate::units::percent(i.clipped_fraction),
        crate::units::percent(i.below_floor_fraction)
    );
    if let Some(f) = i.flatfield_clipped_fraction {
        let _ = writeln!(
            s,
            "The flat field leaves {} of the frame short of the light asked.\n",
            crate::units::percent(f)
        );
    }
    if let (Some(e), Some(g)) = (r.intensity.gradient_rms_error, r.intensity.gradient_rms) {
        let _ = writeln!(
            s,
            "Gradient the image robots read: RMS error {} white/mm against the design's RMS {} white/mm ({} points{}).\n",
            num(e),
            num(g),
            r.intensity.gradient_samples,
            match r.intensity.gradient_frames {
                0 | 1 => String::new(),
                f => format!(" over {f} frames"),
            }
        );
    }
    if !r.phases.is_empty() {
        let _ = writeln!(
            s,
            "## Phases\n\n| phase | start (s) | duration (s) | fade (s) |\n|---|---|---|---|"
        );
        for p in &r.phases {
            let _ = writeln!(
                s,
                "| {}{} | {} | {} | {} |",
                p.name,
                if p.cycle { " (cycle)" } else { "" },
                num(p.start_s),
                p.duration_s.map_or("until the end".into(), num),
                num(p.fade_s)
            );
        }
        s.push('\n');
    }
    let head = std::mem::take(&mut s);
    if !r.laws.is_empty() {
        laws_table(&mut s, &r.laws);
        s.push('\n');
    }
    if !r.robots.is_empty() {
        let _ = writeln!(
            s,
            "## Robots\n\n| id | start x, y (µm), heading (°) | on | outcome | t (s) | turned (°) | path (µm) |\n|---|---|---|---|---|---|---|"
        );
        for e in r.robots.iter().take(2 * ROBOT_ROWS) {
            let _ = writeln!(
                s,
                "| {} | {}, {}, {} | {} | {}{} | {} | {} | {} |",
                e.id,
                num(e.start.x_um),
                num(e.start.y_um),
                num(e.start.heading_deg),
                e.on,
                e.outcome,
                if e.differs { " (differs)" } else { "" },
                num(e.t_end_s),
                num(e.turned_deg),
                num(e.path_um)
            );
        }
        if r.robots.len() > 2 * ROBOT_ROWS {
            let _ = writeln!(
                s,
                "\n… and {} more robots in the JSON report.",
                (r.robots.len() - 2 * ROBOT_ROWS) / 2
            );
        }
        s.push('\n');
    }
    let visited: Vec<_> = r.robots.iter().filter(|e| !e.visits.is_empty()).collect();
    if !visited.is_empty() {
        let _ = writeln!(
            s,
            "## Visits\n\n| id | on | expectation | at (s) |\n|---|---|---|---|"
        );
        for e in visited.iter().take(2 * ROBOT_ROWS) {
            for v in &e.visits {
                let mut missed = v.missed_by_um;
                let at: Vec<String> = v
                    .at_s
                    .iter()
                    .map(|t| match (t, missed.take()) {
                        (Some(t), m) => {
                            missed = m;
                            num(*t)
                        }
                        (None, Some(d)) => format!("never (closest {} µm)", num(d)),
                        (None, None) => "never".into(),
                    })
                    .collect();
                let _ = writeln!(
                    s,
                    "| {} | {} | `{}` | {} |",
                    e.id,
                    e.on,
                    v.expectation,
                    at.join(", then ")
                );
            }
        }
        if visited.len() > 2 * ROBOT_ROWS {
            let _ = writeln!(s, "\n… and more in the JSON report.");
        }
        s.push('\n');
    }
    if !r.maps.is_empty() {
        let _ = writeln!(
            s,
            "## Maps\n\n| region | kind | vertices | accuracy | derivative span |\n|---|---|---|---|---|"
        );
        for m in &r.maps {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.1e} | {:.1e} |",
                m.region, m.kind, m.vertices, m.accuracy, m.derivative_span
            );
        }
        s.push('\n');
    }
    if !r.adjacency.is_empty() {
        let _ = writeln!(
            s,
            "## Joints\n\n| a | b | largest mismatch |\n|---|---|---|"
        );
        for j in &r.adjacency {
            let _ = writeln!(s, "| {} | {} | {:.1e} |", j.a, j.b, j.max_mismatch);
        }
        s.push('\n');
    }
    if !r.warnings.is_empty() {
        let _ = writeln!(s, "## Warnings\n");
        for w in &r.warnings {
            let _ = writeln!(s, "- {w}");
        }
        s.push('\n');
    }
    s.push_str("Paths picture: green arrived, red touched a wall, blue left the frame, orange stalled, purple still going at the time limit; a dot marks each start, a square each end; faint lines are the same robots on the 8-bit image.\n");
    [head, s]
}
