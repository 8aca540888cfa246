//! Points in the frame (µm) and virtual points in a region's domain.

use super::Cx;
use crate::diagnostic::{Code, Diagnostic};
use crate::ir;
use crate::parse::ast;
use crate::resolve::Resolver;
use crate::resolve::expr::{Lowering, Want};

impl Resolver<'_> {
    /// A point in µm (or plain numbers for `virtual` points when `virtual_ok`).
    pub(super) fn point(&mut self, cx: &Cx, p: &ast::Point, what: &str) -> Option<(f64, f64)> {
        if p.is_virtual {
            self.diags.push(
                Diagnostic::error(
                    Code::VirtualPointInFrame,
                    format!("{what} is in the frame, not a virtual point"),
                )
                .label(p.span, "virtual point")
                .help("`virtual (u, v)` is only for placements inside a region"),
            );
            return None;
        }
        self.coords(cx, p, Want::Length, what)
    }

    pub(super) fn coords(
        &mut self,
        cx: &Cx,
        p: &ast::Point,
        want: Want,
        what: &str,
    ) -> Option<(f64, f64)> {
        if let Some(z) = &p.z {
            self.diags.push(
                Diagnostic::error(
                    Code::Point3dInField,
                    format!("{what} has three coordinates in a 2D field"),
                )
                .label(z.span, "a third coordinate")
                .help("a field's points are `(x, y)`; 3D points belong in a `volume`"),
            );
            return None;
        }
        let c = self.coords_n(cx, p, &[&p.x, &p.y], want, what)?;
        Some((c[0], c[1]))
    }

    /// The coordinates `es` of the point `p` (sharing its unit), checked finite.
    pub(super) fn coords_n(
        &mut self,
        cx: &Cx,
        p: &ast::Point,
        es: &[&ast::Expr],
        want: Want,
        what: &str,
    ) -> Option<Vec<f64>> {
        let mut low = Lowering {
            diags: &mut self.diags,
        };
        let env = cx.env();
        let get = |e: &ast::Expr, low: &mut Lowering| -> Option<f64> {
            let (code, ty) = low.lower(&env, e)?;
            let ir::Code::Const(v) = code else {
                return None;
            };
            match p.unit {
                Some((u, uspan)) => {
                    if !ty.dim.is_dimensionless() || ty.dim.angle {
                        low.diags.push(
                            Diagnostic::error(
                                Code::UnitGivenTwice,
                                format!("the unit of {what} is given twice"),
                            )
                            .label(e.span, ty.dim.describe())
                            .secondary(uspan, "a unit for both coordinates")
                            .help("write the unit once after the point, or on each coordinate"),
                        );
                        return None;
                    }
                    if u.dim() != want.dim() {
                        low.diags.push(
                            Diagnostic::error(
                                Code::WrongDimension,
                                format!(
                                    "{what} needs {}, found {}",
                                    want.dim().describe(),
                                    u.dim().describe()
                                ),
                            )
                            .label(uspan, format!("`{u}`")),
                        );
                        return None;
                    }
                    let f = u.factor(env.pixel_um)?;
                    Some(v * f)
                }
                None => {
                    low.check_kind(v, ty, e, want, &format!("a coordinate of {what}"))?;
                    Some(v)
                }
            }
        };
        let vals: Vec<Option<f64>> = es.iter().map(|e| get(e, &mut low)).collect();
        let vals: Vec<f64> = vals.into_iter().collect::<Option<_>>()?;
        if !vals.iter().all(|v| v.is_finite()) {
            low.diags.push(
                Diagnostic::error(Code::PointNotFinite, format!("{what} is not finite"))
                    .label(p.span, "here"),
            );
            return None;
        }
        Some(vals)
    }
}
