//! `robots N grid NX x NY [x NZ] from A to B`: starts evenly spaced between two
//! corners. In a field the grid is a rectangle; in a volume `NX x NY x NZ` fills
//! the box between the corners, and `NX x NY` is a rectangle in the coordinate
//! plane the corners share (a parallel beam's cross-section, say).

use crate::diagnostic::{Code, Diagnostic};
use crate::parse::ast;
use crate::resolve::Resolver;
use crate::source::Span;

/// The `i`th of `n` evenly spaced values from `a` to `b`, both included (the
/// middle when `n` is 1).
fn lerp(a: f64, b: f64, i: usize, n: usize) -> f64 {
    if n == 1 {
        0.5 * (a + b)
    } else {
        a + (b - a) * i as f64 / (n - 1) as f64
    }
}

/// The points of a grid of `n[k]` values along axis `axes[k]` between the corners
/// `a` and `b`, the first axis fastest; other coordinates are `a`'s.
pub fn grid_points<const D: usize>(
    a: [f64; D],
    b: [f64; D],
    n: &[usize],
    axes: &[usize],
) -> Vec<[f64; D]> {
    let total: usize = n.iter().product();
    (0..total)
        .map(|mut k| {
            let mut p = a;
            for (&m, &ax) in n.iter().zip(axes) {
                p[ax] = lerp(a[ax], b[ax], k % m, m);
                k /= m;
            }
            p
        })
        .collect()
}

/// The axes of a volume's two-count grid: the two the corners do not share, the
/// shared one being z, else y, else x. `None`: they share none.
pub fn plane_axes(a: [f64; 3], b: [f64; 3]) -> Option<[usize; 2]> {
    match [2, 1, 0].into_iter().find(|&c| a[c] == b[c])? {
        2 => Some([0, 1]),
        1 => Some([0, 2]),
        _ => Some([1, 2]),
    }
}

impl Resolver<'_> {
    /// The grid's counts, each at least one and with `count` (the statement's
    /// `N`) as their product (`stm::range::grid`).
    pub(super) fn grid_counts(
        &mut self,
        r: &ast::RobotSet,
        counts: &[(u64, Span)],
        count: usize,
    ) -> Option<Vec<usize>> {
        let product = counts.iter().fold(1u64, |p, &(n, _)| p.saturating_mul(n));
        if counts.iter().any(|&(n, _)| n == 0) || product != count as u64 {
            let shape = counts
                .iter()
                .map(|(n, _)| n.to_string())
                .collect::<Vec<_>>()
                .join(" x ");
            let (first, last) = (counts[0].1, counts[counts.len() - 1].1);
            self.diags.push(
                Diagnostic::error(
                    Code::GridCount,
                    format!("a {shape} grid holds {product} robots, not {count}"),
                )
                .label(first.to(last), "grid size")
                .secondary(r.count.map_or(r.span, |c| c.1), "robot count"),
            );
            return None;
        }
        Some(counts.iter().map(|&(n, _)| n as usize).collect())
    }

    /// A count above one along an axis the corners share would start that many
    /// robots at one point, judged as if they were different (`stm::range::grid-flat`).
    pub(super) fn grid_spans<const D: usize>(
        &mut self,
        counts: &[(u64, Span)],
        axes: &[usize],
        a: [f64; D],
        b: [f64; D],
        corners: Span,
    ) -> Option<()> {
        const NAMES: [&str; 3] = ["x", "y", "z"];
        let flat = counts
            .iter()
            .zip(axes)
            .find(|&(&(n, _), &ax)| n > 1 && a[ax] == b[ax]);
        let Some((&(n, span), &ax)) = flat else {
            return Some(());
        };
        // In a field, `grid 5 x 1` along a shared x means `grid 1 x 5`.
        let swap = match counts {
            [(m, _), (1, _)] | [(1, _), (m, _)] if D == 2 && *m == n => {
                let other = if ax == 0 { "1 x " } else { "" };
                let other = format!("{other}{n}{}", if ax == 0 { "" } else { " x 1" });
                format!(", or `grid {other}`")
            }
            _ => String::new(),
        };
        self.diags.push(
            Diagnostic::error(
                Code::GridFlat,
                format!("{n} robots along {} where the corners have the same {}: they would start on top of one another", NAMES[ax], NAMES[ax]),
            )
            .label(span, format!("{n} along {}", NAMES[ax]))
            .secondary(corners, format!("equal {}", NAMES[ax]))
            .help(format!(
                "give the corners different {} coordinates; for a line of robots write `robots {n} from … to …`{swap}",
                NAMES[ax]
            )),
        );
        None
    }
}
