//! What the frame must hold for a build to mean anything: robots start and
//! targets lie inside the frame, in light; lenses and regions lie (at least partly)
//! inside it; regions do not overlap; and some pixel shows light at all.
//!
//! Lenses only partly inside the frame are warnings, reported with the image
//! ([`partly_outside`]); everything else here is an error.

use crate::diagnostic::{Code, Diagnostic};
use crate::geometry::signed_distance;
use crate::place::FieldModel;
use crate::resolve::program::{ExpectKind, Field, Footprint, Placed, Region};
use crate::units::show;

pub fn check(field: &Field, model: &FieldModel) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    starts_and_targets(field, model, &mut out);
    lenses_and_regions(field, &mut out);
    overlapping_regions(field, &mut out);
    black_image(field, model, &mut out);
    // A virtual rally's target is known only now that it is mapped: robots that
    // start there would arrive at t = 0 (the resolver asks this of the others).
    for v in &field.verifies {
        for e in v.expects.iter().filter(|e| e.virtual_target.is_some()) {
            out.extend(crate::resolve::met_at_start(v, e));
        }
    }
    out
}

/// The checks of [`check`] that hold for every frame of a field that varies in
/// time: lenses and regions in the frame, regions apart, some light. Where robots
/// start and whether they start at their target are about `t = 0` only: [`check`]
/// runs on the field at 0.
pub fn check_shown(field: &Field, model: &FieldModel) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    lenses_and_regions(field, &mut out);
    overlapping_regions(field, &mut out);
    black_image(field, model, &mut out);
    out
}

/// Whether an intensity is light a robot can move in: finite and positive (an
/// infinite intensity is an index of 0, a negative or NaN one a negative or
/// undefined index).
pub fn shows_light(i: f64) -> bool {
    i.is_finite() && i > 0.0
}

fn in_frame(field: &Field, p: [f64; 2]) -> bool {
    let [x0, x1, y0, y1] = field.extent_um;
    (x0..=x1).contains(&p[0]) && (y0..=y1).contains(&p[1])
}

fn point(p: [f64; 2]) -> String {
    format!("({}, {}) um", show(p[0]), show(p[1]))
}

fn frame_text(field: &Field) -> String {
    let [x0, x1, y0, y1] = field.extent_um;
    format!(
        "the frame spans x {} … {} um, y {} … {} um",
        show(x0),
        show(x1),
        show(y0),
        show(y1)
    )
}

fn starts_and_targets(field: &Field, model: &FieldModel, out: &mut Vec<Diagnostic>) {
    let in_region = |p: [f64; 2]| {
        model.regions.is_empty() || model.regions.iter().any(|r| r.clearance(p) > 0.0)
    };
    for v in &field.verifies {
        for g in &v.groups {
            let outside: Vec<[f64; 2]> = g
                .starts
                .iter()
                .map(|s| [s.x, s.y])
                .filter(|&p| !in_frame(field, p))
                .collect();
            if let Some(&first) = outside.first() {
                out.push(
                    Diagnostic::error(
                        Code::StartOutsideFrame,
                        format!(
                            "{} of {} robots start outside the frame",
                            outside.len(),
                            g.starts.len()
                        ),
                    )
                    .label(g.span, format!("{} is outside", point(first)))
                    .help(format!(
                        "{}; a robot outside it has left the frame at t = 0",
                        frame_text(field)
                    )),
                );
                continue;
            }
            // Where the field shows no light a robot never moves (and where the index
            // is 0 it would move infinitely fast). Starts outside every region are
            // `stm::outside::robots`.
            let dark: Vec<([f64; 2], f64)> = g
                .starts
                .iter()
                .map(|s| [s.x, s.y])
                .filter(|&p| in_region(p))
                .map(|p| (p, model.intensity(p)))
                .filter(|&(_, i)| !shows_light(i))
                .collect();
            if let Some(&(p, i)) = dark.first() {
                let what = if i == 0.0 {
                    "the intensity is 0".to_string()
                } else if i == f64::INFINITY {
                    "the index is 0".to_string()
                } else if i.is_nan() {
                    "the index is undefined".to_string()
                } else {
                    format!("the index is negative (intensity {})", show(i))
                };
                out.push(
                    Diagnostic::error(
                        Code::StartInDark,
                        format!(
                            "{} of {} robots start where the field shows no light",
                            dark.len(),
                            g.starts.len()
                        ),
                    )
                    .label(g.span, format!("at {} {what}", point(p)))
                    .help("a robot moves at a speed proportional to the light it sees: start it where the intensity is positive"),
                );
            }
        }
        for e in &v.expects {
            if let ExpectKind::Arrive { target, .. } = e.kind
                && !in_frame(field, target)
            {
                out.push(
                    Diagnostic::error(
                        Code::TargetOutsideFrame,
                        "the target lies outside the frame",
                    )
                    .label(e.span, format!("{} cannot be reached", point(target)))
                    .help(format!(
                        "{}; a robot leaves the frame before it gets there",
                        frame_text(field)
                    )),
                );
            }
        }
    }
}

/// How much of a placement or region's bounding box lies inside the frame:
/// `None` when it has no bounded footprint.
enum Cover {
    Inside,
    Partly,
    Outside,
}

fn lens_cover(field: &Field, p: &Placed) -> Option<Cover> {
    if p.centre_is_virtual {
        return None;
    }
    let Footprint::Disk(c) = p.footprint else {
        return None;
    };
    let reach = c * p.size;
    let [x0, x1, y0, y1] = field.extent_um;
    // Distance from the centre to the frame (0 inside), and whether the disk fits.
    let dx = (x0 - p.centre[0]).max(p.centre[0] - x1).max(0.0);
    let dy = (y0 - p.centre[1]).max(p.centre[1] - y1).max(0.0);
    Some(if dx.hypot(dy) >= reach {
        Cover::Outside
    } else if p.centre[0] - reach >= x0
        && p.centre[0] + reach <= x1
        && p.centre[1] - reach >= y0
        && p.centre[1] + reach <= y1
    {
        Cover::Inside
    } else {
        Cover::Partly
    })
}

fn region_cover(field: &Field, r: &Region) -> Cover {
    // Inside or partly inside both count as shown.
    let [x0, x1, y0, y1] = field.extent_um;
    let inside = r.polygon.iter().filter(|&&v| in_frame(field, v)).count();
    if inside == r.polygon.len() {
        return Cover::Inside;
    }
    let (mut bx0, mut bx1, mut by0, mut by1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for v in &r.polygon {
        bx0 = bx0.min(v[0]);
        bx1 = bx1.max(v[0]);
        by0 = by0.min(v[1]);
        by1 = by1.max(v[1]);
    }
    let frame_corners = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
    let overlaps_box = bx0 < x1 && bx1 > x0 && by0 < y1 && by1 > y0;
    let touches = inside > 0
        || frame_corners
            .iter()
            .any(|&c| signed_distance(&r.polygon, c) > 0.0)
        || (overlaps_box && edges_cross(&r.polygon, &frame_corners));
    if touches {
        Cover::Partly
    } else {
        Cover::Outside
    }
}

fn lenses_and_regions(field: &Field, out: &mut Vec<Diagnostic>) {
    for p in &field.placements {
        if let Some(Cover::Outside) = lens_cover(field, p) {
            out.push(
                Diagnostic::error(
                    Code::OutsideFrame,
                    format!(
                        "lens `{}` lies wholly outside the frame",
                        p.name.as_deref().unwrap_or(&p.text)
                    ),
                )
                .label(p.span, "the projector never shows it")
                .help(frame_text(field)),
            );
        }
    }
    for r in &field.regions {
        if let Cover::Outside = region_cover(field, r) {
            out.push(
                Diagnostic::error(
                    Code::OutsideFrame,
                    format!("region `{}` lies wholly outside the frame", r.name),
                )
                .label(r.span, "the projector never shows it")
                .help(frame_text(field)),
            );
        }
    }
}

/// Warnings for lenses that the frame cuts (shown with the image): a robot crosses
/// only part of such a lens, so what the lens does (its law) no longer holds. A
/// region may run beyond the frame (a corridor entered from outside it, like the
/// sorter's stem), so only a region wholly outside is a problem (an error).
pub fn partly_outside(field: &Field) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    for p in &field.placements {
        if let Some(Cover::Partly) = lens_cover(field, p) {
            out.push(
                Diagnostic::warning(
                    Code::PartlyOutsideFrame,
                    format!(
                        "lens `{}` lies partly outside the frame",
                        p.name.as_deref().unwrap_or(&p.text)
                    ),
                )
                .label(p.span, "the frame cuts its footprint")
                .help(format!(
                    "{}; robots leave the frame before they cross the rest of it",
                    frame_text(field)
                )),
            );
        }
    }
    for r in &field.regions {
        for e in &r.exits {
            let n = r.polygon.len();
            let (a, b) = (r.polygon[e.side % n], r.polygon[(e.side + 1) % n]);
            if !segment_meets_frame(field, a, b) {
                out.push(
                    Diagnostic::warning(
                        Code::ExitOutsideFrame,
                        format!(
                            "exit `{}` of region `{}` lies outside the frame",
                            e.name, r.name
                        ),
                    )
                    .label(e.span, "no robot reaches it")
                    .help(format!(
                        "{}; a robot leaves the frame before it comes to this side, so `leaves by {}` cannot hold",
                        frame_text(field),
                        e.name
                    )),
                );
            }
        }
    }
    out
}

/// Whether the segment from `a` to `b` has a point in the (closed) frame: the
/// segment clipped to the frame's four half-planes is not empty.
fn segment_meets_frame(field: &Field, a: [f64; 2], b: [f64; 2]) -> bool {
    let [x0, x1, y0, y1] = field.extent_um;
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    // Each side: p u <= q for the part of the segment on the frame's side.
    for (p, q) in [
        (-dx, a[0] - x0),
        (dx, x1 - a[0]),
        (-dy, a[1] - y0),
        (dy, y1 - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else if p < 0.0 {
            lo = lo.max(q / p);
        } else {
            hi = hi.min(q / p);
        }
    }
    lo <= hi
}

/// Whether a side of one polygon properly crosses a side of the other.
fn edges_cross(a: &[[f64; 2]], b: &[[f64; 2]]) -> bool {
    let cross = |o: [f64; 2], p: [f64; 2], q: [f64; 2]| {
        (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])
    };
    for i in 0..a.len() {
        let (p, q) = (a[i], a[(i + 1) % a.len()]);
        for j in 0..b.len() {
            let (r, s) = (b[j], b[(j + 1) % b.len()]);
            let (d1, d2) = (cross(r, s, p), cross(r, s, q));
            let (d3, d4) = (cross(p, q, r), cross(p, q, s));
            if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
                return true;
            }
        }
    }
    false
}

/// A point strictly inside polygon `inner` that is also strictly inside `outer`,
/// among `inner`'s vertices, side midpoints and centroid.
fn common_point(inner: &[[f64; 2]], outer: &[[f64; 2]], tol: f64) -> Option<[f64; 2]> {
    let n = inner.len();
    let c = inner.iter().fold([0.0, 0.0], |a, v| {
        [a[0] + v[0] / n as f64, a[1] + v[1] / n as f64]
    });
    let mids = (0..n).map(|i| {
        let (p, q) = (inner[i], inner[(i + 1) % n]);
        [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]
    });
    std::iter::once(c)
        .chain(inner.iter().copied())
        .chain(mids)
        .find(|&p| signed_distance(inner, p) >= -tol && signed_distance(outer, p) > tol)
}

fn overlapping_regions(field: &Field, out: &mut Vec<Diagnostic>) {
    for (i, a) in field.regions.iter().enumerate() {
        for b in &field.regions[i + 1..] {
            let scale = a
                .polygon
                .iter()
                .chain(&b.polygon)
                .fold(0.0f64, |m, v| m.max(v[0].abs()).max(v[1].abs()))
                .max(1.0);
            let tol = 1e-9 * scale;
            let at = common_point(&a.polygon, &b.polygon, tol)
                .or_else(|| common_point(&b.polygon, &a.polygon, tol));
            let crossing = edges_cross(&a.polygon, &b.polygon);
            if at.is_none() && !crossing {
                continue;
            }
            let where_ = at.map_or("their boundaries cross".to_string(), |p| {
                format!("both contain {}", point(p))
            });
            out.push(
                Diagnostic::error(
                    Code::RegionsOverlap,
                    format!("regions `{}` and `{}` overlap", a.name, b.name),
                )
                .label(b.span, where_)
                .secondary(a.span, "this region")
                .help("a pixel shows one region's field: make the polygons disjoint (they may share a side)"),
            );
        }
    }
}

/// No pixel centre shows light: every robot would stall at once. Fields with
/// regions are white outside them, so only fields without regions can be black.
fn black_image(field: &Field, model: &FieldModel, out: &mut Vec<Diagnostic>) {
    if !model.regions.is_empty() || field.placements.is_empty() {
        return;
    }
    let (w, h) = (field.width_px as usize, field.height_px as usize);
    let grid = field.pixel_grid();
    let lit = (0..h).any(|j| {
        (0..w).any(|i| {
            let c = grid.centre(i, j);
            let v = model.intensity([c.re, c.im]);
            shows_light(v)
        })
    });
    if lit {
        return;
    }
    let c = grid.centre(w / 2, h / 2);
    let at = [c.re, c.im];
    let mut d = Diagnostic::error(
        Code::BlackImage,
        "the image is black: no pixel of the frame shows light",
    );
    for (k, l) in model.layers.iter().enumerate() {
        let text = match l.index(at) {
            Some(n) => format!("index {} at the frame's centre", show(n)),
            None => "here".to_string(),
        };
        d = if k == 0 {
            d.label(l.span, text)
        } else {
            d.secondary(l.span, text)
        };
    }
    out.push(d.help(
        "the intensity is 0 (an infinite index) or the index is not positive at every pixel: every robot stalls at t = 0",
    ));
}
