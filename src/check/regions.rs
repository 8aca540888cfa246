//! A field with regions: robots must start inside one (outside is a wall), and
//! `arrive` targets must be reachable, i.e. inside a region too. [`check`] also runs
//! the frame's checks (`frame.rs`), for every field: it is the build's entry point
//! for where things are.

use crate::diagnostic::{Code, Diagnostic};
use crate::place::FieldModel;
use crate::resolve::program::{ExpectKind, Field};

pub fn check(field: &Field, model: &FieldModel) -> Vec<Diagnostic> {
    let mut out = inside_regions(field, model);
    out.extend(super::frame::check(field, model));
    out
}

fn inside_regions(field: &Field, model: &FieldModel) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    if model.regions.is_empty() {
        return out;
    }
    let inside = |p: [f64; 2]| model.regions.iter().any(|r| r.clearance(p) > 0.0);
    for v in &field.verifies {
        for g in &v.groups {
            let outside = g.starts.iter().filter(|s| !inside([s.x, s.y])).count();
            if outside > 0 {
                out.push(
                    Diagnostic::error(
                        Code::RobotsOutside,
                        format!(
                            "{outside} of {} robots start outside every region",
                            g.starts.len()
                        ),
                    )
                    .label(g.span, "outside the boundary")
                    .secondary(model.regions[0].span, "a region of this field")
                    .help("robots live inside the regions; outside them the field is a wall"),
                );
            }
        }
        for e in &v.expects {
            if let ExpectKind::Arrive { target, .. } = e.kind
                && !inside(target)
            {
                out.push(
                    Diagnostic::error(Code::TargetOutside, "the target lies outside every region")
                        .label(
                            e.span,
                            format!(
                                "({}, {}) um cannot be reached",
                                crate::units::show(target[0]),
                                crate::units::show(target[1])
                            ),
                        )
                        .help("give a target inside a region's boundary"),
                );
            }
        }
    }
    out
}
