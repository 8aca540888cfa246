//! Expressions: names bound, dimensions checked, units converted, constants folded.

use std::collections::HashMap;

use super::suggest::did_you_mean;
use crate::diagnostic::{self, Diagnostic};
use crate::eval::fold::fold;
use crate::ir::BinOp;
use crate::ir::{Builtin, Code, Local};
use crate::parse::ast::{Expr, ExprKind};
use crate::units::Dim;

/// The type of an expression: its dimension, and whether it is a comparison.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ty {
    pub dim: Dim,
    pub boolean: bool,
}

impl Ty {
    fn num(dim: Dim) -> Ty {
        Ty {
            dim,
            boolean: false,
        }
    }
}

/// What names an expression may use.
pub struct Env<'a> {
    /// Module constants from `let`.
    pub lets: &'a HashMap<String, (f64, Dim)>,
    /// Lens-local coordinates `r`, `x`, `y`, `phi`, `z` (metric bodies only).
    pub locals: bool,
    /// Metric parameters or behaviour slots, as `Code::Param(i)`.
    pub params: &'a [(String, Dim)],
    /// Size of one pixel in µm, for `px`.
    pub pixel_um: Option<f64>,
    /// Whether `t` (the field's time) may be read here.
    pub time: TimeScope,
}

/// Where `t` may be read. Metric bodies always may (it is bound when placed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeScope {
    /// A field: `t` lowers to `Local::T`; places that need a constant refuse it.
    Field,
    /// A volume: static, `t` is refused.
    Volume,
    /// Module level (`let`, behaviour definitions, footprints): no time exists.
    None,
}

const LOCALS: [(&str, Local); 5] = [
    ("r", Local::R),
    ("x", Local::X),
    ("y", Local::Y),
    ("phi", Local::Phi),
    ("z", Local::Z),
];
/// Whether an expression reads the time `t` (so a dimension off by one time is
/// most likely a rate written without its `/s`).
fn reads_t(e: &Expr) -> bool {
    match &e.kind {
        ExprKind::Var(id) => id.name == "t",
        ExprKind::Number { .. } => false,
        ExprKind::Call { args, .. } => args.iter().any(reads_t),
        ExprKind::Neg(x) => reads_t(x),
        ExprKind::Binary { lhs, rhs, .. } => reads_t(lhs) || reads_t(rhs),
    }
}

/// What to write instead of adding a plain number to a time-varying quantity, the
/// usual slip in `(-1 + 0.002 * t, 0) mm`, where `t` keeps its unit.
fn combine_help(a: Dim, b: Dim) -> Option<String> {
    let varying = |d: Dim| d.time > 0;
    if !(varying(a) || varying(b)) {
        return None;
    }
    let plain = if varying(a) { b } else { a };
    let rate = Dim {
        time: plain.time - 1,
        ..plain
    };
    let unit = rate.example_unit();
    Some(if plain.is_dimensionless() {
        "`t` is a time, with its unit: divide it by one (`t / 1 s`) to add it to a plain number"
            .to_string()
    } else if unit.is_empty() {
        "`t` is a time, with its unit: give its coefficient a rate's unit".to_string()
    } else {
        format!(
            "`t` is a time, with its unit: give its coefficient a rate's unit, e.g. `2 {unit} * t`"
        )
    })
}

/// Whether `name` is a lens coordinate, which a metric body reads before any parameter.
pub fn is_coordinate(name: &str) -> bool {
    LOCALS.iter().any(|(n, _)| *n == name)
}

const CONSTANTS: [(&str, f64); 2] = [("pi", std::f64::consts::PI), ("e", std::f64::consts::E)];

/// What a place in the program needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Want {
    Number,
    Angle,
    Length,
    Time,
    Speed,
}

impl Want {
    pub fn dim(self) -> Dim {
        match self {
            Want::Number => Dim::NONE,
            Want::Angle => Dim::ANGLE,
            Want::Length => Dim::LENGTH,
            Want::Time => Dim::TIME,
            Want::Speed => Dim::SPEED,
        }
    }

    pub fn from_type_name(name: &str) -> Option<Want> {
        Some(match name {
            "number" => Want::Number,
            "angle" => Want::Angle,
            "length" => Want::Length,
            "time" => Want::Time,
            "speed" => Want::Speed,
            _ => return None,
        })
    }

    pub const TYPE_NAMES: [&'static str; 5] = ["number", "angle", "length", "time", "speed"];
}

/// `t` where a constant is needed (a robot's start, a frame size, …).
pub fn time_not_allowed(e: &Expr, what: &str) -> Diagnostic {
    Diagnostic::error(
        diagnostic::Code::TimeNotAllowed,
        format!("{what} cannot vary in time"),
    )
    .label(e.span, "depends on `t`")
    .help("only a field's `background` and its placements (centre, radius or scale, rotation, arguments) may read `t`")
}

pub struct Lowering<'d> {
    pub diags: &'d mut Vec<Diagnostic>,
}

impl Lowering<'_> {
    /// Lower an expression; `None` after reporting a diagnostic.
    pub fn lower(&mut self, env: &Env, e: &Expr) -> Option<(Code, Ty)> {
        match &e.kind {
            ExprKind::Number { value, unit } => {
                if !value.is_finite() {
                    self.diags.push(
                        Diagnostic::error(
                            diagnostic::Code::LiteralOverflow,
                            "number is out of range",
                        )
                        .label(e.span, "not a finite double-precision number")
                        .help("numbers must lie within ±1.8e308"),
                    );
                    return None;
                }
                let Some((unit, uspan)) = unit else {
                    return Some((Code::Const(*value), Ty::num(Dim::NONE)));
                };
                let Some(f) = unit.factor(env.pixel_um) else {
                    self.diags.push(
                        Diagnostic::error(
                            diagnostic::Code::PxWithoutPixel,
                            "`px` needs a pixel size",
                        )
                        .label(*uspan, "no field's `pixel` applies here")
                        .help("write the length in um or mm, or use it inside a field"),
                    );
                    return None;
                };
                Some((Code::Const(value * f), Ty::num(unit.dim())))
            }
            ExprKind::Var(id) if id.name == "t" && (env.locals || env.time != TimeScope::None) => {
                if env.time == TimeScope::Volume && !env.locals {
                    self.diags.push(
                        Diagnostic::error(
                            diagnostic::Code::TimeInVolume,
                            "a volume does not vary in time",
                        )
                        .label(id.span, "`t` in a volume")
                        .help("time-varying placements, phases and frames are for 2D fields; a volume is one static field"),
                    );
                    return None;
                }
                Some((Code::Local(Local::T), Ty::num(Dim::TIME)))
            }
            ExprKind::Var(id) => {
                if env.locals
                    && let Some(&(_, l)) = LOCALS.iter().find(|(n, _)| *n == id.name)
                {
                    if env.lets.contains_key(&id.name) {
                        self.diags.push(
                            Diagnostic::warning(
                                diagnostic::Code::LetIsCoordinate,
                                format!("`{}` here is the lens coordinate, not the `let`", id.name),
                            )
                            .label(id.span, "the coordinate, in units of the radius")
                            .help(format!(
                                "inside a metric body `{}` is a lens coordinate; rename the `let` to use its value here",
                                id.name
                            )),
                        );
                    }
                    return Some((Code::Local(l), Ty::num(Dim::NONE)));
                }
                if let Some(i) = env.params.iter().position(|(n, _)| *n == id.name) {
                    return Some((Code::Param(i as u16), Ty::num(env.params[i].1)));
                }
                if let Some(&(v, d)) = env.lets.get(&id.name) {
                    return Some((Code::Const(v), Ty::num(d)));
                }
                if let Some(&(_, v)) = CONSTANTS.iter().find(|(n, _)| *n == id.name) {
                    return Some((Code::Const(v), Ty::num(Dim::NONE)));
                }
                let mut d = Diagnostic::error(
                    diagnostic::Code::UnknownName,
                    format!("unknown name `{}`", id.name),
                )
                .label(id.span, "not defined here");
                let is_local = LOCALS.iter().any(|(n, _)| *n == id.name);
                if id.name == "t" {
                    d = d.help("`t` is the time since a field started: only a field's `background`, placements and metric bodies read it");
                } else if is_local && !env.locals {
                    d = d.help(format!(
                        "`{}` is a lens coordinate: only metric bodies can use it",
                        id.name
                    ));
                } else {
                    let mut names: Vec<&str> = env.params.iter().map(|(n, _)| n.as_str()).collect();
                    names.extend(env.lets.keys().map(String::as_str));
                    names.extend(CONSTANTS.iter().map(|(n, _)| *n));
                    if env.locals {
                        names.extend(LOCALS.iter().map(|(n, _)| *n));
                    }
                    if let Some(h) = did_you_mean(&id.name, names) {
                        d = d.help(h);
                    } else if matches!(
                        id.name.to_ascii_lowercase().as_str(),
                        "nan" | "inf" | "infinity"
                    ) {
                        d = d.help("numbers must be finite");
                    }
                }
                self.diags.push(d);
                None
            }
            ExprKind::Neg(a) => {
                let (c, t) = self.lower(env, a)?;
                self.no_bool(t, a)?;
                Some((fold(Code::Neg(Box::new(c))), t))
            }
            ExprKind::Binary { op, lhs, rhs } => {
                let l = self.lower(env, lhs);
                let r = self.lower(env, rhs);
                let ((lc, lt), (rc, rt)) = (l?, r?);
                self.no_bool(lt, lhs)?;
                self.no_bool(rt, rhs)?;
                let ty = match op {
                    BinOp::Add | BinOp::Sub => {
                        self.same_dim(lt, rt, lhs, rhs, op.symbol())?;
                        Ty::num(Dim {
                            angle: lt.dim.angle || rt.dim.angle,
                            ..lt.dim
                        })
                    }
                    BinOp::Mul => Ty::num(lt.dim.times(rt.dim)),
                    BinOp::Div => Ty::num(lt.dim.over(rt.dim)),
                    BinOp::Pow => Ty::num(self.pow_dim(lt, &rc, rt, lhs, rhs)?),
                    _ => {
                        self.same_dim(lt, rt, lhs, rhs, op.symbol())?;
                        Ty {
                            dim: Dim::NONE,
                            boolean: true,
                        }
                    }
                };
                Some((fold(Code::Bin(*op, Box::new(lc), Box::new(rc))), ty))
            }
            ExprKind::Call { name, args } => {
                let Some(f) = Builtin::lookup(&name.name) else {
                    let mut d = Diagnostic::error(
                        diagnostic::Code::UnknownFunction,
                        format!("unknown function `{}`", name.name),
                    )
                    .label(name.span, "no such function");
                    d = match did_you_mean(&name.name, Builtin::ALL.iter().map(|(n, _)| *n)) {
                        Some(h) => d.help(h),
                        None => d.help(format!(
                            "the functions are {}",
                            Builtin::ALL
                                .iter()
                                .map(|(n, _)| *n)
                                .collect::<Vec<_>>()
                                .join(", ")
                        )),
                    };
                    self.diags.push(d);
                    return None;
                };
                if args.len() != f.arity() {
                    let s = if f.arity() == 1 { "" } else { "s" };
                    self.diags.push(
                        Diagnostic::error(
                            diagnostic::Code::FunctionArity,
                            format!(
                                "`{}` takes {} argument{s}, but {} were given",
                                f.name(),
                                f.arity(),
                                args.len()
                            ),
                        )
                        .label(
                            e.span,
                            format!(
                                "{} argument{} here",
                                args.len(),
                                if args.len() == 1 { "" } else { "s" }
                            ),
                        ),
                    );
                    return None;
                }
                let mut codes = Vec::new();
                let mut tys = Vec::new();
                let mut ok = true;
                for a in args {
                    match self.lower(env, a) {
                        Some((c, t)) => {
                            if self.no_bool(t, a).is_none() {
                                ok = false;
                            }
                            codes.push(c);
                            tys.push(t);
                        }
                        None => ok = false,
                    }
                }
                if !ok {
                    return None;
                }
                let dim = self.call_dim(f, &tys, &codes, args)?;
                Some((fold(Code::Call(f, codes)), Ty::num(dim)))
            }
        }
    }

    fn no_bool(&mut self, t: Ty, e: &Expr) -> Option<()> {
        if t.boolean {
            self.diags.push(
                Diagnostic::error(
                    diagnostic::Code::ComparisonAsValue,
                    "a comparison is not a number",
                )
                .label(e.span, "this is true or false")
                .help("comparisons are only allowed in a metric's `within` clause"),
            );
            return None;
        }
        Some(())
    }

    fn same_dim(&mut self, a: Ty, b: Ty, ea: &Expr, eb: &Expr, op: &str) -> Option<()> {
        if a.dim.compatible(b.dim) {
            return Some(());
        }
        let mut d = Diagnostic::error(
            diagnostic::Code::UnitMismatch,
            format!(
                "cannot combine {} and {} with `{op}`",
                a.dim.describe(),
                b.dim.describe()
            ),
        )
        .label(ea.span, a.dim.describe())
        .secondary(eb.span, b.dim.describe());
        if let Some(h) = combine_help(a.dim, b.dim).filter(|_| reads_t(ea) || reads_t(eb)) {
            d = d.help(h);
        }
        self.diags.push(d);
        None
    }

    fn dimensionless(&mut self, t: Ty, e: &Expr, what: &str) -> Option<()> {
        if t.dim.is_dimensionless() {
            return Some(());
        }
        self.diags.push(
            Diagnostic::error(
                diagnostic::Code::NotPlainNumber,
                format!("{what} needs a plain number, found {}", t.dim.describe()),
            )
            .label(e.span, t.dim.describe()),
        );
        None
    }

    fn pow_dim(&mut self, base: Ty, exp_code: &Code, exp: Ty, eb: &Expr, ee: &Expr) -> Option<Dim> {
        self.dimensionless(exp, ee, "an exponent")?;
        if base.dim.is_dimensionless() {
            return Some(Dim::NONE);
        }
        match exp_code {
            Code::Const(n) if n.fract() == 0.0 && n.abs() <= 8.0 => Some(base.dim.powi(*n as i8)),
            _ => {
                self.diags.push(
                    Diagnostic::error(
                        diagnostic::Code::NonIntegerPower,
                        format!(
                            "cannot raise {} to a non-integer power",
                            base.dim.describe()
                        ),
                    )
                    .label(eb.span, base.dim.describe())
                    .secondary(ee.span, "exponent"),
                );
                None
            }
        }
    }

    fn call_dim(&mut self, f: Builtin, tys: &[Ty], codes: &[Code], args: &[Expr]) -> Option<Dim> {
        let what = format!("`{}`", f.name());
        match f {
            Builtin::Sqrt => {
                let d = tys[0].dim;
                if d.length % 2 != 0 || d.time % 2 != 0 {
                    self.diags.push(
                        Diagnostic::error(
                            diagnostic::Code::SqrtDimension,
                            format!("cannot take the square root of {}", d.describe()),
                        )
                        .label(args[0].span, d.describe()),
                    );
                    return None;
                }
                Some(Dim {
                    length: d.length / 2,
                    time: d.time / 2,
                    angle: false,
                })
            }
            Builtin::Exp
            | Builtin::Ln
            | Builtin::Acosh
            | Builtin::Sin
            | Builtin::Cos
            | Builtin::Tan => {
                self.dimensionless(tys[0], &args[0], &what)?;
                Some(Dim::NONE)
            }
            Builtin::Atan2 => {
                self.same_dim(tys[0], tys[1], &args[0], &args[1], ",")?;
                Some(Dim::ANGLE)
            }
            Builtin::Abs => Some(tys[0].dim),
            Builtin::Min | Builtin::Max | Builtin::Clamp => {
                for i in 1..tys.len() {
                    self.same_dim(tys[0], tys[i], &args[0], &args[i], ",")?;
                }
                Some(Dim {
                    angle: tys.iter().any(|t| t.dim.angle),
                    ..tys[0].dim
                })
            }
            Builtin::Pow => self.pow_dim(tys[0], &codes[1], tys[1], &args[0], &args[1]),
            Builtin::Deflection => {
                self.dimensionless(tys[0], &args[0], "the deflection angle")?;
                self.dimensionless(tys[1], &args[1], "the radius of `deflection`")?;
                Some(Dim::NONE)
            }
        }
    }

    /// A constant of the wanted kind, in internal units; `None` after a diagnostic.
    pub fn constant(&mut self, env: &Env, e: &Expr, want: Want, what: &str) -> Option<f64> {
        let (code, ty) = self.lower(env, e)?;
        self.no_bool(ty, e)?;
        let value = match code {
            Code::Const(v) => v,
            c if c.uses_local(Local::T) => {
                self.diags.push(time_not_allowed(e, what));
                return None;
            }
            _ => {
                self.diags.push(
                    Diagnostic::error(
                        diagnostic::Code::NotConstant,
                        format!("{what} must be a constant"),
                    )
                    .label(e.span, "depends on parameters"),
                );
                return None;
            }
        };
        self.check_kind(value, ty, e, want, what)?;
        if !value.is_finite() {
            self.diags.push(
                Diagnostic::error(
                    diagnostic::Code::ValueNotFinite,
                    format!("{what} is not a finite number"),
                )
                .label(e.span, format!("evaluates to {value}")),
            );
            return None;
        }
        Some(value)
    }

    /// A value of the wanted kind that may vary in time (a placement's centre,
    /// size, rotation or argument; the background): its code over `t`, folded to
    /// `Code::Const` when it does not vary. Checked at `t = 0`.
    pub fn varying(&mut self, env: &Env, e: &Expr, want: Want, what: &str) -> Option<Code> {
        let (code, ty) = self.lower(env, e)?;
        self.no_bool(ty, e)?;
        let v0 = crate::eval::fold::value_at(&code, 0.0);
        self.check_kind(v0, ty, e, want, what)?;
        if !v0.is_finite() {
            let at = if matches!(code, Code::Const(_)) {
                ""
            } else {
                " at t = 0"
            };
            self.diags.push(
                Diagnostic::error(
                    diagnostic::Code::ValueNotFinite,
                    format!("{what} is not a finite number{at}"),
                )
                .label(e.span, format!("evaluates to {v0}")),
            );
            return None;
        }
        Some(code)
    }

    /// Check that a value of type `ty` can stand where `want` is needed.
    pub fn check_kind(
        &mut self,
        value: f64,
        ty: Ty,
        e: &Expr,
        want: Want,
        what: &str,
    ) -> Option<()> {
        let need = want.dim();
        let ok = match want {
            Want::Number => ty.dim.is_dimensionless() && !ty.dim.angle,
            // A bare zero needs no unit.
            Want::Angle => ty.dim.is_dimensionless() && (ty.dim.angle || value == 0.0),
            _ => ty.dim.compatible(need) || (ty.dim == Dim::NONE && value == 0.0),
        };
        if ok {
            return Some(());
        }
        let found = ty.dim.describe();
        let (code, msg, help) = if ty.dim == Dim::NONE && want != Want::Number {
            (
                diagnostic::Code::MissingUnit,
                format!("{what} needs a unit"),
                format!(
                    "write it with a unit, e.g. `{value} {}`",
                    need.example_unit()
                ),
            )
        } else {
            (
                diagnostic::Code::WrongDimension,
                format!("{what} must be {}, found {found}", need.describe()),
                match want {
                    // `10 deg * t` for `10 deg/s * t`: the rate lacks its `/s`.
                    _ if reads_t(e)
                        && ty.dim.time == need.time + 1
                        && ty.dim.length == need.length
                        && ty.dim.angle == need.angle =>
                    {
                        let rate = Dim {
                            time: need.time - 1,
                            ..need
                        };
                        match rate.example_unit() {
                            "" => "`t` is a time: divide it by a time, e.g. `t / 1 s`".to_string(),
                            unit => format!(
                                "`t` is a time: give its coefficient a rate's unit, e.g. `{unit}` (`10 {unit} * t`)"
                            ),
                        }
                    }
                    Want::Number => "remove the unit".to_string(),
                    _ => format!(
                        "use a unit of {}, e.g. `{}`",
                        need.describe(),
                        need.example_unit()
                    ),
                },
            )
        };
        self.diags
            .push(Diagnostic::error(code, msg).label(e.span, found).help(help));
        None
    }
}
