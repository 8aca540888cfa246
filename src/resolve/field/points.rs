//! Points in the frame (µm) and virtual points in a region's domain.

use super::Cx;
use crate::diagnostic::{Code, Diagnostic};
use crate::eval::fold::value_at;
use crate::ir;
use crate::parse::ast;
use crate::resolve::Resolver;
use crate::resolve::expr::{Lowering, Want, time_not_allowed};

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

    /// The coordinates `es` of the point `p` (sharing its unit), checked finite;
    /// constant (`t` is refused).
    pub(super) fn coords_n(
        &mut self,
        cx: &Cx,
        p: &ast::Point,
        es: &[&ast::Expr],
        want: Want,
        what: &str,
    ) -> Option<Vec<f64>> {
        let codes = self.coords_varying(cx, p, es, want, what)?;
        let mut out = Vec::new();
        for (c, e) in codes.iter().zip(es) {
            match c {
                ir::Code::Const(v) => out.push(*v),
                _ => {
                    self.diags
                        .push(time_not_allowed(e, &format!("a coordinate of {what}")));
                    return None;
                }
            }
        }
        Some(out)
    }

    /// The coordinates `es` of the point `p` as codes over `t` (a moving centre),
    /// in internal units, checked finite at `t = 0`.
    pub(super) fn coords_varying(
        &mut self,
        cx: &Cx,
        p: &ast::Point,
        es: &[&ast::Expr],
        want: Want,
        what: &str,
    ) -> Option<Vec<ir::Code>> {
        let mut low = Lowering {
            diags: &mut self.diags,
        };
        let env = cx.env();
        let get = |e: &ast::Expr, low: &mut Lowering| -> Option<ir::Code> {
            let (code, ty) = low.lower(&env, e)?;
            if !matches!(code, ir::Code::Const(_)) && !code.uses_local(ir::Local::T) {
                return None;
            }
            let v = value_at(&code, 0.0);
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
                    Some(match code {
                        ir::Code::Const(v) => ir::Code::Const(v * f),
                        c => {
                            ir::Code::Bin(ir::BinOp::Mul, Box::new(c), Box::new(ir::Code::Const(f)))
                        }
                    })
                }
                None => {
                    low.check_kind(v, ty, e, want, &format!("a coordinate of {what}"))?;
                    Some(code)
                }
            }
        };
        let vals: Vec<Option<ir::Code>> = es.iter().map(|e| get(e, &mut low)).collect();
        let vals: Vec<ir::Code> = vals.into_iter().collect::<Option<_>>()?;
        if !vals.iter().all(|c| value_at(c, 0.0).is_finite()) {
            let at = if vals.iter().all(|c| matches!(c, ir::Code::Const(_))) {
                ""
            } else {
                " at t = 0"
            };
            low.diags.push(
                Diagnostic::error(Code::PointNotFinite, format!("{what} is not finite{at}"))
                    .label(p.span, "here"),
            );
            return None;
        }
        Some(vals)
    }
}
